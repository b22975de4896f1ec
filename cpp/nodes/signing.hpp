#pragma once
/// @file
/// Signed messages (docs/security.md): every sender of a team holds an Ed25519 key pair (libsodium); a team file
/// lists each sender's id, role and public key. A message travels inside a signed_envelope_t on its own channel.
/// A receiver accepts it only if the signature verifies for a sender of the team whose role may publish on that
/// channel, and if it is not a replay: a sequence number already seen for that sender and epoch (a window of
/// kReplayWindow numbers allows reordering), or an epoch older than the sender's newest. Messages published at
/// the same instant (a robot's command and status) may share one signature over their digests (Signer::wrap of
/// a batch), which halves the signing cost of a control step.

#include <array>
#include <bitset>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace copulacov::nodes {

/// Who may publish what (may_publish).
enum class Role : std::int8_t { kRobot = 0, kMocap = 1, kBridge = 2, kLauncher = 3 };

/// "robot", "mocap", "bridge", "launcher".
const char* role_name(Role role);

struct Sender {
  int id = 0;
  std::string name;
  Role role = Role::kRobot;
  int robot = -1;  ///< the robot a robot-role sender controls
  std::array<std::uint8_t, 32> public_key{};
};

/// The team file (TOML): [[senders]] with id, name, role, robot (robot role only) and public_key (base64).
struct Team {
  std::vector<Sender> senders;

  /// Reads and checks a team file; throws InputError naming the file, the key and why.
  static Team load(const std::string& path);
  static Team parse(const std::string& text, const std::string& source);
  std::string to_toml() const;
  const Sender* find(int id) const;
};

/// A sender's private key file (TOML: sender = id, secret_key = base64 of libsodium's 64-byte secret key).
struct PrivateKey {
  int sender = 0;
  std::array<std::uint8_t, 64> secret{};

  /// Reads a key file; throws InputError if it is readable by anyone but its owner (chmod 600), or malformed.
  static PrivateKey load(const std::string& path);
  std::string to_toml() const;
};

/// A fresh key pair for `sender` (its Sender's public_key is filled in).
PrivateKey generate_key(Sender& sender);

/// Whether `sender` may publish on `channel`: commands and statuses of robot k only from robot k's controller,
/// maps from any robot, poses and the truth from motion capture (the simulator, or the ROS bridge, which turns
/// ROS poses into frames), the scenario from the launcher.
bool may_publish(const Sender& sender, const std::string& channel);

/// Why an envelope was refused, counted by kind.
enum class Refusal { kUnsigned, kBadSignature, kUnknownSender, kWrongRole, kReplay, kStaleEpoch };
inline constexpr int kNumRefusals = 6;
const char* refusal_name(Refusal refusal);

inline constexpr int kReplayWindow = 256;
inline constexpr int kMaxBatch = 8;  ///< messages one signature may cover

/// One message to sign: its channel and its encoding.
struct Outgoing {
  const std::string* channel;
  const std::uint8_t* payload;
  std::size_t size;
};

/// The sender id an encoded envelope claims (unverified), or nullopt when `data` is not an envelope.
std::optional<int> claimed_sender(const std::uint8_t* data, std::size_t size);

/// Signs envelopes for one sender. Not thread-safe (one per process).
class Signer {
 public:
  Signer(const Team& team, const PrivateKey& key);
  /// The envelope carrying `payload` (an encoded message) on `channel`, encoded and signed.
  std::vector<std::uint8_t> wrap(const std::string& channel, const std::uint8_t* payload, std::size_t size);
  /// The envelopes of up to kMaxBatch messages under one signature, in order.
  std::vector<std::vector<std::uint8_t>> wrap(const std::vector<Outgoing>& batch);
  int sender() const { return sender_.id; }
  std::int64_t epoch() const { return epoch_; }

 private:
  Sender sender_;
  std::array<std::uint8_t, 64> secret_{};
  std::int64_t epoch_ = 0;
  std::int64_t sequence_ = 0;
};

/// Verifies envelopes from any sender of a team and remembers, per sender, what it has accepted.
class Verifier {
 public:
  explicit Verifier(Team team);
  /// Opens a genuine, fresh envelope on `channel`: `payload` and `payload_size` then point at its payload inside
  /// `data`, and `from` (when given) at its sender. Otherwise says why it is refused. Cheap refusals (not an
  /// envelope, an unknown sender, a wrong role) come before the signature is verified.
  std::optional<Refusal> open(const std::string& channel, const std::uint8_t* data, std::size_t size,
                              const std::uint8_t*& payload, std::size_t& payload_size, const Sender** from = nullptr);
  /// The same, copying the payload out.
  std::optional<Refusal> open(const std::string& channel, const std::uint8_t* data, std::size_t size,
                              std::vector<std::uint8_t>& payload, const Sender** from = nullptr);
  const std::array<std::int64_t, kNumRefusals>& refused() const { return refused_; }

 private:
  struct Seen {
    std::int64_t epoch = -1;
    std::int64_t highest = 0;
    std::bitset<kReplayWindow> window;  // bit k: sequence highest − k was seen
  };
  std::optional<Refusal> refuse(Refusal r) {
    ++refused_[static_cast<std::size_t>(r)];
    return r;
  }
  Team team_;
  std::map<int, Seen> seen_;
  std::array<std::int64_t, kNumRefusals> refused_{};
};

}  // namespace copulacov::nodes
