#include "lcm_io.hpp"

#include <poll.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>

#include "copulacov/errors.hpp"

namespace copulacov::nodes {

namespace {
CLI::Validator finite_number_at_least(double lo, bool open, const char* what) {
  return CLI::Validator(
      [lo, open, what](std::string& text) -> std::string {
        double x = 0.0;
        std::size_t used = 0;
        try {
          x = std::stod(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != text.size() || text.empty()) return "'" + text + "' is not a number";
        if (!std::isfinite(x) || (open ? !(x > lo) : !(x >= lo))) return "'" + text + "': must be " + what;
        return {};
      },
      "NUMBER");
}
}  // namespace

const CLI::Validator& finite_positive() {
  static const CLI::Validator v = finite_number_at_least(0.0, true, "a finite number > 0");
  return v;
}

const CLI::Validator& finite_non_negative() {
  static const CLI::Validator v = finite_number_at_least(0.0, false, "a finite number >= 0");
  return v;
}

void Rejections::reject(const std::string& kind, const std::string& why) {
  ++total_;
  if (counts_[kind]++ == 0) {
    std::fprintf(stderr, "%s: ignoring %s (%s); further ones are counted silently\n", node_.c_str(), kind.c_str(),
                 why.c_str());
  }
}

Security::Security(const Team& team, const PrivateKey& key)
    : signer_(std::make_shared<Signer>(team, key)), verifier_(std::make_shared<Verifier>(team)) {}

namespace {

// The ttl of a udpm:// URL (LCM's default is 0: the datagrams stay on this machine).
int url_ttl(const std::string& url) {
  const auto at = url.find("ttl=");
  if (url.rfind("udpm://", 0) != 0 && url.rfind("mpudpm://", 0) != 0) return 0;
  if (at == std::string::npos) return 0;
  try {
    return std::stoi(url.substr(at + 4));
  } catch (const std::exception&) {
    return 1;  // unreadable: assume it may leave
  }
}

}  // namespace

Security Security::from_options(const std::string& node, const std::string& team_file, const std::string& key_file,
                                const std::vector<std::string>& lcm_urls, bool insecure) {
  if (team_file.empty() != key_file.empty()) throw InputError("--team and --key: give both or neither");
  if (!team_file.empty()) return Security(Team::load(team_file), PrivateKey::load(key_file));
  for (std::string url : lcm_urls) {
    if (url.empty() && std::getenv("LCM_DEFAULT_URL")) url = std::getenv("LCM_DEFAULT_URL");
    if (url_ttl(url) > 0 && !insecure) {
      throw InputError("LCM URL " + url +
                       ": ttl > 0 sends unsigned messages off this machine, where anybody "
                       "could forge them; give --team and --key (docs/security.md), or --insecure");
    }
  }
  std::fprintf(stderr,
               "%s: warning: messages are not signed (no --team/--key): any process on this machine's LCM "
               "group could forge them (docs/security.md)\n",
               node.c_str());
  return Security();
}

bool Security::open(const lcm::ReceiveBuffer* buffer, const std::string& channel, const std::uint8_t*& message,
                    std::size_t& message_size, Rejections& rejections) {
  const auto* bytes = static_cast<const std::uint8_t*>(buffer->data);
  if (!verifier_) {
    message = bytes;
    message_size = buffer->data_size;
    return true;
  }
  const std::optional<Refusal> refused = verifier_->open(channel, bytes, buffer->data_size, message, message_size);
  if (refused) {
    rejections.reject(std::string(refusal_name(*refused)) + " on " + channel,
                      std::to_string(buffer->data_size) + " bytes");
    return false;
  }
  return true;
}

bool Security::from_self(const lcm::ReceiveBuffer* buffer) const {
  if (!signer_) return false;
  const std::optional<int> sender = claimed_sender(static_cast<const std::uint8_t*>(buffer->data), buffer->data_size);
  return sender && *sender == signer_->sender();
}

void add_security_options(CLI::App& app, std::string& team_file, std::string& key_file, bool& insecure) {
  app.add_option("--team", team_file, "team file: every sender's id, role and public key (docs/security.md)")
      ->check(CLI::ExistingFile);
  app.add_option("--key", key_file, "this process's private key file (readable by its owner only)")
      ->check(CLI::ExistingFile);
  app.add_flag("--insecure", insecure, "without --team/--key, run even when the LCM URL can leave this machine");
}

std::array<std::int64_t, kNumRefusals> Security::refused() const {
  return verifier_ ? verifier_->refused() : std::array<std::int64_t, kNumRefusals>{};
}

namespace {

// One array group of a message layout: `fixed_bytes` of scalar fields, an int32 count, then count elements
// of `element_bytes` each (the arrays sized by that count, side by side).
struct ArrayGroup {
  std::size_t fixed_bytes;
  std::size_t element_bytes;
};

bool groups_fit(const void* data, std::size_t size, std::initializer_list<ArrayGroup> groups) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::size_t pos = 8;  // the type fingerprint
  for (const ArrayGroup& group : groups) {
    pos += group.fixed_bytes;
    if (pos + 4 > size) return false;
    const std::uint32_t big_endian = (std::uint32_t{bytes[pos]} << 24) | (std::uint32_t{bytes[pos + 1]} << 16) |
                                     (std::uint32_t{bytes[pos + 2]} << 8) | std::uint32_t{bytes[pos + 3]};
    const auto count = static_cast<std::int32_t>(big_endian);
    pos += 4;
    if (count < 0 || static_cast<std::size_t>(count) > (size - pos) / group.element_bytes) return false;
    pos += static_cast<std::size_t>(count) * group.element_bytes;
  }
  return true;
}

// Bytes of the scalar fields before the first count: an encoding with empty arrays is the fingerprint, those
// fields and the counts.
template <class Message>
std::size_t scalar_bytes(int counts) {
  return static_cast<std::size_t>(Message().getEncodedSize()) - 8 - 4 * static_cast<std::size_t>(counts);
}

}  // namespace

bool array_counts_fit(const copulacov_msgs::mocap_poses_t*, const void* data, std::size_t size) {
  // robot_id int32, x_m, y_m, theta_rad double, tracked int8 per robot.
  static const std::size_t fixed = scalar_bytes<copulacov_msgs::mocap_poses_t>(1);
  return groups_fit(data, size, {{fixed, 4 + 3 * 8 + 1}});
}

bool array_counts_fit(const copulacov_msgs::map_sync_t*, const void* data, std::size_t size) {
  // versions int64 per robot; layer_id int32, layer_version and layer_base_version int64, layer_cells int32
  // per layer; cell int32, value double per cell.
  static const std::size_t fixed = scalar_bytes<copulacov_msgs::map_sync_t>(3);
  return groups_fit(data, size, {{fixed, 8}, {0, 4 + 8 + 8 + 4}, {0, 4 + 8}});
}

bool array_counts_fit(const copulacov_msgs::robot_status_t*, const void* data, std::size_t size) {
  // layer_versions int64 per robot; then sensed_from_version (int64) and x, y, dt (double) per credit.
  static const std::size_t fixed = scalar_bytes<copulacov_msgs::robot_status_t>(2) - 8;
  return groups_fit(data, size, {{fixed, 8}, {8, 3 * 8}});
}

Frame to_frame(const copulacov_msgs::mocap_poses_t& msg, int robots) {
  if (msg.num_robots < 0 || static_cast<size_t>(msg.num_robots) != msg.robot_id.size()) {
    throw InputError("poses: inconsistent array sizes");
  }
  Frame frame;
  frame.utime = msg.utime;
  frame.step = msg.step;
  frame.last = msg.last_frame != 0;
  frame.covered_fraction = msg.covered_fraction;
  frame.poses.assign(static_cast<size_t>(robots), Pose{});
  frame.tracked.assign(static_cast<size_t>(robots), false);
  std::vector<bool> seen(static_cast<size_t>(robots), false);
  for (int i = 0; i < msg.num_robots; ++i) {
    const int id = msg.robot_id[static_cast<size_t>(i)];
    if (id < 0 || id >= robots) throw InputError("poses: unknown robot id " + std::to_string(id));
    if (seen[static_cast<size_t>(id)]) throw InputError("poses: robot id " + std::to_string(id) + " twice");
    seen[static_cast<size_t>(id)] = true;
    const double x = msg.x_m[static_cast<size_t>(i)];
    const double y = msg.y_m[static_cast<size_t>(i)];
    const double theta = msg.theta_rad[static_cast<size_t>(i)];
    const bool tracked = msg.tracked[static_cast<size_t>(i)] != 0;
    if (tracked && !(std::isfinite(x) && std::isfinite(y) && std::isfinite(theta))) {
      throw InputError("poses: robot " + std::to_string(id) + " has a non-finite pose");
    }
    frame.poses[static_cast<size_t>(id)] = {Vector2d(x, y), tracked ? wrap_to_two_pi(theta) : 0.0};
    frame.tracked[static_cast<size_t>(id)] = tracked;
  }
  return frame;
}

copulacov_msgs::mocap_poses_t to_message(const Frame& frame) {
  copulacov_msgs::mocap_poses_t msg;
  msg.utime = frame.utime;
  msg.step = frame.step;
  msg.last_frame = frame.last ? 1 : 0;
  msg.covered_fraction = frame.covered_fraction;
  msg.num_robots = static_cast<int32_t>(frame.poses.size());
  for (size_t i = 0; i < frame.poses.size(); ++i) {
    msg.robot_id.push_back(static_cast<int32_t>(i));
    msg.x_m.push_back(frame.poses[i].position_m.x());
    msg.y_m.push_back(frame.poses[i].position_m.y());
    msg.theta_rad.push_back(frame.poses[i].heading_rad);
    msg.tracked.push_back(frame.tracked[i] ? 1 : 0);
  }
  return msg;
}

MapSync to_map_sync(const copulacov_msgs::map_sync_t& msg) {
  MapSync sync;
  sync.sender = msg.sender_id;
  sync.step = msg.step;
  sync.round = msg.round;
  sync.grid_nx = msg.grid_nx;
  sync.grid_ny = msg.grid_ny;
  sync.versions.assign(msg.versions.begin(), msg.versions.end());
  std::int64_t offset = 0;
  for (int i = 0; i < msg.num_layers; ++i) {
    const std::int64_t count = msg.layer_cells[static_cast<size_t>(i)];
    if (count < 0 || offset + count > msg.num_cells) throw InputError("map sync: layer cell counts exceed num_cells");
    MapSync::Layer layer;
    layer.id = msg.layer_id[static_cast<size_t>(i)];
    layer.version = msg.layer_version[static_cast<size_t>(i)];
    layer.base_version = msg.layer_base_version[static_cast<size_t>(i)];
    layer.cells.assign(msg.cell.begin() + offset, msg.cell.begin() + offset + count);
    layer.values.assign(msg.value.begin() + offset, msg.value.begin() + offset + count);
    sync.layers.push_back(std::move(layer));
    offset += count;
  }
  if (offset != msg.num_cells) throw InputError("map sync: layer cell counts do not add up to num_cells");
  return sync;
}

copulacov_msgs::map_sync_t to_message(const MapSync& sync, std::int64_t utime) {
  copulacov_msgs::map_sync_t msg;
  msg.utime = utime;
  msg.sender_id = sync.sender;
  msg.step = sync.step;
  msg.round = sync.round;
  msg.grid_nx = sync.grid_nx;
  msg.grid_ny = sync.grid_ny;
  msg.num_robots = static_cast<int32_t>(sync.versions.size());
  msg.versions.assign(sync.versions.begin(), sync.versions.end());
  msg.num_layers = static_cast<int32_t>(sync.layers.size());
  msg.num_cells = 0;
  for (const MapSync::Layer& layer : sync.layers) {
    msg.layer_id.push_back(layer.id);
    msg.layer_version.push_back(layer.version);
    msg.layer_base_version.push_back(layer.base_version);
    msg.layer_cells.push_back(static_cast<int32_t>(layer.cells.size()));
    msg.cell.insert(msg.cell.end(), layer.cells.begin(), layer.cells.end());
    msg.value.insert(msg.value.end(), layer.values.begin(), layer.values.end());
    msg.num_cells += static_cast<int32_t>(layer.cells.size());
  }
  return msg;
}

void check_command(const copulacov_msgs::velocity_command_t& msg, int robots) {
  if (msg.robot_id < 0 || msg.robot_id >= robots)
    throw InputError("command: unknown robot id " + std::to_string(msg.robot_id));
  if (!std::isfinite(msg.u1_mps) || !std::isfinite(msg.u2_radps)) throw InputError("command: non-finite speeds");
}

void handle_any(const std::vector<lcm::LCM*>& instances, int timeout_ms) {
  std::vector<pollfd> fds;
  fds.reserve(instances.size());
  for (lcm::LCM* lc : instances) fds.push_back({lc->getFileno(), POLLIN, 0});
  if (poll(fds.data(), fds.size(), timeout_ms) <= 0) return;
  for (size_t i = 0; i < fds.size(); ++i) {
    if (fds[i].revents & POLLIN) instances[i]->handle();
  }
}

int run_node(const std::string& name, CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  // roslaunch appends ROS remapping arguments (__name:=NODE, __log:=FILE) to every node it starts.
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i > 0 && arg.rfind("__", 0) == 0 && arg.find(":=") != std::string::npos) continue;
    args.push_back(argv[i]);
  }
  try {
    app.parse(static_cast<int>(args.size()), args.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return body();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 2;
  }
}

std::int64_t wall_utime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace copulacov::nodes
