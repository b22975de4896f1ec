// copulacov-ros-bridge: drives ROS 1 robots and motion capture with the LCM robot controllers (copulacov-robot),
// and shows what they do in RViz. One bridge serves the whole team; robot k's ROS name is the scenario's
// robots[k].ros_name (default robot<k>).
//
// Reads   <~pose_topic>            geometry_msgs/PoseStamped  each robot's pose (mocap_optitrack, vrpn_client_ros,
//                                                             copulacov-ros-unicycle-sim); default /{name}/pose
//         COPULACOV_CMD_<id>       velocity_command_t         each robot's inputs u1, u2 (1/dt)
//         COPULACOV_STATUS_<id>    robot_status_t             each sensing step (the fused map) and the nearest
//                                                             uncovered point (1/dt)
//         COPULACOV_MAP            map_sync_t                 map cells, for a layer whose status was lost
//                                                             (on ~map_lcm_url, 10 Hz per robot)
// Writes  COPULACOV_MOCAP          mocap_poses_t              every robot's latest pose at ~mocap_rate_hz (100 Hz);
//                                                             tracked = 0 for a robot whose pose is stale
//         <~cmd_vel_topic>         geometry_msgs/Twist        linear.x = u1, angular.z = u2 on every command;
//                                                             zero (repeated at 10 Hz) while the robot's pose is
//                                                             older than ~stale_timeout_s or its command older
//                                                             than ~command_timeout_s; default /{name}/cmd_vel
//         ~coverage                nav_msgs/OccupancyGrid     fused coverage Σ_k own_k, 100 = covered (Q ≥ C*),
//                                                             at ~grid_rate_hz (2 Hz)
//         ~markers                 visualization_msgs/MarkerArray  poses, radii r, R, R̃, R̂, nearest uncovered
//                                                             points, obstacles (Fig. 12), at ~marker_rate_hz (10 Hz)
//
// Parameters (private): scenario (required), set (list of KEY=VALUE overrides), frame_id ("world"), pose_topic,
// cmd_vel_topic, lcm_url, map_lcm_url, mocap_rate_hz, grid_rate_hz, marker_rate_hz, stale_timeout_s (0.2),
// command_timeout_s (max(0.3, 3 dt)). Malformed input on either side is counted, reported once and ignored.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/robot_agent.hpp"
#include "lcm_io.hpp"
#include "ros_io.hpp"

namespace copulacov::nodes {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;
using Seconds = std::chrono::duration<double>;

struct Options {
  std::string frame_id = "world";
  std::string pose_topic = "/{name}/pose";
  std::string cmd_vel_topic = "/{name}/cmd_vel";
  std::string lcm_url;
  std::string map_lcm_url;
  double mocap_rate_hz = 100.0;
  double grid_rate_hz = 2.0;
  double marker_rate_hz = 10.0;
  double stale_timeout_s = 0.2;
  double command_timeout_s = 0.3;
  std::string team_file;  // ~team_file and ~key_file: signed envelopes (docs/security.md), as the bridge role
  std::string key_file;
  bool insecure = false;  // ~insecure: "true" runs unsigned even when an LCM URL can leave the machine
};

// The bridge's knowledge of one robot.
struct RobotState {
  std::optional<Pose> pose;  // latest valid pose from ROS
  Clock::time_point pose_time{};
  std::optional<copulacov_msgs::velocity_command_t> command;  // latest valid command from LCM
  Clock::time_point command_time{};
  bool stopped = true;  // the last Twist sent was zero
  Clock::time_point last_twist_time{};
  std::optional<Vector2d> nearest_uncovered;  // from its status
  bool status_heard = false;
};

class Bridge {
 public:
  Bridge(const Options& options, const Scenario& scenario, ros::NodeHandle& node, ros::NodeHandle& private_node)
      : options_(options),
        scenario_(scenario),
        robots_(scenario.robots.size()),
        observer_(scenario),
        lcm_(options.lcm_url),
        rejections_("copulacov-ros-bridge"),
        security_(Security::from_options("copulacov-ros-bridge", options.team_file, options.key_file,
                                         {options.lcm_url, options.map_lcm_url}, options.insecure)) {
    if (!lcm_.good()) throw InputError("~lcm_url " + options.lcm_url + ": LCM could not start");
    if (!options.map_lcm_url.empty() && options.map_lcm_url != options.lcm_url) {
      map_lcm_ = std::make_unique<lcm::LCM>(options.map_lcm_url);
      if (!map_lcm_->good()) throw InputError("~map_lcm_url " + options.map_lcm_url + ": LCM could not start");
    }
    for (int k = 0; k < robots(); ++k) {
      const std::string& name = scenario.robots[static_cast<size_t>(k)].ros_name;
      pose_subscribers_.push_back(node.subscribe<geometry_msgs::PoseStamped>(
          robot_topic(options.pose_topic, name), 10,
          [this, k](const geometry_msgs::PoseStamped::ConstPtr& msg) { on_pose(k, *msg); }, ros::VoidConstPtr(),
          ros::TransportHints().tcpNoDelay()));
      twist_publishers_.push_back(node.advertise<geometry_msgs::Twist>(robot_topic(options.cmd_vel_topic, name), 10));
      lcm_.subscribe(command_channel(k), &Bridge::on_command, this);
      lcm_.subscribe(status_channel(k), &Bridge::on_status, this);
    }
    (map_lcm_ ? *map_lcm_ : lcm_).subscribe(kMapChannel, &Bridge::on_map, this);
    grid_publisher_ = private_node.advertise<nav_msgs::OccupancyGrid>("coverage", 1, true);
    marker_publisher_ = private_node.advertise<visualization_msgs::MarkerArray>("markers", 1);
  }

