#pragma once
// Conversions between LCM messages (copulacov_msgs) and the core's structs, with the checks every node applies
// to network input: a malformed message is counted, reported once per kind, and ignored.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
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
#include "signing.hpp"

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

/// How a node signs what it publishes and checks what it receives (docs/security.md). Without a team it
/// publishes and takes bare messages, as LCM does; with one, it publishes signed envelopes and takes only
/// envelopes that a Verifier opens, counting refusals by kind.
class Security {
 public:
  Security() = default;
  Security(const Team& team, const PrivateKey& key);

  /// From a node's options: --team FILE and --key FILE, both or neither. Without them the node warns once, and
  /// refuses to start (InputError) when one of `lcm_urls` can leave the machine (ttl > 0) unless `insecure`
  /// (an empty URL is $LCM_DEFAULT_URL or LCM's default, ttl 0).
  static Security from_options(const std::string& node, const std::string& team_file, const std::string& key_file,
                               const std::vector<std::string>& lcm_urls, bool insecure);

  bool signing() const { return signer_ != nullptr; }

  template <class Message>
  void publish(lcm::LCM& lcm, const std::string& channel, const Message& msg) {
    if (!signer_) {
      lcm.publish(channel, &msg);
      return;
    }
    const std::vector<std::uint8_t> bytes = encoded(msg);
    const std::vector<std::uint8_t> envelope = signer_->wrap(channel, bytes.data(), bytes.size());
    lcm.publish(channel, envelope.data(), static_cast<unsigned int>(envelope.size()));
  }

  /// Two messages published at the same instant, under one signature when signing.
  template <class First, class Second>
  void publish(lcm::LCM& lcm, const std::string& first_channel, const First& first, const std::string& second_channel,
               const Second& second) {
    if (!signer_) {
      lcm.publish(first_channel, &first);
      lcm.publish(second_channel, &second);
      return;
    }
    const std::vector<std::uint8_t> a = encoded(first);
    const std::vector<std::uint8_t> b = encoded(second);
    const auto envelopes = signer_->wrap({{&first_channel, a.data(), a.size()}, {&second_channel, b.data(), b.size()}});
    lcm.publish(first_channel, envelopes[0].data(), static_cast<unsigned int>(envelopes[0].size()));
    lcm.publish(second_channel, envelopes[1].data(), static_cast<unsigned int>(envelopes[1].size()));
  }

  /// Whether `buffer` is an envelope that claims to come from this node itself (its own multicast echo, which
  /// it has no use for: skipped before anything is verified). Always false without a team.
  bool from_self(const lcm::ReceiveBuffer* buffer) const;

  /// The bytes of the message in `buffer` as the node may decode them (`message`, `message_size`): the payload of
  /// a genuine, fresh envelope (signed; inside `buffer`), or the datagram itself (unsigned). False, counted and
  /// reported once per kind, when refused.
  bool open(const lcm::ReceiveBuffer* buffer, const std::string& channel, const std::uint8_t*& message,
            std::size_t& message_size, Rejections& rejections);

  /// Refusals by kind (Refusal), all zero without a team.
  std::array<std::int64_t, kNumRefusals> refused() const;

 private:
  std::shared_ptr<Signer> signer_;
  std::shared_ptr<Verifier> verifier_;

  template <class Message>
  static std::vector<std::uint8_t> encoded(const Message& msg) {
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
    msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    return bytes;
  }
};

/// --team FILE, --key FILE and --insecure, as every node takes them (Security::from_options).
void add_security_options(CLI::App& app, std::string& team_file, std::string& key_file, bool& insecure);

/// Decodes a raw buffer into `msg`; false (and a rejection) when the bytes are not a valid message, or when
/// `security` refuses them.
template <class Message>
bool decode(const lcm::ReceiveBuffer* buffer, const std::string& channel, Message& msg, Rejections& rejections,
            Security& security) {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  if (!security.open(buffer, channel, data, size, rejections)) return false;
  if (!array_counts_fit(&msg, data, size) || msg.decode(data, 0, static_cast<int>(size)) < 0) {
    rejections.reject("undecodable bytes on " + channel, std::to_string(size) + " bytes");
    return false;
  }
  return true;
}

/// The same for a node that takes only bare messages (tests, tools).
template <class Message>
bool decode(const lcm::ReceiveBuffer* buffer, const std::string& channel, Message& msg, Rejections& rejections) {
  static Security unsigned_messages;
  return decode(buffer, channel, msg, rejections, unsigned_messages);
}

/// A motion-capture frame as the core sees it.
struct Frame {
  std::int64_t utime = 0;
  std::int64_t step = 0;
  bool last = false;
  double covered_fraction = std::numeric_limits<double>::quiet_NaN();
  std::vector<Pose> poses;    // by robot id
  std::vector<bool> tracked;  // by robot id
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
