// Signed envelopes (signing.hpp, docs/security.md): a genuine envelope opens to its payload; every forgery is
// refused and counted by kind (unsigned, bad signature, unknown sender, wrong role for the channel, replay,
// stale epoch); reordering within the window is accepted; key files readable by others are refused.

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov_msgs/signed_envelope_t.hpp"
#include "signing.hpp"

namespace copulacov::nodes {
namespace {

struct TestTeam {
  Team team;
  std::vector<PrivateKey> keys;  // by sender id
};

// Sender 0: motion capture; 1–3: the controllers of robots 0–2; 4: the launcher.
TestTeam make_team() {
  TestTeam t;
  std::vector<Sender> senders(5);
  senders[0] = {0, "mocap", Role::kMocap, -1, {}};
  for (int k = 0; k < 3; ++k)
    senders[static_cast<size_t>(k + 1)] = {k + 1, "robot" + std::to_string(k), Role::kRobot, k, {}};
  senders[4] = {4, "launcher", Role::kLauncher, -1, {}};
  for (Sender& s : senders) t.keys.push_back(generate_key(s));
  t.team.senders = senders;
  return t;
}

const std::vector<std::uint8_t> kPayload{0x12, 0x34, 0x56, 0x78, 0x9a, 0xbc, 0xde, 0xf0, 1, 2, 3};

std::optional<Refusal> open(Verifier& v, const std::string& channel, const std::vector<std::uint8_t>& bytes,
                            std::vector<std::uint8_t>* payload = nullptr) {
  std::vector<std::uint8_t> out;
  auto r = v.open(channel, bytes.data(), bytes.size(), out);
  if (payload) *payload = out;
  return r;
}

TEST(Signing, AGenuineEnvelopeOpensToItsPayload) {
  TestTeam t = make_team();
  Signer robot1(t.team, t.keys[2]);
  Verifier v(t.team);
  std::vector<std::uint8_t> payload;
  const Sender* from = nullptr;
  const auto bytes = robot1.wrap("COPULACOV_CMD_1", kPayload.data(), kPayload.size());
  std::vector<std::uint8_t> out;
  EXPECT_EQ(v.open("COPULACOV_CMD_1", bytes.data(), bytes.size(), out, &from), std::nullopt);
  EXPECT_EQ(out, kPayload);
  ASSERT_NE(from, nullptr);
  EXPECT_EQ(from->robot, 1);
  // The bytes it adds: the header, the channel, the type and size, a batch of one digest, the signature.
  EXPECT_EQ(bytes.size() - kPayload.size(), 8u + 4 + 1 + 8 + 8 + 4 + 16 + 8 + 4 + 2 + 32 + 64);
  EXPECT_EQ(claimed_sender(bytes.data(), bytes.size()), 2);
  EXPECT_EQ(claimed_sender(kPayload.data(), kPayload.size()), std::nullopt);
}

TEST(Signing, TheEnvelopeIsTheLcmTypeItsSchemaDeclares) {
  TestTeam t = make_team();
  Signer robot1(t.team, t.keys[2]);
  const std::string cmd = "COPULACOV_CMD_1";
  const std::string status = "COPULACOV_STATUS_1";
  const auto batch = robot1.wrap({{&cmd, kPayload.data(), kPayload.size()}, {&status, kPayload.data(), 3}});
  for (int i = 0; i < 2; ++i) {
    copulacov_msgs::signed_envelope_t e;
    const auto& bytes = batch[static_cast<size_t>(i)];
    ASSERT_EQ(e.decode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
    EXPECT_EQ(e.sender, 2);
    EXPECT_EQ(e.role, static_cast<std::int8_t>(Role::kRobot));
    EXPECT_EQ(e.epoch, robot1.epoch());
    EXPECT_EQ(e.sequence, i + 1);
    EXPECT_EQ(e.channel, i == 0 ? cmd : status);
    EXPECT_EQ(e.payload_type, i == 0 ? 0x123456789abcdef0 : 0x123456);
    EXPECT_EQ(e.payload.size(), i == 0 ? kPayload.size() : 3u);
    EXPECT_EQ(e.batch_size, 2);
    EXPECT_EQ(e.batch_index, i);
  }
}

TEST(Signing, OneSignatureCoversABatchAndBindsEachMessageToItsChannel) {
  TestTeam t = make_team();
  Signer robot0(t.team, t.keys[1]);
  Verifier v(t.team);
  const std::string cmd = "COPULACOV_CMD_0";
  const std::string status = "COPULACOV_STATUS_0";
  const std::vector<std::uint8_t> other{9, 8, 7};
  auto batch = robot0.wrap({{&cmd, kPayload.data(), kPayload.size()}, {&status, other.data(), other.size()}});
  ASSERT_EQ(batch.size(), 2u);
  // The same signature in both.
  EXPECT_TRUE(std::equal(batch[0].end() - 64, batch[0].end(), batch[1].end() - 64));
  // Each moved to its sibling's channel: refused.
  EXPECT_EQ(open(v, status, batch[0]), Refusal::kWrongRole);
  EXPECT_EQ(open(v, cmd, batch[1]), Refusal::kWrongRole);
  // A payload byte changed, or the sibling's digest changed: the signature no longer covers it.
  auto changed = batch[1];
  changed[changed.size() - 64 - 2 * 32 - 2 - 1] ^= 1;
  EXPECT_EQ(open(v, status, changed), Refusal::kBadSignature);
  changed = batch[1];
  changed[changed.size() - 64 - 2 * 32] ^= 1;  // batch[0], the command's digest
  EXPECT_EQ(open(v, status, changed), Refusal::kBadSignature);
  // Claiming the sibling's place in the batch.
  changed = batch[1];
  changed[changed.size() - 64 - 2 * 32 - 1] = 0;
  EXPECT_EQ(open(v, status, changed), Refusal::kBadSignature);
  std::vector<std::uint8_t> payload;
  EXPECT_EQ(open(v, cmd, batch[0], &payload), std::nullopt);
  EXPECT_EQ(payload, kPayload);
  EXPECT_EQ(open(v, status, batch[1], &payload), std::nullopt);
  EXPECT_EQ(payload, other);
  EXPECT_EQ(open(v, status, batch[1]), Refusal::kReplay);
  std::vector<Outgoing> too_many(kMaxBatch + 1, Outgoing{&cmd, kPayload.data(), kPayload.size()});
  EXPECT_THROW(robot0.wrap(too_many), std::invalid_argument);
}

TEST(Signing, EveryForgeryIsRefusedByKind) {
  TestTeam t = make_team();
  Signer mocap(t.team, t.keys[0]);
  Signer robot0(t.team, t.keys[1]);
  Verifier v(t.team);
  // Unsigned: the bare message, or random bytes.
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", kPayload), Refusal::kUnsigned);
  // A flipped payload byte, or a stranger's key under a team member's id: bad signature.
  auto flipped = robot0.wrap("COPULACOV_CMD_0", kPayload.data(), kPayload.size());
  flipped[flipped.size() - 64 - 32 - 2 - 1] ^= 1;  // the payload's last byte
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", flipped), Refusal::kBadSignature);
  TestTeam strangers = make_team();
  // The stranger signs as sender 1 with its own key.
  Signer stranger(strangers.team, strangers.keys[1]);
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", stranger.wrap("COPULACOV_CMD_0", kPayload.data(), kPayload.size())),
            Refusal::kBadSignature);
  // An id the team does not list.
  Team bigger = t.team;
  Sender extra{9, "extra", Role::kRobot, 0, {}};
  const PrivateKey extra_key = generate_key(extra);
  bigger.senders.push_back(extra);
  Signer outsider(bigger, extra_key);
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", outsider.wrap("COPULACOV_CMD_0", kPayload.data(), kPayload.size())),
            Refusal::kUnknownSender);
  // Robot 0's controller commanding robot 1, posing as motion capture, or re-published on another channel.
  EXPECT_EQ(open(v, "COPULACOV_CMD_1", robot0.wrap("COPULACOV_CMD_1", kPayload.data(), kPayload.size())),
            Refusal::kWrongRole);
  EXPECT_EQ(open(v, "COPULACOV_MOCAP", robot0.wrap("COPULACOV_MOCAP", kPayload.data(), kPayload.size())),
            Refusal::kWrongRole);
  EXPECT_EQ(open(v, "COPULACOV_STATUS_0", mocap.wrap("COPULACOV_STATUS_0", kPayload.data(), kPayload.size())),
            Refusal::kWrongRole);
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", robot0.wrap("COPULACOV_STATUS_0", kPayload.data(), kPayload.size())),
            Refusal::kWrongRole);
  // A captured genuine envelope sent again.
  const auto genuine = robot0.wrap("COPULACOV_CMD_0", kPayload.data(), kPayload.size());
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", genuine), std::nullopt);
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", genuine), Refusal::kReplay);
  const auto& refused = v.refused();
  EXPECT_EQ(refused[static_cast<size_t>(Refusal::kUnsigned)], 1);
  EXPECT_EQ(refused[static_cast<size_t>(Refusal::kBadSignature)], 2);
  EXPECT_EQ(refused[static_cast<size_t>(Refusal::kUnknownSender)], 1);
  EXPECT_EQ(refused[static_cast<size_t>(Refusal::kWrongRole)], 4);
  EXPECT_EQ(refused[static_cast<size_t>(Refusal::kReplay)], 1);
}