  int run() {
    const auto start = Clock::now();
    auto next_mocap = start, next_grid = start, next_markers = start;
    auto status_deadline = start + std::chrono::seconds(10);
    while (ros::ok() && !ros_node_stopping()) {
      const auto now = Clock::now();
      if (now >= next_mocap) next_mocap = publish_mocap(now, next_mocap);
      watchdog(now);
      if (now >= next_grid) {
        next_grid = now + std::chrono::duration_cast<Clock::duration>(Seconds(1.0 / options_.grid_rate_hz));
        publish_grid();
      }
      if (now >= next_markers) {
        next_markers = now + std::chrono::duration_cast<Clock::duration>(Seconds(1.0 / options_.marker_rate_hz));
        publish_markers();
      }
      if (now >= status_deadline) {
        status_deadline = Clock::time_point::max();
        report_silent_robots();
      }
      // Wait at most 1 ms for LCM traffic, then run the ROS callbacks: staleness is seen within ~2 ms.
      if (map_lcm_) {
        handle_any({&lcm_, map_lcm_.get()}, 1);
      } else {
        lcm_.handleTimeout(1);
      }
      ros::spinOnce();
    }
    // Leave every robot standing still.
    for (int k = 0; k < robots(); ++k) publish_twist(k, 0.0, 0.0, Clock::now());
    ros::WallDuration(0.2).sleep();
    return 0;
  }

 private:
  int robots() const { return static_cast<int>(robots_.size()); }
  RobotState& robot(int k) { return robots_[static_cast<size_t>(k)]; }
  const std::string& ros_name(int k) const { return scenario_.robots[static_cast<size_t>(k)].ros_name; }

  bool pose_fresh(const RobotState& r, Clock::time_point now) const {
    return r.pose && now - r.pose_time <= Seconds(options_.stale_timeout_s);
  }
  bool command_fresh(const RobotState& r, Clock::time_point now) const {
    return r.command && now - r.command_time <= Seconds(options_.command_timeout_s);
  }

  void on_pose(int k, const geometry_msgs::PoseStamped& msg) {
    const std::string what = "PoseStamped of " + ros_name(k);
    if (!msg.header.frame_id.empty() && msg.header.frame_id != options_.frame_id &&
        msg.header.frame_id != "/" + options_.frame_id) {
      rejections_.reject(what + " in another frame",
                         "frame '" + msg.header.frame_id + "', expected '" + options_.frame_id + "' (~frame_id)");
      return;
    }
    const auto& p = msg.pose.position;
    if (!(std::isfinite(p.x) && std::isfinite(p.y))) {
      rejections_.reject(what + " with a non-finite position",
                         "x = " + std::to_string(p.x) + ", y = " + std::to_string(p.y));
      return;
    }
    try {
      const auto& q = msg.pose.orientation;
      const double heading = yaw_from_quaternion(q.x, q.y, q.z, q.w);
      RobotState& r = robot(k);
      r.pose = Pose{Vector2d(p.x, p.y), heading};
      r.pose_time = Clock::now();
    } catch (const InputError& e) {
      rejections_.reject(what + " with a bad quaternion", e.what());
    }
  }

