#pragma once
// Conversions between LCM messages (copulacov_msgs) and the core's structs, with the checks every node applies
// to network input: a malformed message is counted, reported once per kind, and ignored.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>

#include "copulacov/controller.hpp"
#include "copulacov/robot_agent.hpp"
#include "copulacov_msgs/map_sync_t.hpp"
#include "copulacov_msgs/mocap_poses_t.hpp"
#include "copulacov_msgs/robot_status_t.hpp"
#include "copulacov_msgs/velocity_command_t.hpp"

namespace copulacov::nodes {

inline const std::string kMocapChannel = "COPULACOV_MOCAP";
inline const std::string kMapChannel = "COPULACOV_MAP";
inline std::string command_channel(int robot) { return "COPULACOV_CMD_" + std::to_string(robot); }
inline std::string status_channel(int robot) { return "COPULACOV_STATUS_" + std::to_string(robot); }

/// Counts rejected input by kind and reports each kind once on stderr.
class Rejections {
 public:
  explicit Rejections(std::string node) : node_(std::move(node)) {}
  void reject(const std::string& kind, const std::string& why);
  std::int64_t total() const { return total_; }
  const std::map<std::string, std::int64_t>& counts() const { return counts_; }

 private:
  std::string node_;
  std::map<std::string, std::int64_t> counts_;
  std::int64_t total_ = 0;
};

/// Whether every array count in an encoded message is >= 0 and fits the bytes that follow it. The generated
/// decoders resize their vectors to a count read from the wire before they check the buffer holds that
/// many elements: a negative count throws std::length_error out of the LCM callback, and a 40-byte datagram
/// claiming 2^31 - 1 cells would allocate and zero gigabytes.
bool array_counts_fit(const copulacov_msgs::mocap_poses_t*, const void* data, std::size_t size);
bool array_counts_fit(const copulacov_msgs::map_sync_t*, const void* data, std::size_t size);
bool array_counts_fit(const copulacov_msgs::robot_status_t*, const void* data, std::size_t size);
inline bool array_counts_fit(const copulacov_msgs::velocity_command_t*, const void*, std::size_t) { return true; }

/// Decodes a raw buffer into `msg`; false (and a rejection) when the bytes are not a valid message.
template <class Message>
bool decode(const lcm::ReceiveBuffer* buffer, const std::string& channel, Message& msg, Rejections& rejections) {
  if (!array_counts_fit(&msg, buffer->data, buffer->data_size) ||
      msg.decode(buffer->data, 0, static_cast<int>(buffer->data_size)) < 0) {
    rejections.reject("undecodable bytes on " + channel, std::to_string(buffer->data_size) + " bytes");
    return false;
  }
  return true;
}

/// A motion-capture frame as the core sees it.
struct Frame {
  std::int64_t utime = 0;
  std::int64_t step = 0;
  bool last = false;
  double covered_fraction = std::numeric_limits<double>::quiet_NaN();
  std::vector<Pose> poses;       // by robot id
  std::vector<bool> tracked;     // by robot id
};

/// Checks a poses message against the scenario's robot count; throws InputError naming the problem.
Frame to_frame(const copulacov_msgs::mocap_poses_t& msg, int robots);
copulacov_msgs::mocap_poses_t to_message(const Frame& frame);

MapSync to_map_sync(const copulacov_msgs::map_sync_t& msg);  // throws InputError on inconsistent sizes
copulacov_msgs::map_sync_t to_message(const MapSync& sync, std::int64_t utime);

/// Checks a command (finite, known robot id, within |u1| ≤ k, |u2| ≤ k_θ + tolerance is not enforced here).
void check_command(const copulacov_msgs::velocity_command_t& msg, int robots);

/// Waits up to `timeout_ms` for traffic on any of these LCM instances and handles what arrived.
void handle_any(const std::vector<lcm::LCM*>& instances, int timeout_ms);

/// A command-line check for a finite number > 0 (CLI11's PositiveNumber lets "nan" and "inf" through).
const CLI::Validator& finite_positive();
/// The same for a finite number >= 0.
const CLI::Validator& finite_non_negative();

/// Runs a node's main: parses the command line (usage errors exit 2; ROS remapping arguments such as
/// __name:=NODE, which roslaunch appends, are ignored), then `body()`; a bad input
/// (InputError: scenario, option, URL) is one line on stderr and exit code 2.
int run_node(const std::string& name, CLI::App& app, int argc, char** argv, const std::function<int()>& body);

/// Wall-clock microseconds since the epoch.
std::int64_t wall_utime();

}  // namespace copulacov::nodes