TEST(Signing, ReorderingWithinTheWindowIsAcceptedOnceAndARestartStartsANewerEpoch) {
  TestTeam t = make_team();
  Verifier v(t.team);
  std::vector<std::vector<std::uint8_t>> sent;
  {
    Signer robot2(t.team, t.keys[3]);
    for (int k = 0; k < kReplayWindow + 10; ++k) {
      sent.push_back(robot2.wrap("COPULACOV_MAP", kPayload.data(), kPayload.size()));
    }
  }
  // Newest first, then the older ones: those within the window are accepted once, older ones refused.
  EXPECT_EQ(open(v, "COPULACOV_MAP", sent.back()), std::nullopt);
  int accepted = 0;
  for (size_t k = 0; k + 1 < sent.size(); ++k) accepted += !open(v, "COPULACOV_MAP", sent[k]).has_value();
  EXPECT_EQ(accepted, kReplayWindow - 1);
  for (size_t k = 0; k < sent.size(); ++k) EXPECT_TRUE(open(v, "COPULACOV_MAP", sent[k]).has_value());
  // A restarted controller (a new epoch) is accepted; its old epoch is then stale.
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  Signer restarted(t.team, t.keys[3]);
  EXPECT_EQ(open(v, "COPULACOV_MAP", restarted.wrap("COPULACOV_MAP", kPayload.data(), kPayload.size())), std::nullopt);
  EXPECT_EQ(open(v, "COPULACOV_MAP", sent[5]), Refusal::kStaleEpoch);
}

