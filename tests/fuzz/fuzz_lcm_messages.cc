// Coverage-guided fuzzing (libFuzzer) of every LCM message the nodes take from the network. The first byte
// picks the message type, the rest is the datagram; each is decoded as the nodes decode it (array counts
// checked against the bytes, then the generated decoder) and, when it decodes, checked as the nodes check it
// (to_frame for motion capture, to_map_sync and a merge into a robot's maps for map sync, check_command for
// commands, the array sizes of a status). Any outcome but acceptance, a rejection or InputError is a finding.
// Built and run by tools/fuzz.sh.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/robot_agent.hpp"
#include "copulacov/scenario_loader.hpp"
#include "lcm_io.hpp"

namespace {

using namespace copulacov;
using namespace copulacov::nodes;

const Scenario& scenario() {  // three robots, as the messages' seeds (tools/fuzz.sh)
  static const Scenario s = load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml");
  return s;
}

void finding(const char* what) {
  std::fprintf(stderr, "fuzz_lcm_messages: %s\n", what);
  std::abort();
}

template <class Message, class Check>
void run(const std::uint8_t* data, std::size_t size, const std::string& channel, Check check) {
  static Rejections rejections("fuzz");
  lcm::ReceiveBuffer buffer{const_cast<std::uint8_t*>(data), static_cast<std::uint32_t>(size), 0};
  Message msg;
  if (!decode(&buffer, channel, msg, rejections)) return;
  try {
    check(msg);
  } catch (const InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int robots = static_cast<int>(scenario().robots.size());
  const std::uint8_t kind = data[0] % 5;
  ++data;
  --size;
  switch (kind) {
    case 0:
      run<copulacov_msgs::mocap_poses_t>(data, size, kMocapChannel, [&](const auto& m) {
        const Frame f = to_frame(m, robots);
        for (std::size_t i = 0; i < f.poses.size(); ++i) {
          const Pose& p = f.poses[i];
          if (f.tracked[i] &&
              !(std::isfinite(p.position_m.x()) && std::isfinite(p.position_m.y()) && std::isfinite(p.heading_rad))) {
            finding("a non-finite tracked pose accepted");
          }
        }
      });
      break;
    case 1: {
      static RobotAgent agent(scenario(), 0);
      run<copulacov_msgs::map_sync_t>(data, size, kMapChannel, [&](const auto& m) {
        agent.merge(to_map_sync(m));  // what robot_node does with a message from a robot in range
        if (!std::isfinite(agent.maps().map().error())) finding("a merge made the coverage error non-finite");
      });
      break;
    }
    case 2:
      run<copulacov_msgs::velocity_command_t>(data, size, command_channel(1), [&](const auto& m) {
        check_command(m, robots);
        if (!std::isfinite(m.u1_mps) || !std::isfinite(m.u2_radps)) finding("a non-finite command accepted");
      });
      break;
    case 4: {
      // A signed envelope as every node opens it first (signing.hpp): parsed, sized and verified, never trusted.
      static Verifier verifier = [] {
        Team team;
        for (int id = 0; id < 4; ++id) {
          Sender s{id, "s" + std::to_string(id), id == 0 ? Role::kMocap : Role::kRobot, id - 1, {}};
          generate_key(s);
          team.senders.push_back(s);
        }
        return Verifier(team);
      }();
      std::vector<std::uint8_t> payload;
      verifier.open(kMocapChannel, data, size, payload);
      break;
    }
    default:
      run<copulacov_msgs::robot_status_t>(data, size, status_channel(1), [&](const auto& m) {
        if (m.layer_versions.size() != static_cast<std::size_t>(m.num_robots) ||
            m.sensed_dt_s.size() != static_cast<std::size_t>(m.num_sensed)) {
          finding("a status whose arrays disagree with their counts decoded");
        }
      });
  }
  return 0;
}