  Clock::time_point publish_mocap(Clock::time_point now, Clock::time_point due) {
    const auto period = std::chrono::duration_cast<Clock::duration>(Seconds(1.0 / options_.mocap_rate_hz));
    const auto next = due + period < now ? now + period : due + period;  // fell behind: skip, do not burst
    Frame frame;
    frame.utime = wall_utime();
    frame.step = mocap_step_++;
    frame.covered_fraction = std::numeric_limits<double>::quiet_NaN();  // a real system does not know it
    bool any = false;
    for (int k = 0; k < robots(); ++k) {
      const RobotState& r = robot(k);
      // A robot never seen sits at its scenario start, untracked: the others still avoid it there.
      const RobotConfig& config = scenario_.robots[static_cast<size_t>(k)];
      frame.poses.push_back(r.pose ? *r.pose : Pose{config.position_m, wrap_to_two_pi(config.heading_rad)});
      frame.tracked.push_back(pose_fresh(r, now));
      any = any || r.pose;
    }
    if (!any) return next;  // no motion capture yet
    const copulacov_msgs::mocap_poses_t msg = to_message(frame);
    security_.publish(lcm_, kMocapChannel, msg);
    return next;
  }

  void on_command(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::velocity_command_t msg{};
    if (!decode(buffer, channel, msg, rejections_, security_)) return;
    try {
      check_command(msg, robots());
      if (channel != command_channel(msg.robot_id)) {
        throw InputError("robot id " + std::to_string(msg.robot_id) + " on channel " + channel);
      }
    } catch (const InputError& e) {
      rejections_.reject("malformed velocity_command_t", e.what());
      return;
    }
    const RobotConfig& config = scenario_.robots[static_cast<size_t>(msg.robot_id)];
    const double tolerance = 1e-9;
    const auto now = Clock::now();
    RobotState& r = robot(msg.robot_id);
    if (std::abs(msg.u1_mps) > config.speed_gain_mps * (1 + tolerance) ||
        std::abs(msg.u2_radps) > config.turn_gain_radps * (1 + tolerance)) {
      rejections_.reject("velocity_command_t beyond the speed limits",
                         "robot " + std::to_string(msg.robot_id) + ": u1 = " + std::to_string(msg.u1_mps) +
                             " m/s, u2 = " + std::to_string(msg.u2_radps) +
                             " rad/s exceed the scenario's k = " + std::to_string(config.speed_gain_mps) +
                             ", k_theta = " + std::to_string(config.turn_gain_radps) + "; the robot stops");
      r.command.reset();  // the watchdog stops it
      return;
    }
    r.command = msg;
    r.command_time = now;
    if (pose_fresh(r, now)) publish_twist(msg.robot_id, msg.u1_mps, msg.u2_radps, now);
  }

  // Zero Twist as soon as a robot's pose or command goes stale, then again every 0.1 s while it stays so.
  void watchdog(Clock::time_point now) {
    for (int k = 0; k < robots(); ++k) {
      RobotState& r = robot(k);
      if (pose_fresh(r, now) && command_fresh(r, now)) continue;
      if (!r.stopped || now - r.last_twist_time >= std::chrono::milliseconds(100)) publish_twist(k, 0.0, 0.0, now);
    }
  }

  void publish_twist(int k, double u1_mps, double u2_radps, Clock::time_point now) {
    geometry_msgs::Twist twist;
    twist.linear.x = u1_mps;
    twist.angular.z = u2_radps;
    twist_publishers_[static_cast<size_t>(k)].publish(twist);
    RobotState& r = robot(k);
    r.stopped = u1_mps == 0.0 && u2_radps == 0.0;
    r.last_twist_time = now;
  }

  void on_status(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::robot_status_t msg;
    if (!decode(buffer, channel, msg, rejections_, security_)) return;
    try {
      const int k = msg.robot_id;
      if (k < 0 || k >= robots() || channel != status_channel(k)) {
        throw InputError("robot id " + std::to_string(k) + " on channel " + channel);
      }
      if (msg.num_robots != robots()) {
        throw InputError("robot " + std::to_string(k) + " reports " + std::to_string(msg.num_robots) +
                         " map layers for a team of " + std::to_string(robots()));
      }
      RobotState& r = robot(k);
      r.status_heard = true;
      if (std::isfinite(msg.nearest_x_m) && std::isfinite(msg.nearest_y_m)) {
        r.nearest_uncovered = Vector2d(msg.nearest_x_m, msg.nearest_y_m);
      }
      // Every credit the robot reports since its previous status, in order (robot_status_t).
      for (int j = 0; j < msg.num_sensed; ++j) {
        const std::int64_t before = msg.sensed_from_version + j;
        const auto step =
            observer_.observe_sensing(k, before, {msg.sensed_x_m[j], msg.sensed_y_m[j]}, msg.sensed_dt_s[j]);
        if (step == UnionObserver::Step::kMissed) {
          rejections_.reject("gap in the sensing steps of robot_status_t",
                             "robot " + std::to_string(k) + " at step " + std::to_string(before) +
                                 ": its layer of the fused map now follows map_sync_t cells");
        }
      }
    } catch (const InputError& e) {
      rejections_.reject("malformed robot_status_t", e.what());
    }
  }

