#include "signing.hpp"

#include <sodium.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "copulacov/errors.hpp"
#include "copulacov_msgs/signed_envelope_t.hpp"

namespace copulacov::nodes {
namespace {

using copulacov_msgs::signed_envelope_t;

void init_sodium() {
  static const bool ok = sodium_init() >= 0;
  if (!ok) throw std::runtime_error("libsodium could not start");
}

std::string base64(const std::uint8_t* data, std::size_t size) {
  std::string out(sodium_base64_ENCODED_LEN(size, sodium_base64_VARIANT_ORIGINAL), '\0');
  sodium_bin2base64(out.data(), out.size(), data, size, sodium_base64_VARIANT_ORIGINAL);
  out.resize(std::strlen(out.c_str()));
  return out;
}

template <std::size_t N>
bool unbase64(const std::string& text, std::array<std::uint8_t, N>& out) {
  std::size_t length = 0;
  return sodium_base642bin(out.data(), N, text.data(), text.size(), nullptr, &length, nullptr,
                           sodium_base64_VARIANT_ORIGINAL) == 0 &&
         length == N;
}

std::string read_file(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the " + what + " (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(source + ":" + std::to_string(e.source().begin.line) + ": not valid TOML: " +
                     std::string(e.description()));
  }
}

std::optional<Role> role_of(const std::string& name) {
  for (Role r : {Role::kRobot, Role::kMocap, Role::kBridge, Role::kLauncher}) {
    if (name == role_name(r)) return r;
  }
  return std::nullopt;
}

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// The robot id at the end of "COPULACOV_CMD_<k>", or -1.
int robot_of(const std::string& channel, const char* prefix) {
  const std::string digits = channel.substr(std::strlen(prefix));
  if (digits.empty() || digits.size() > 6 || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
  return std::stoi(digits);
}

std::int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Offsets in an envelope's encoding (big-endian LCM): fingerprint, sender, role, epoch, sequence, the channel
// (int32 length with its NUL, bytes), payload_type, payload_size, payload, signature. Read before decoding,
// so that a payload_size the datagram cannot hold is refused before anything is allocated.
std::int64_t be(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  if (bytes == 4) return static_cast<std::int32_t>(static_cast<std::uint32_t>(v));
  return static_cast<std::int64_t>(v);
}

bool well_formed(const std::uint8_t* data, std::size_t size) {
  std::size_t at = 8 + 4 + 1 + 8 + 8;
  if (size < at + 4) return false;
  const std::int64_t channel_bytes = be(data + at, 4);
  if (channel_bytes < 1 || channel_bytes > 256) return false;
  at += 4 + static_cast<std::size_t>(channel_bytes) + 8;
  if (size < at + 4) return false;
  const std::int64_t payload = be(data + at, 4);
  at += 4;
  return payload >= 0 && static_cast<std::size_t>(payload) + 64 == size - at;
}

}  // namespace

const char* role_name(Role role) {
  switch (role) {
    case Role::kRobot: return "robot";
    case Role::kMocap: return "mocap";
    case Role::kBridge: return "bridge";
    case Role::kLauncher: return "launcher";
  }
  return "?";
}

const char* refusal_name(Refusal refusal) {
  switch (refusal) {
    case Refusal::kUnsigned: return "unsigned";
    case Refusal::kBadSignature: return "bad signature";
    case Refusal::kUnknownSender: return "unknown sender";
    case Refusal::kWrongRole: return "wrong role for the channel";
    case Refusal::kReplay: return "replay";
    case Refusal::kStaleEpoch: return "stale epoch";
  }
  return "?";
}

Team Team::parse(const std::string& text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  const toml::array* senders = root["senders"].as_array();
  if (!senders || senders->empty()) throw InputError(source + ": senders: the team file lists no [[senders]]");
  Team team;
  for (std::size_t k = 0; k < senders->size(); ++k) {
    const std::string where = source + ": senders[" + std::to_string(k) + "]";
    const toml::table* t = senders->get(k)->as_table();
    if (!t) throw InputError(where + ": expected a table");
    Sender s;
    const auto id = (*t)["id"].value<std::int64_t>();
    const auto name = (*t)["name"].value<std::string>();
    const auto role = (*t)["role"].value<std::string>();
    const auto key = (*t)["public_key"].value<std::string>();
    if (!id || *id < 0 || *id > 1000000) throw InputError(where + ".id: expected an integer in [0, 1000000]");
    if (!name) throw InputError(where + ".name: expected a string");
    if (!role || !role_of(*role)) throw InputError(where + ".role: expected robot, mocap, bridge or launcher");
    if (!key || !unbase64(*key, s.public_key)) throw InputError(where + ".public_key: expected 32 bytes in base64");
    s.id = static_cast<int>(*id);
    s.name = *name;
    s.role = *role_of(*role);
    if (s.role == Role::kRobot) {
      const auto robot = (*t)["robot"].value<std::int64_t>();
      if (!robot || *robot < 0 || *robot > 100000) throw InputError(where + ".robot: a robot sender names its robot id");
      s.robot = static_cast<int>(*robot);
    }
    if (team.find(s.id)) throw InputError(where + ".id: " + std::to_string(s.id) + " is listed twice");
    team.senders.push_back(s);
  }
  return team;
}

Team Team::load(const std::string& path) { return parse(read_file(path, "team file"), path); }

std::string Team::to_toml() const {
  toml::array list;
  for (const Sender& s : senders) {
    toml::table t{{"id", s.id}, {"name", s.name}, {"role", role_name(s.role)},
                  {"public_key", base64(s.public_key.data(), s.public_key.size())}};
    if (s.role == Role::kRobot) t.insert("robot", s.robot);
    list.push_back(std::move(t));
  }
  std::ostringstream os;
  os << toml::toml_formatter(toml::table{{"senders", std::move(list)}}, toml::format_flags::none) << "\n";
  return os.str();
}

const Sender* Team::find(int id) const {
  for (const Sender& s : senders) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

PrivateKey PrivateKey::load(const std::string& path) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) {
    throw InputError(path + ": cannot read the key file (" + std::strerror(errno) + ")");
  }
  if (!S_ISREG(info.st_mode)) throw InputError(path + ": is not a regular file");
  if ((info.st_mode & 077) != 0) {
    throw InputError(path + ": a private key readable by others is refused (chmod 600 " + path + ")");
  }
  const toml::table root = parse_toml(read_file(path, "key file"), path);
  PrivateKey key;
  const auto sender = root["sender"].value<std::int64_t>();
  const auto secret = root["secret_key"].value<std::string>();
  if (!sender || *sender < 0 || *sender > 1000000) throw InputError(path + ": sender: expected the sender's id");
  if (!secret || !unbase64(*secret, key.secret)) throw InputError(path + ": secret_key: expected 64 bytes in base64");
  key.sender = static_cast<int>(*sender);
  return key;
}

std::string PrivateKey::to_toml() const {
  std::ostringstream os;
  os << toml::toml_formatter(toml::table{{"sender", sender}, {"secret_key", base64(secret.data(), secret.size())}},
                             toml::format_flags::none)
     << "\n";
  return os.str();
}

PrivateKey generate_key(Sender& sender) {
  init_sodium();
  PrivateKey key;
  key.sender = sender.id;
  crypto_sign_keypair(sender.public_key.data(), key.secret.data());
  return key;
}

bool may_publish(const Sender& sender, const std::string& channel) {
  if (channel == "COPULACOV_MOCAP" || channel == "COPULACOV_TRUTH") {
    return sender.role == Role::kMocap || sender.role == Role::kBridge;
  }
  if (channel == "COPULACOV_SCENARIO") return sender.role == Role::kLauncher;
  if (sender.role != Role::kRobot) return false;
  if (channel == "COPULACOV_MAP") return true;
  if (starts_with(channel, "COPULACOV_CMD_")) return robot_of(channel, "COPULACOV_CMD_") == sender.robot;
  if (starts_with(channel, "COPULACOV_STATUS_")) return robot_of(channel, "COPULACOV_STATUS_") == sender.robot;
  return false;
}

Signer::Signer(const Team& team, const PrivateKey& key) : secret_(key.secret), epoch_(now_us()) {
  init_sodium();
  const Sender* s = team.find(key.sender);
  if (!s) throw InputError("key of sender " + std::to_string(key.sender) + ": the team file does not list it");
  std::array<std::uint8_t, 32> public_key{};
  crypto_sign_ed25519_sk_to_pk(public_key.data(), secret_.data());
  if (public_key != s->public_key) {
    throw InputError("key of sender " + std::to_string(key.sender) + ": does not match its public key in the team file");
  }
  sender_ = *s;
}

std::vector<std::uint8_t> Signer::wrap(const std::string& channel, const std::uint8_t* payload, std::size_t size) {
  signed_envelope_t e;
  e.sender = sender_.id;
  e.role = static_cast<std::int8_t>(sender_.role);
  e.epoch = epoch_;
  e.sequence = ++sequence_;
  e.channel = channel;
  std::uint64_t type = 0;  // the payload's first 8 bytes, its type's fingerprint
  for (std::size_t i = 0; i < 8 && i < size; ++i) type = (type << 8) | payload[i];
  e.payload_type = static_cast<std::int64_t>(type);
  e.payload_size = static_cast<std::int32_t>(size);
  e.payload.assign(payload, payload + size);
  std::memset(e.signature, 0, sizeof e.signature);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(e.getEncodedSize()));
  e.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  crypto_sign_detached(bytes.data() + bytes.size() - 64, nullptr, bytes.data(), bytes.size() - 64, secret_.data());
  return bytes;
}