TEST(Signing, EnvelopesThatLieAboutTheirSizeAreRefusedBeforeDecoding) {
  TestTeam t = make_team();
  Signer robot0(t.team, t.keys[1]);
  Verifier v(t.team);
  auto bytes = robot0.wrap("COPULACOV_CMD_0", kPayload.data(), kPayload.size());
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    std::vector<std::uint8_t> truncated(bytes.begin(), bytes.begin() + static_cast<long>(cut));
    EXPECT_EQ(open(v, "COPULACOV_CMD_0", truncated), Refusal::kUnsigned) << cut;
  }
  // payload_size claiming 2^31 − 1 bytes in a small datagram.
  const size_t at = 8 + 4 + 1 + 8 + 8 + 4 + std::string("COPULACOV_CMD_0").size() + 1 + 8;
  for (int b = 0; b < 4; ++b) bytes[at + static_cast<size_t>(b)] = b == 0 ? 0x7f : 0xff;
  EXPECT_EQ(open(v, "COPULACOV_CMD_0", bytes), Refusal::kUnsigned);
}

TEST(Signing, TeamAndKeyFilesRoundTripAndAKeyReadableByOthersIsRefused) {
  TestTeam t = make_team();
  const Team back = Team::parse(t.team.to_toml(), "team.toml");
  ASSERT_EQ(back.senders.size(), t.team.senders.size());
  for (size_t k = 0; k < back.senders.size(); ++k) {
    EXPECT_EQ(back.senders[k].public_key, t.team.senders[k].public_key);
    EXPECT_EQ(back.senders[k].role, t.team.senders[k].role);
    EXPECT_EQ(back.senders[k].robot, t.team.senders[k].robot);
  }
  const std::string path = testing::TempDir() + "copulacov_signing_key.toml";
  {
    std::ofstream out(path);
    out << t.keys[1].to_toml();
  }
  ::chmod(path.c_str(), 0600);
  EXPECT_EQ(PrivateKey::load(path).secret, t.keys[1].secret);
  ::chmod(path.c_str(), 0640);
  try {
    PrivateKey::load(path);
    ADD_FAILURE() << "a group-readable key was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("chmod 600"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
  // A key that is not the team's public key for its sender.
  TestTeam other = make_team();
  EXPECT_THROW(Signer(t.team, other.keys[1]), InputError);
}

}  // namespace
}  // namespace copulacov::nodes
