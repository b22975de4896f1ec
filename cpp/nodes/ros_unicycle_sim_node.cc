// copulacov-ros-unicycle-sim: a team of ROS unicycles (17) for running copulacov-ros-bridge without hardware.
// Starts every robot at the scenario's pose, integrates ẋ1 = u1 cos θ, ẋ2 = u1 sin θ, θ̇ = u2 (core's
// unicycle_step) from its latest cmd_vel at ~rate_hz, and publishes the poses like a motion-capture driver.
//
// Reads   <~cmd_vel_topic>  geometry_msgs/Twist        linear.x = u1 (m/s), angular.z = u2 (rad/s); default
//                                                      /{name}/cmd_vel; a robot with no command for
//                                                      ~command_timeout_s (0.5 s) stands still, like a real base
// Writes  <~pose_topic>     geometry_msgs/PoseStamped  each robot's pose in ~frame_id ("world") at ~rate_hz
//                                                      (100 Hz); default /{name}/pose
//
// Parameters (private): scenario (required), set (KEY=VALUE overrides), frame_id, pose_topic, cmd_vel_topic,
// rate_hz, command_timeout_s. A non-finite Twist is counted, reported once and ignored.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>

#include <chrono>
#include <cstdio>

#include "copulacov/controller.hpp"
#include "copulacov/errors.hpp"
#include "lcm_io.hpp"
#include "ros_io.hpp"

namespace copulacov::nodes {
namespace {

using Clock = std::chrono::steady_clock;

struct SimRobot {
  Pose pose;
  double u1_mps = 0.0;
  double u2_radps = 0.0;
  Clock::time_point command_time{};
  ros::Subscriber subscriber;
  ros::Publisher publisher;
};

int run(ros::NodeHandle& node, const Parameters& parameters, const Scenario& scenario) {
  const std::string frame_id = parameters.string("frame_id", "world");
  const std::string pose_topic = parameters.string("pose_topic", "/{name}/pose");
  const std::string cmd_vel_topic = parameters.string("cmd_vel_topic", "/{name}/cmd_vel");
  const double rate_hz = parameters.positive("rate_hz", 100.0);
  const double command_timeout_s = parameters.positive("command_timeout_s", 0.5);
  Rejections rejections("copulacov-ros-unicycle-sim");
  std::vector<SimRobot> robots(scenario.robots.size());
  for (size_t k = 0; k < robots.size(); ++k) {
    const RobotConfig& config = scenario.robots[k];
    SimRobot& r = robots[k];
    r.pose = {config.position_m, wrap_to_two_pi(config.heading_rad)};
    r.publisher = node.advertise<geometry_msgs::PoseStamped>(robot_topic(pose_topic, config.ros_name), 10);
    r.subscriber = node.subscribe<geometry_msgs::Twist>(
        robot_topic(cmd_vel_topic, config.ros_name), 10,
        [&r, &rejections, &config](const geometry_msgs::Twist::ConstPtr& msg) {
          if (!std::isfinite(msg->linear.x) || !std::isfinite(msg->angular.z)) {
            rejections.reject("non-finite Twist", "on the cmd_vel of " + config.ros_name);
            return;
          }
          r.u1_mps = msg->linear.x;
          r.u2_radps = msg->angular.z;
          r.command_time = Clock::now();
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  }
  const double dt_s = 1.0 / rate_hz;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(dt_s));
  auto next = Clock::now();
  while (ros::ok() && !ros_node_stopping()) {
    const auto now = Clock::now();
    if (now >= next) {
      next = next + period < now ? now + period : next + period;
      const ros::Time stamp = ros::Time::now();
      for (SimRobot& r : robots) {
        geometry_msgs::PoseStamped msg;
        msg.header.stamp = stamp;
        msg.header.frame_id = frame_id;
        msg.pose.position.x = r.pose.position_m.x();
        msg.pose.position.y = r.pose.position_m.y();
        const std::vector<double> q = quaternion_from_yaw(r.pose.heading_rad);
        msg.pose.orientation.z = q[2];
        msg.pose.orientation.w = q[3];
        r.publisher.publish(msg);
        // Pose at t published, then the motion over [t, t + dt] (left rectangle, as the simulator).
        const bool commanded = now - r.command_time <= std::chrono::duration<double>(command_timeout_s);
        if (commanded) r.pose = unicycle_step(r.pose, r.u1_mps, r.u2_radps, dt_s);
      }
    }
    ros::spinOnce();
    ros::WallDuration(0.0005).sleep();
  }
  return 0;
}

}  // namespace
}  // namespace copulacov::nodes

int main(int argc, char** argv) {
  using namespace copulacov::nodes;
  return run_ros_node("copulacov-ros-unicycle-sim", "copulacov_unicycle_sim", argc, argv, run);
}
