// Cost of signed envelopes (docs/security.md) per message, beside what a node already spends on the message:
// encoding it (publisher) and decoding it (receiver); signing and verifying alone; and a control step's two
// messages under one signature. Messages as on Experiment 1 at 100 Hz: a command, a
// three-robot motion-capture frame, and a map message of 1,000 cells.

#include <benchmark/benchmark.h>

#include <vector>

#include "copulacov_msgs/map_sync_t.hpp"
#include "copulacov_msgs/mocap_poses_t.hpp"
#include "copulacov_msgs/velocity_command_t.hpp"
#include "signing.hpp"

namespace {

using namespace copulacov::nodes;

struct Fixture {
  Team team;
  std::vector<PrivateKey> keys;
  Fixture() {
    Sender mocap{0, "mocap", Role::kMocap, -1, {}};
    Sender robot{1, "robot0", Role::kRobot, 0, {}};
    keys.push_back(generate_key(mocap));
    keys.push_back(generate_key(robot));
    team.senders = {mocap, robot};
  }
};

template <class Message>
std::vector<std::uint8_t> encoded(const Message& m) {
  std::vector<std::uint8_t> bytes(static_cast<size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

copulacov_msgs::mocap_poses_t frame() {
  copulacov_msgs::mocap_poses_t m;
  m.num_robots = 3;
  m.robot_id = {0, 1, 2};
  m.x_m = {1, 2, 3};
  m.y_m = {1, 2, 3};
  m.theta_rad = {0, 1, 2};
  m.tracked = {1, 1, 1};
  return m;
}

copulacov_msgs::map_sync_t map_message() {
  copulacov_msgs::map_sync_t m;
  m.num_robots = 3;
  m.versions = {1, 2, 3};
  m.num_layers = 1;
  m.layer_id = {0};
  m.layer_version = {2};
  m.layer_base_version = {1};
  m.layer_cells = {1000};
  m.num_cells = 1000;
  for (int c = 0; c < 1000; ++c) {
    m.cell.push_back(c);
    m.value.push_back(0.5);
  }
  return m;
}

template <class Message>
void encode_decode(benchmark::State& state, const Message& m) {
  for (auto _ : state) {
    const auto bytes = encoded(m);
    Message out;
    benchmark::DoNotOptimize(out.decode(bytes.data(), 0, static_cast<int>(bytes.size())));
  }
}

template <class Message>
void sign_verify(benchmark::State& state, const Message& m, int key, const char* channel) {
  Fixture f;
  Signer signer(f.team, f.keys[static_cast<size_t>(key)]);
  Verifier verifier(f.team);
  std::vector<std::uint8_t> payload;
  for (auto _ : state) {
    const auto bytes = encoded(m);
    const auto envelope = signer.wrap(channel, bytes.data(), bytes.size());
    benchmark::DoNotOptimize(verifier.open(channel, envelope.data(), envelope.size(), payload));
    Message out;
    benchmark::DoNotOptimize(out.decode(payload.data(), 0, static_cast<int>(payload.size())));
  }
}

// Each side alone: the publisher's wrap (encode, sign) and the receiver's open (verify, decode).
template <class Message>
void sign_only(benchmark::State& state, const Message& m, int key, const char* channel) {
  Fixture f;
  Signer signer(f.team, f.keys[static_cast<size_t>(key)]);
  for (auto _ : state) {
    const auto bytes = encoded(m);
    benchmark::DoNotOptimize(signer.wrap(channel, bytes.data(), bytes.size()));
  }
}

template <class Message>
void verify_only(benchmark::State& state, const Message& m, int key, const char* channel) {
  Fixture f;
  Signer signer(f.team, f.keys[static_cast<size_t>(key)]);
  std::vector<std::vector<std::uint8_t>> envelopes;
  const auto bytes = encoded(m);
  for (int k = 0; k < 200000; ++k) envelopes.push_back(signer.wrap(channel, bytes.data(), bytes.size()));
  Verifier verifier(f.team);
  std::vector<std::uint8_t> payload;
  std::size_t next = 0;
  for (auto _ : state) {
    if (next == envelopes.size()) state.SkipWithError("more iterations than envelopes made");
    const auto& envelope = envelopes[next++ % envelopes.size()];
    benchmark::DoNotOptimize(verifier.open(channel, envelope.data(), envelope.size(), payload));
    Message out;
    benchmark::DoNotOptimize(out.decode(payload.data(), 0, static_cast<int>(payload.size())));
  }
}

copulacov_msgs::velocity_command_t command() {
  copulacov_msgs::velocity_command_t c;
  c.robot_id = 0;
  return c;
}

void BM_Command_Bare(benchmark::State& s) { encode_decode(s, command()); }
void BM_Command_Signed(benchmark::State& s) { sign_verify(s, command(), 1, "COPULACOV_CMD_0"); }
// A robot's control step: its command and its status (here a second command's bytes), signed together.
void BM_CommandAndStatus_SignTogether(benchmark::State& state) {
  Fixture f;
  Signer signer(f.team, f.keys[1]);
  const std::string cmd = "COPULACOV_CMD_0";
  const std::string status = "COPULACOV_STATUS_0";
  for (auto _ : state) {
    const auto a = encoded(command());
    const auto b = encoded(command());
    benchmark::DoNotOptimize(signer.wrap({{&cmd, a.data(), a.size()}, {&status, b.data(), b.size()}}));
  }
}

void BM_Command_Sign(benchmark::State& s) { sign_only(s, command(), 1, "COPULACOV_CMD_0"); }
void BM_Command_Verify(benchmark::State& s) { verify_only(s, command(), 1, "COPULACOV_CMD_0"); }
void BM_Frame_Bare(benchmark::State& s) { encode_decode(s, frame()); }
void BM_Frame_Signed(benchmark::State& s) { sign_verify(s, frame(), 0, "COPULACOV_MOCAP"); }
void BM_Map1000_Bare(benchmark::State& s) { encode_decode(s, map_message()); }
void BM_Map1000_Signed(benchmark::State& s) { sign_verify(s, map_message(), 1, "COPULACOV_MAP"); }

BENCHMARK(BM_Command_Bare);
BENCHMARK(BM_Command_Signed);
BENCHMARK(BM_Command_Sign);
BENCHMARK(BM_CommandAndStatus_SignTogether);
BENCHMARK(BM_Command_Verify)->Iterations(20000);
BENCHMARK(BM_Frame_Bare);
BENCHMARK(BM_Frame_Signed);
BENCHMARK(BM_Map1000_Bare);
BENCHMARK(BM_Map1000_Signed);

}  // namespace

BENCHMARK_MAIN();