  void on_map(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::map_sync_t msg;
    if (!decode(buffer, channel, msg, rejections_, security_)) return;
    try {
      observer_.observe_sync(to_map_sync(msg));
    } catch (const InputError& e) {
      rejections_.reject("malformed map_sync_t", e.what());
    }
  }

  void report_silent_robots() {
    for (int k = 0; k < robots(); ++k) {
      if (!robot(k).status_heard) {
        std::fprintf(stderr,
                     "copulacov-ros-bridge: no robot_status_t from robot %d (%s) in 10 s: is its copulacov-robot "
                     "running on this LCM URL?\n",
                     k, ros_name(k).c_str());
      }
    }
  }

  void publish_grid() {
    const GridGeometry& grid = scenario_.domain.grid;
    nav_msgs::OccupancyGrid msg;
    msg.header.stamp = ros::Time::now();
    msg.header.frame_id = options_.frame_id;
    msg.info.map_load_time = msg.header.stamp;
    msg.info.resolution = static_cast<float>(grid.spacing);
    msg.info.width = static_cast<std::uint32_t>(grid.nx);
    msg.info.height = static_cast<std::uint32_t>(grid.ny);
    // Grid points are cell centres: the map's corner lies half a cell below grid point (0, 0).
    msg.info.origin.position.x = grid.origin.x() - 0.5 * grid.spacing;
    msg.info.origin.position.y = grid.origin.y() - 0.5 * grid.spacing;
    msg.info.origin.orientation.w = 1.0;
    msg.data = occupancy_cells(observer_.map());
    grid_publisher_.publish(msg);
  }

  visualization_msgs::Marker marker(const std::string& ns, int id, int type, double r, double g, double b) const {
    visualization_msgs::Marker m;
    m.header.frame_id = options_.frame_id;
    m.header.stamp = ros::Time::now();
    m.ns = ns;
    m.id = id;
    m.type = type;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    m.color.r = static_cast<float>(r);
    m.color.g = static_cast<float>(g);
    m.color.b = static_cast<float>(b);
    m.color.a = 1.0f;
    m.scale.x = m.scale.y = m.scale.z = 0.02;
    return m;
  }

  // The set ‖z − centre‖_P = radius (a circle for P = I) as a closed line strip.
  visualization_msgs::Marker ring(const std::string& ns, int id, const Vector2d& centre, double radius,
                                  const Matrix2d& weight, double r, double g, double b) const {
    visualization_msgs::Marker m = marker(ns, id, visualization_msgs::Marker::LINE_STRIP, r, g, b);
    const Eigen::SelfAdjointEigenSolver<Matrix2d> eigen(weight);
    const Matrix2d inverse_root = eigen.operatorInverseSqrt();
    const int points = 48;
    for (int i = 0; i <= points; ++i) {
      const double a = 2.0 * kPi * i / points;
      const Vector2d z = centre + radius * inverse_root * Vector2d(std::cos(a), std::sin(a));
      geometry_msgs::Point p;
      p.x = z.x();
      p.y = z.y();
      m.points.push_back(p);
    }
    return m;
  }

