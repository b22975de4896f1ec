// Fuzz tests of the message decoders the nodes run on network input (lcm_io): decode() followed by the
// checks each node applies (to_frame, to_map_sync + RobotAgent::merge, check_command, the status fields the
// simulator reads). Random bytes, truncated and extended valid encodings, byte flips, array counts
// overwritten on the wire (negative, huge, off by one) and field values mutated (NaN, ±inf, out-of-range
// ids, cells and layers). Every input must be accepted or rejected cleanly: InputError or a rejection,
// never another exception, a crash or (under the sanitizers) undefined behaviour. Seeded; counts are fixed.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/robot_agent.hpp"
#include "copulacov/scenario_loader.hpp"
#include "lcm_io.hpp"

namespace copulacov::nodes {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMutantsPerKind = 1500;

Scenario paper_scenario() {
  return load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml");
}

template <class Message>
std::vector<std::uint8_t> encode(const Message& msg) {
  std::vector<std::uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  return bytes;
}

// Offsets of the int32 array counts in an encoding, found by locating each count's value: the valid
// messages below use distinct, recognisable counts.
std::vector<size_t> find_int32(const std::vector<std::uint8_t>& bytes, std::int32_t value) {
  std::vector<size_t> at;
  for (size_t i = 8; i + 4 <= bytes.size(); ++i) {
    const std::uint32_t v = (std::uint32_t{bytes[i]} << 24) | (std::uint32_t{bytes[i + 1]} << 16) |
                            (std::uint32_t{bytes[i + 2]} << 8) | std::uint32_t{bytes[i + 3]};
    if (static_cast<std::int32_t>(v) == value) at.push_back(i);
  }
  return at;
}

void put_int32(std::vector<std::uint8_t>& bytes, size_t at, std::int32_t value) {
  const auto v = static_cast<std::uint32_t>(value);
  for (int b = 0; b < 4; ++b) bytes[at + static_cast<size_t>(b)] = static_cast<std::uint8_t>(v >> (24 - 8 * b));
}

double odd_double(std::mt19937& rng) {
  const double choices[] = {kNaN, kInf, -kInf, 1e308, -1e308, 0.0, -0.0, 5e-324, 1e9, -3.0};
  return choices[std::uniform_int_distribution<int>(0, 9)(rng)];
}

std::int32_t odd_int(std::mt19937& rng) {
  const std::int32_t choices[] = {-1,
                                  0,
                                  1,
                                  2,
                                  3,
                                  7,
                                  100,
                                  1 << 30,
                                  std::numeric_limits<std::int32_t>::max(),
                                  std::numeric_limits<std::int32_t>::min()};
  return choices[std::uniform_int_distribution<int>(0, 9)(rng)];
}

// Byte-level mutants of a valid encoding: random bytes, truncations, extensions, flips, counts rewritten.
std::vector<std::uint8_t> mutate_bytes(std::mt19937& rng, const std::vector<std::uint8_t>& valid,
                                       const std::vector<size_t>& count_offsets) {
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<std::uint8_t> out = valid;
  switch (std::uniform_int_distribution<int>(0, 5)(rng)) {
    case 0: {  // random bytes, sometimes behind the right fingerprint
      out.assign(static_cast<size_t>(std::uniform_int_distribution<int>(0, 300)(rng)), 0);
      for (auto& b : out) b = static_cast<std::uint8_t>(byte(rng));
      if (out.size() >= 8 && byte(rng) < 128) std::memcpy(out.data(), valid.data(), 8);
      break;
    }
    case 1:  // truncated
      out.resize(static_cast<size_t>(std::uniform_int_distribution<int>(0, static_cast<int>(valid.size()))(rng)));
      break;
    case 2: {  // extended
      const int extra = std::uniform_int_distribution<int>(1, 64)(rng);
      for (int i = 0; i < extra; ++i) out.push_back(static_cast<std::uint8_t>(byte(rng)));
      break;
    }
    case 3: {  // a few bytes flipped
      const int flips = std::uniform_int_distribution<int>(1, 8)(rng);
      for (int i = 0; i < flips; ++i) {
        out[static_cast<size_t>(std::uniform_int_distribution<int>(0, static_cast<int>(out.size()) - 1)(rng))] ^=
            static_cast<std::uint8_t>(1 + std::uniform_int_distribution<int>(0, 254)(rng));
      }
      break;
    }
    default: {  // an array count rewritten: negative, huge or off by one
      if (count_offsets.empty()) break;
      const size_t at = count_offsets[static_cast<size_t>(
          std::uniform_int_distribution<int>(0, static_cast<int>(count_offsets.size()) - 1)(rng))];
      const std::uint32_t old = (std::uint32_t{out[at]} << 24) | (std::uint32_t{out[at + 1]} << 16) |
                                (std::uint32_t{out[at + 2]} << 8) | std::uint32_t{out[at + 3]};
      const std::int32_t choices[] = {
          -1,      std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(),
          1 << 28, static_cast<std::int32_t>(old) + 1,       static_cast<std::int32_t>(old) - 1};
      put_int32(out, at, choices[std::uniform_int_distribution<int>(0, 5)(rng)]);
      break;
    }
  }
  return out;
}

struct Outcome {
  int accepted = 0;
  int undecodable = 0;
  int invalid = 0;
};

// Feeds kMutantsPerKind mutants of `valid` to decode() and then to `validate` (the node's checks): every other
// one a byte-level mutant (counts at `count_offsets` rewritten among them), the rest a copy of `valid` with
// fields changed by `mutate_fields(message, rng)` and encoded consistently. Only InputError may escape
// `validate`.
template <class Message, class MutateFields, class Validate>
Outcome fuzz(unsigned seed, const Message& valid, const std::vector<size_t>& count_offsets, const std::string& channel,
             MutateFields mutate_fields, Validate validate) {
  const std::vector<std::uint8_t> valid_bytes = encode(valid);
  std::mt19937 rng(seed);
  Rejections rejections("fuzz");
  Outcome outcome;
  for (int t = 0; t < kMutantsPerKind; ++t) {
    std::vector<std::uint8_t> bytes;
    if (t % 2 == 0) {
      bytes = mutate_bytes(rng, valid_bytes, count_offsets);
    } else {
      Message m = valid;
      mutate_fields(m, rng);
      bytes = encode(m);
    }
    lcm::ReceiveBuffer buffer{bytes.empty() ? nullptr : bytes.data(), static_cast<std::uint32_t>(bytes.size()), 0};
    Message msg;
    if (!decode(&buffer, channel, msg, rejections)) {
      ++outcome.undecodable;
      continue;
    }
    try {
      validate(msg);
      ++outcome.accepted;
    } catch (const InputError&) {
      ++outcome.invalid;
    }
  }
  EXPECT_EQ(rejections.total(), outcome.undecodable);
  return outcome;
}

TEST(LcmDecoders, ValidEncodingsWithLyingArrayCountsAreRejectedBeforeAllocating) {
  // The wire format puts each array's length in front of it; a count that the remaining bytes cannot hold
  // must be refused by decode() itself (the generated decoder would resize to it first).
  copulacov_msgs::map_sync_t msg{};
  msg.num_robots = 3;
  msg.versions = {1, 2, 3};
  msg.num_layers = 1;
  msg.layer_id = {1};
  msg.layer_version = {2};
  msg.layer_base_version = {0};
  msg.layer_cells = {2};
  msg.num_cells = 2;
  msg.cell = {10, 11};
  msg.value = {0.5, 0.25};
  const std::vector<std::uint8_t> valid = encode(msg);
  Rejections rejections("test");
  copulacov_msgs::map_sync_t out;
  {
    std::vector<std::uint8_t> copy = valid;
    lcm::ReceiveBuffer buffer{copy.data(), static_cast<std::uint32_t>(copy.size()), 0};
    ASSERT_TRUE(decode(&buffer, "MAP", out, rejections));
  }
  const size_t num_robots_at = find_int32(valid, 3).front();
  for (std::int32_t lie :
       {-1, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(), 1 << 27}) {
    std::vector<std::uint8_t> copy = valid;
    put_int32(copy, num_robots_at, lie);
    lcm::ReceiveBuffer buffer{copy.data(), static_cast<std::uint32_t>(copy.size()), 0};
    EXPECT_FALSE(decode(&buffer, "MAP", out, rejections)) << "num_robots = " << lie;
  }
  EXPECT_EQ(rejections.total(), 4);
}

TEST(LcmDecoders, MocapPosesFuzz) {
  const int robots = 3;
  Frame frame;
  frame.utime = 123;
  frame.step = 4;
  frame.covered_fraction = 0.5;
  frame.poses = {{Vector2d(1, 2), 0.5}, {Vector2d(3, 4), 1.5}, {Vector2d(5, 6), 2.5}};
  frame.tracked = {true, false, true};
  const copulacov_msgs::mocap_poses_t valid = to_message(frame);
  const std::vector<std::uint8_t> valid_bytes = encode(valid);
  const std::vector<size_t> counts = find_int32(valid_bytes, robots);
  ASSERT_FALSE(counts.empty());
  auto mutate_fields = [&](copulacov_msgs::mocap_poses_t& m, std::mt19937& rng) {
    const size_t i = static_cast<size_t>(std::uniform_int_distribution<int>(0, robots - 1)(rng));
    switch (std::uniform_int_distribution<int>(0, 5)(rng)) {
      case 0:
        m.robot_id[i] = odd_int(rng);
        break;
      case 1:
        m.x_m[i] = odd_double(rng);
        break;
      case 2:
        m.theta_rad[i] = odd_double(rng);
        break;
      case 3:
        m.tracked[i] = static_cast<std::int8_t>(odd_int(rng));
        break;
      case 4:
        m.covered_fraction = odd_double(rng);
        break;
      default:  // fewer or more robots than the scenario's
        m.num_robots = std::uniform_int_distribution<int>(0, 6)(rng);
        m.robot_id.resize(static_cast<size_t>(m.num_robots), 0);
        m.x_m.resize(static_cast<size_t>(m.num_robots), 0.0);
        m.y_m.resize(static_cast<size_t>(m.num_robots), 0.0);
        m.theta_rad.resize(static_cast<size_t>(m.num_robots), 0.0);
        m.tracked.resize(static_cast<size_t>(m.num_robots), 1);
        for (int k = 0; k < m.num_robots; ++k) m.robot_id[static_cast<size_t>(k)] = k;
    }
  };
  auto validate = [&](const copulacov_msgs::mocap_poses_t& m) {
    const Frame f = to_frame(m, robots);
    ASSERT_EQ(f.poses.size(), static_cast<size_t>(robots));
    for (int i = 0; i < robots; ++i) {
      if (!f.tracked[static_cast<size_t>(i)]) continue;
      EXPECT_TRUE(f.poses[static_cast<size_t>(i)].position_m.allFinite());
      EXPECT_GE(f.poses[static_cast<size_t>(i)].heading_rad, 0.0);
      EXPECT_LT(f.poses[static_cast<size_t>(i)].heading_rad, 2.0 * M_PI);
    }
  };
  const Outcome outcome = fuzz(2025, valid, counts, kMocapChannel, mutate_fields, validate);
  EXPECT_GT(outcome.accepted, 50);
  EXPECT_GT(outcome.undecodable, 200);
  EXPECT_GT(outcome.invalid, 50);
}

TEST(LcmDecoders, MapSyncFuzz) {
  const Scenario scenario = paper_scenario();
  RobotAgent sender(scenario, 1);
  for (int s = 0; s < 5; ++s) sender.sense({5.0 + 0.1 * s, 5.0}, 0.1);
  const copulacov_msgs::map_sync_t valid = to_message(sender.make_sync({0}, 7, 1), 99);
  ASSERT_EQ(valid.num_layers, 1);
  const std::vector<std::uint8_t> valid_bytes = encode(valid);
  // The counts: num_robots = 3, num_layers = 1, num_cells (and the one layer's cell count).
  std::vector<size_t> counts;
  for (std::int32_t c : {valid.num_robots, valid.num_layers, valid.num_cells}) {
    for (size_t at : find_int32(valid_bytes, c)) counts.push_back(at);
  }
  auto mutate_fields = [&](copulacov_msgs::map_sync_t& m, std::mt19937& rng) {
    const size_t c = static_cast<size_t>(std::uniform_int_distribution<int>(0, m.num_cells - 1)(rng));
    switch (std::uniform_int_distribution<int>(0, 9)(rng)) {
      case 0:
        m.sender_id = odd_int(rng);
        break;
      case 1:
        m.grid_nx = odd_int(rng);
        break;
      case 2:
        m.versions[static_cast<size_t>(std::uniform_int_distribution<int>(0, 2)(rng))] = odd_int(rng);
        break;
      case 3:
        m.layer_id[0] = odd_int(rng);
        break;
      case 4:
        m.layer_version[0] = odd_int(rng);
        m.layer_base_version[0] = odd_int(rng);
        break;
      case 5:
        m.layer_cells[0] = odd_int(rng);
        break;
      case 6:
        m.cell[c] = odd_int(rng);
        break;
      case 7:
        m.value[c] = odd_double(rng);
        break;
      case 8:  // the digest for more or fewer robots than the scenario has
        m.num_robots = std::uniform_int_distribution<int>(0, 6)(rng);
        m.versions.assign(static_cast<size_t>(m.num_robots), 1);
        break;
      default:  // a second layer whose cells overlap the first (the same cells twice)
        m.num_layers = 2;
        m.layer_id.push_back(odd_int(rng) & 3);
        m.layer_version.push_back(odd_int(rng));
        m.layer_base_version.push_back(odd_int(rng) & 7);
        m.layer_cells.push_back(m.num_cells);
        m.cell.insert(m.cell.end(), valid.cell.begin(), valid.cell.end());
        m.value.insert(m.value.end(), valid.value.begin(), valid.value.end());
        m.num_cells *= 2;
    }
  };
  long merged_cells = 0;
  RobotAgent dut(scenario, 0);
  auto validate = [&](const copulacov_msgs::map_sync_t& m) {
    merged_cells += dut.merge(to_map_sync(m));  // what robot_node does with a message from a robot in range
    const CoverageMap& q = dut.maps().map();
    EXPECT_TRUE(q.values().allFinite());
    EXPECT_TRUE(std::isfinite(q.error()));
    EXPECT_GE(q.uncovered_cells(), 0);
  };
  const Outcome outcome = fuzz(2026, valid, counts, kMapChannel, mutate_fields, validate);
  EXPECT_GT(outcome.accepted, 50);
  EXPECT_GT(outcome.undecodable, 200);
  EXPECT_GT(outcome.invalid, 200);
  EXPECT_GT(merged_cells, 0);
  for (int k = 0; k < dut.maps().robots(); ++k) {
    EXPECT_TRUE(dut.maps().layer(k).allFinite());
    EXPECT_GE(dut.maps().layer(k).minCoeff(), 0.0);
  }
}

TEST(LcmDecoders, VelocityCommandFuzz) {
  copulacov_msgs::velocity_command_t valid{};
  valid.utime = 5;
  valid.step = 6;
  valid.robot_id = 2;
  valid.u1_mps = 1.0;
  valid.u2_radps = -1.0;
  auto mutate_fields = [](copulacov_msgs::velocity_command_t& m, std::mt19937& rng) {
    const int field = std::uniform_int_distribution<int>(0, 2)(rng);
    if (field == 0) m.robot_id = odd_int(rng);
    if (field == 1) m.u1_mps = odd_double(rng);
    if (field == 2) m.u2_radps = odd_double(rng);
  };
  auto validate = [](const copulacov_msgs::velocity_command_t& m) {
    check_command(m, 3);
    EXPECT_TRUE(std::isfinite(m.u1_mps) && std::isfinite(m.u2_radps));
    EXPECT_TRUE(m.robot_id >= 0 && m.robot_id < 3);
  };
  const Outcome outcome = fuzz(2027, valid, {}, command_channel(2), mutate_fields, validate);
  EXPECT_GT(outcome.accepted, 50);
  EXPECT_GT(outcome.undecodable, 100);
  EXPECT_GT(outcome.invalid, 50);
}

TEST(LcmDecoders, RobotStatusFuzz) {
  // The simulator reads `active` and `covered_fraction` of a decoded status; a viewer reads the rest.
  copulacov_msgs::robot_status_t valid{};
  valid.robot_id = 1;
  valid.active = 1;
  valid.covered_fraction = 0.25;
  valid.num_robots = 3;
  valid.layer_versions = {4, 5, 6};
  valid.sensed_from_version = 4;
  valid.num_sensed = 2;
  valid.sensed_x_m = {1.0, 1.1};
  valid.sensed_y_m = {2.0, 2.1};
  valid.sensed_dt_s = {0.01, 0.01};
  std::vector<size_t> counts = find_int32(encode(valid), 3);
  for (size_t c : find_int32(encode(valid), 2)) counts.push_back(c);
  ASSERT_FALSE(counts.empty());
  auto mutate_fields = [](copulacov_msgs::robot_status_t& m, std::mt19937& rng) {
    m.covered_fraction = odd_double(rng);
    m.goal = odd_double(rng);
    m.values[std::uniform_int_distribution<int>(0, 3)(rng)] = odd_double(rng);
  };
  auto validate = [](const copulacov_msgs::robot_status_t& m) {
    EXPECT_EQ(m.layer_versions.size(), static_cast<size_t>(m.num_robots));
    EXPECT_EQ(m.sensed_dt_s.size(), static_cast<size_t>(m.num_sensed));
  };
  const Outcome outcome = fuzz(2028, valid, counts, status_channel(1), mutate_fields, validate);
  EXPECT_GT(outcome.accepted, 700);
  EXPECT_GT(outcome.undecodable, 200);
}

}  // namespace
}  // namespace copulacov::nodes