Verifier::Verifier(Team team) : team_(std::move(team)) { init_sodium(); }

std::optional<Refusal> Verifier::open(const std::string& channel, const std::uint8_t* data, std::size_t size,
                                      std::vector<std::uint8_t>& payload, const Sender** from) {
  const std::int64_t hash = signed_envelope_t::getHash();
  if (size < 8 || be(data, 8) != hash || !well_formed(data, size)) return refuse(Refusal::kUnsigned);
  signed_envelope_t e;
  if (e.decode(data, 0, static_cast<int>(size)) < 0) return refuse(Refusal::kUnsigned);
  const Sender* s = team_.find(e.sender);
  if (!s) return refuse(Refusal::kUnknownSender);
  if (crypto_sign_verify_detached(data + size - 64, data, size - 64, s->public_key.data()) != 0) {
    return refuse(Refusal::kBadSignature);
  }
  if (e.role != static_cast<std::int8_t>(s->role) || e.channel != channel || !may_publish(*s, channel)) {
    return refuse(Refusal::kWrongRole);
  }
  Seen& seen = seen_[s->id];
  if (e.epoch < seen.epoch) return refuse(Refusal::kStaleEpoch);
  if (e.sequence < 1) return refuse(Refusal::kReplay);
  if (e.epoch > seen.epoch) seen = Seen{e.epoch, 0, {}};
  if (e.sequence > seen.highest) {
    seen.window <<= static_cast<std::size_t>(std::min<std::int64_t>(e.sequence - seen.highest, kReplayWindow));
    seen.window.set(0);
    seen.highest = e.sequence;
  } else {
    const std::int64_t back = seen.highest - e.sequence;  // bit `back` stands for sequence highest − back
    if (back >= kReplayWindow || seen.window.test(static_cast<std::size_t>(back))) return refuse(Refusal::kReplay);
    seen.window.set(static_cast<std::size_t>(back));
  }
  payload = std::move(e.payload);
  if (from) *from = s;
  return std::nullopt;
}

}  // namespace copulacov::nodes
