#pragma once
// Conversions and checks shared by the ROS 1 nodes (copulacov-ros-bridge, copulacov-ros-unicycle-sim): ROS
// parameters into plain values, quaternions into headings, the fused coverage map into OccupancyGrid cells.
// Network input that fails a check throws InputError naming the value and the reason; the nodes count it
// (Rejections) and ignore it.

#include <ros/ros.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov::nodes {

/// A topic from a pattern with "{name}" standing for the robot's ROS name (e.g. "/{name}/pose").
std::string robot_topic(const std::string& pattern, const std::string& ros_name);

/// Heading θ ∈ [0, 2π) of a unit quaternion (x, y, z, w): the yaw of its rotation about the vertical axis.
/// Throws InputError for non-finite components or a norm outside 1 ± 0.1 (not a rotation).
double yaw_from_quaternion(double x, double y, double z, double w);

/// The quaternion (x, y, z, w) of a rotation by `yaw_rad` about the vertical axis.
std::vector<double> quaternion_from_yaw(double yaw_rad);

/// OccupancyGrid cells of a coverage map, row-major from grid point (0, 0) like the map's own cell index
/// i + j·nx: 100 where Q ≥ C* (covered), else ⌊100·Q/C*⌋ capped at 99, so the share of 100s is exactly the
/// map's covered share.
std::vector<std::int8_t> occupancy_cells(const CoverageMap& map);

/// Private (~) ROS parameters with defaults; a parameter of the wrong type or out of range throws InputError
/// naming it, its value and the reason.
class Parameters {
 public:
  explicit Parameters(const ros::NodeHandle& private_node) : node_(private_node) {}
  std::string string(const std::string& key, const std::string& fallback) const;
  /// A required string (throws InputError when missing).
  std::string required_string(const std::string& key) const;
  /// A boolean (true/false, as YAML and roslaunch give it, or the strings "true"/"false").
  bool boolean(const std::string& key, bool fallback) const;
  /// A number > 0 (integers accepted).
  double positive(const std::string& key, double fallback) const;
  std::vector<std::string> strings(const std::string& key) const;

 private:
  std::string name(const std::string& key) const { return node_.resolveName(key); }
  ros::NodeHandle node_;
};

/// Loads the scenario named by ~scenario (with ~set overrides, a list of "KEY=VALUE").
Scenario load_scenario_parameter(const Parameters& parameters);

/// Runs a ROS node's main: ros::init as `node_name`, SIGINT/SIGTERM ask it to stop (ros_node_stopping()), the
/// scenario from ~scenario, then `body(node handle, parameters, scenario)`. A bad parameter or scenario
/// (InputError) is one line on stderr naming it and exit code 2.
int run_ros_node(const std::string& executable, const std::string& node_name, int argc, char** argv,
                 const std::function<int(ros::NodeHandle&, const Parameters&, const Scenario&)>& body);
/// True once SIGINT or SIGTERM arrived.
bool ros_node_stopping();

}  // namespace copulacov::nodes