  void publish_markers() {
    visualization_msgs::MarkerArray array;
    for (int k = 0; k < robots(); ++k) {
      const RobotState& r = robot(k);
      if (!r.pose) continue;
      const RobotConfig& config = scenario_.robots[static_cast<size_t>(k)];
      const Vector2d& x = r.pose->position_m;
      visualization_msgs::Marker arrow = marker("robot", k, visualization_msgs::Marker::ARROW, 0.1, 0.1, 0.1);
      arrow.pose.position.x = x.x();
      arrow.pose.position.y = x.y();
      const std::vector<double> q = quaternion_from_yaw(r.pose->heading_rad);
      arrow.pose.orientation.z = q[2];
      arrow.pose.orientation.w = q[3];
      arrow.scale.x = 0.3;
      arrow.scale.y = arrow.scale.z = 0.06;
      array.markers.push_back(arrow);
      visualization_msgs::Marker label = marker("name", k, visualization_msgs::Marker::TEXT_VIEW_FACING, 0, 0, 0);
      label.pose.position.x = x.x();
      label.pose.position.y = x.y() + 0.2;
      label.scale.z = 0.15;
      label.text = ros_name(k);
      array.markers.push_back(label);
      const Matrix2d identity = Matrix2d::Identity();
      array.markers.push_back(ring("sensing", k, x, config.sensing_radius_m, identity, 0.0, 0.7, 0.0));
      array.markers.push_back(ring("communication", k, x, config.communication_radius_m, identity, 0.2, 0.4, 1.0));
      array.markers.push_back(ring("detection", k, x, config.detection_radius_m, config.weight_matrix, 1.0, 0.6, 0.0));
      array.markers.push_back(ring("avoidance", k, x, config.avoidance_radius_m, config.weight_matrix, 1.0, 0.0, 0.0));
      if (r.nearest_uncovered) {
        visualization_msgs::Marker target =
            marker("nearest_uncovered", k, visualization_msgs::Marker::SPHERE, 0.8, 0.0, 0.8);
        target.pose.position.x = r.nearest_uncovered->x();
        target.pose.position.y = r.nearest_uncovered->y();
        target.scale.x = target.scale.y = target.scale.z = 0.08;
        array.markers.push_back(target);
        visualization_msgs::Marker line =
            marker("nearest_uncovered_line", k, visualization_msgs::Marker::LINE_LIST, 0.8, 0.0, 0.8);
        geometry_msgs::Point a, b;
        a.x = x.x();
        a.y = x.y();
        b.x = r.nearest_uncovered->x();
        b.y = r.nearest_uncovered->y();
        line.points = {a, b};
        array.markers.push_back(line);
      }
    }
    for (size_t j = 0; j < scenario_.obstacles.size(); ++j) {
      const ObstacleConfig& o = scenario_.obstacles[j];
      const int id = static_cast<int>(j);
      array.markers.push_back(
          ring("obstacle_avoidance", id, o.position_m, o.avoidance_radius_m, o.weight_matrix, 0.5, 0.0, 0.0));
      array.markers.push_back(
          ring("obstacle_detection", id, o.position_m, o.detection_radius_m, o.weight_matrix, 0.6, 0.6, 0.6));
    }
    marker_publisher_.publish(array);
  }

  Options options_;
  Scenario scenario_;
  std::vector<RobotState> robots_;
  UnionObserver observer_;
  lcm::LCM lcm_;
  std::unique_ptr<lcm::LCM> map_lcm_;
  Rejections rejections_;
  Security security_;
  std::vector<ros::Subscriber> pose_subscribers_;
  std::vector<ros::Publisher> twist_publishers_;
  ros::Publisher grid_publisher_;
  ros::Publisher marker_publisher_;
  std::int64_t mocap_step_ = 0;
};

}  // namespace
}  // namespace copulacov::nodes

int main(int argc, char** argv) {
  using namespace copulacov::nodes;
  return run_ros_node("copulacov-ros-bridge", "copulacov_bridge", argc, argv,
                      [](ros::NodeHandle& node, const Parameters& parameters, const copulacov::Scenario& scenario) {
                        Options options;
                        options.frame_id = parameters.string("frame_id", options.frame_id);
                        options.pose_topic = parameters.string("pose_topic", options.pose_topic);
                        options.cmd_vel_topic = parameters.string("cmd_vel_topic", options.cmd_vel_topic);
                        options.lcm_url = parameters.string("lcm_url", options.lcm_url);
                        options.map_lcm_url = parameters.string("map_lcm_url", options.map_lcm_url);
                        options.team_file = parameters.string("team_file", "");
                        options.key_file = parameters.string("key_file", "");
                        options.insecure = parameters.boolean("insecure", false);
                        options.mocap_rate_hz = parameters.positive("mocap_rate_hz", options.mocap_rate_hz);
                        options.grid_rate_hz = parameters.positive("grid_rate_hz", options.grid_rate_hz);
                        options.marker_rate_hz = parameters.positive("marker_rate_hz", options.marker_rate_hz);
                        options.stale_timeout_s = parameters.positive("stale_timeout_s", options.stale_timeout_s);
                        options.command_timeout_s =
                            parameters.positive("command_timeout_s", std::max(0.3, 3.0 * scenario.simulation.dt_s));
                        ros::NodeHandle private_node("~");
                        Bridge bridge(options, scenario, node, private_node);
                        std::fprintf(stderr, "copulacov-ros-bridge: %zu robots of %s; poses from %s, commands to %s\n",
                                     scenario.robots.size(), scenario.source.c_str(), options.pose_topic.c_str(),
                                     options.cmd_vel_topic.c_str());
                        return bridge.run();
                      });
}
