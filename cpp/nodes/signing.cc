#include "signing.hpp"

#include <sodium.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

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
    throw InputError(source + ":" + std::to_string(e.source().begin.line) +
                     ": not valid TOML: " + std::string(e.description()));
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
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// An envelope's encoding (big-endian LCM, msgs_lcm/signed_envelope_t.lcm): fingerprint, sender, role, epoch,
// sequence, the channel (int32 length with its NUL, then the bytes), payload_type, payload_size, payload,
// batch_size, batch_index, batch (32 bytes each), signature. Read in place: nothing is copied or allocated
// before the signature verifies, and a size the datagram cannot hold is refused up front.
std::int64_t be(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  if (bytes == 4) return static_cast<std::int32_t>(static_cast<std::uint32_t>(v));
  if (bytes == 1) return static_cast<std::int8_t>(static_cast<std::uint8_t>(v));
  return static_cast<std::int64_t>(v);
}

void put_be(std::uint8_t* p, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v & 0xff);
}

constexpr std::size_t kDigest = 32;
constexpr std::size_t kSignature = 64;
constexpr char kSignedTag[] = "copulacov-envelope-v2";  // what the signature covers starts with this
constexpr std::size_t kHeader = 8 + 4 + 1 + 8 + 8;      // through sequence

struct EnvelopeView {
  int sender = 0;
  int role = 0;
  std::int64_t epoch = 0;
  std::int64_t sequence = 0;
  const char* channel = nullptr;
  std::size_t channel_size = 0;  // without the NUL
  const std::uint8_t* payload = nullptr;
  std::size_t payload_size = 0;
  std::size_t digested = 0;  // bytes through the payload: what the digest covers
  int batch_size = 0;
  int batch_index = 0;
  const std::uint8_t* batch = nullptr;
  const std::uint8_t* signature = nullptr;
};

std::optional<EnvelopeView> parse_envelope(const std::uint8_t* data, std::size_t size) {
  static const std::int64_t hash = signed_envelope_t::getHash();
  if (size < kHeader + 4 || be(data, 8) != hash) return std::nullopt;
  EnvelopeView v;
  v.sender = static_cast<int>(be(data + 8, 4));
  v.role = static_cast<int>(be(data + 12, 1));
  v.epoch = be(data + 13, 8);
  v.sequence = be(data + 21, 8);
  std::size_t at = kHeader;
  const std::int64_t channel_bytes = be(data + at, 4);
  if (channel_bytes < 1 || channel_bytes > 256) return std::nullopt;
  at += 4;
  if (size < at + static_cast<std::size_t>(channel_bytes) + 8 + 4) return std::nullopt;
  v.channel = reinterpret_cast<const char*>(data + at);
  v.channel_size = static_cast<std::size_t>(channel_bytes) - 1;
  if (data[at + v.channel_size] != 0) return std::nullopt;
  at += static_cast<std::size_t>(channel_bytes) + 8;  // and payload_type
  const std::int64_t payload = be(data + at, 4);
  at += 4;
  if (payload < 0 || static_cast<std::size_t>(payload) > size - at) return std::nullopt;
  v.payload = data + at;
  v.payload_size = static_cast<std::size_t>(payload);
  at += v.payload_size;
  v.digested = at;
  if (size < at + 2) return std::nullopt;
  v.batch_size = static_cast<int>(be(data + at, 1));
  v.batch_index = static_cast<int>(be(data + at + 1, 1));
  at += 2;
  if (v.batch_size < 1 || v.batch_size > kMaxBatch || v.batch_index < 0 || v.batch_index >= v.batch_size) {
    return std::nullopt;
  }
  v.batch = data + at;
  at += kDigest * static_cast<std::size_t>(v.batch_size);
  if (size != at + kSignature) return std::nullopt;
  v.signature = data + at;
  return v;
}

// The bytes the signature covers: the tag, then the batch's digests.
std::vector<std::uint8_t> signed_bytes(const std::uint8_t* batch, int batch_size) {
  constexpr std::size_t tag = sizeof kSignedTag - 1;
  std::vector<std::uint8_t> out(tag + kDigest * static_cast<std::size_t>(batch_size));
  std::memcpy(out.data(), kSignedTag, tag);
  std::memcpy(out.data() + tag, batch, out.size() - tag);
  return out;
}

}  // namespace

const char* role_name(Role role) {
  switch (role) {
    case Role::kRobot:
      return "robot";
    case Role::kMocap:
      return "mocap";
    case Role::kBridge:
      return "bridge";
    case Role::kLauncher:
      return "launcher";
  }
  return "?";
}

const char* refusal_name(Refusal refusal) {
  switch (refusal) {
    case Refusal::kUnsigned:
      return "unsigned";
    case Refusal::kBadSignature:
      return "bad signature";
    case Refusal::kUnknownSender:
      return "unknown sender";
    case Refusal::kWrongRole:
      return "wrong role for the channel";
    case Refusal::kReplay:
      return "replay";
    case Refusal::kStaleEpoch:
      return "stale epoch";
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
      if (!robot || *robot < 0 || *robot > 100000)
        throw InputError(where + ".robot: a robot sender names its robot id");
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
    toml::table t{{"id", s.id},
                  {"name", s.name},
                  {"role", role_name(s.role)},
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
  struct stat info{};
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
    throw InputError("key of sender " + std::to_string(key.sender) +
                     ": does not match its public key in the team file");
  }
  sender_ = *s;
}

std::vector<std::uint8_t> Signer::wrap(const std::string& channel, const std::uint8_t* payload, std::size_t size) {
  return std::move(wrap({Outgoing{&channel, payload, size}}).front());
}

std::vector<std::vector<std::uint8_t>> Signer::wrap(const std::vector<Outgoing>& batch) {
  if (batch.empty() || batch.size() > static_cast<std::size_t>(kMaxBatch)) {
    throw std::invalid_argument("Signer::wrap: a batch of 1 to " + std::to_string(kMaxBatch) + " messages");
  }
  const int n = static_cast<int>(batch.size());
  std::vector<std::vector<std::uint8_t>> out;
  std::vector<std::uint8_t> digests(kDigest * batch.size());
  for (int i = 0; i < n; ++i) {
    const Outgoing& m = batch[static_cast<std::size_t>(i)];
    const std::size_t channel_bytes = m.channel->size() + 1;
    const std::size_t digested = kHeader + 4 + channel_bytes + 8 + 4 + m.size;
    std::vector<std::uint8_t> bytes(digested + 2 + kDigest * batch.size() + kSignature, 0);
    std::uint8_t* p = bytes.data();
    put_be(p, static_cast<std::uint64_t>(signed_envelope_t::getHash()), 8);
    put_be(p + 8, static_cast<std::uint32_t>(sender_.id), 4);
    put_be(p + 12, static_cast<std::uint8_t>(sender_.role), 1);
    put_be(p + 13, static_cast<std::uint64_t>(epoch_), 8);
    put_be(p + 21, static_cast<std::uint64_t>(++sequence_), 8);
    std::size_t at = kHeader;
    put_be(p + at, channel_bytes, 4);
    std::memcpy(p + at + 4, m.channel->c_str(), channel_bytes);  // with its NUL
    at += 4 + channel_bytes;
    std::uint64_t type = 0;  // the payload's first 8 bytes, its type's fingerprint
    for (std::size_t k = 0; k < 8 && k < m.size; ++k) type = (type << 8) | m.payload[k];
    put_be(p + at, type, 8);
    put_be(p + at + 8, m.size, 4);
    at += 12;
    if (m.size > 0) std::memcpy(p + at, m.payload, m.size);
    at += m.size;
    p[at] = static_cast<std::uint8_t>(n);
    p[at + 1] = static_cast<std::uint8_t>(i);
    crypto_generichash(digests.data() + kDigest * static_cast<std::size_t>(i), kDigest, p, digested, nullptr, 0);
    out.push_back(std::move(bytes));
  }
  const std::vector<std::uint8_t> message = signed_bytes(digests.data(), n);
  std::array<std::uint8_t, kSignature> signature{};
  crypto_sign_detached(signature.data(), nullptr, message.data(), message.size(), secret_.data());
  for (std::vector<std::uint8_t>& bytes : out) {
    std::uint8_t* tail = bytes.data() + bytes.size() - kSignature - digests.size();
    std::memcpy(tail, digests.data(), digests.size());
    std::memcpy(tail + digests.size(), signature.data(), kSignature);
  }
  return out;
}

std::optional<int> claimed_sender(const std::uint8_t* data, std::size_t size) {
  const std::optional<EnvelopeView> v = parse_envelope(data, size);
  if (!v) return std::nullopt;
  return v->sender;
}

Verifier::Verifier(Team team) : team_(std::move(team)) { init_sodium(); }

std::optional<Refusal> Verifier::open(const std::string& channel, const std::uint8_t* data, std::size_t size,
                                      const std::uint8_t*& payload, std::size_t& payload_size, const Sender** from) {
  const std::optional<EnvelopeView> e = parse_envelope(data, size);
  if (!e) return refuse(Refusal::kUnsigned);
  const Sender* s = team_.find(e->sender);
  if (!s) return refuse(Refusal::kUnknownSender);
  if (e->role != static_cast<int>(s->role) || channel.size() != e->channel_size ||
      std::memcmp(channel.data(), e->channel, e->channel_size) != 0 || !may_publish(*s, channel)) {
    return refuse(Refusal::kWrongRole);
  }
  std::array<std::uint8_t, kDigest> digest{};
  crypto_generichash(digest.data(), kDigest, data, e->digested, nullptr, 0);
  const std::vector<std::uint8_t> message = signed_bytes(e->batch, e->batch_size);
  if (std::memcmp(digest.data(), e->batch + kDigest * static_cast<std::size_t>(e->batch_index), kDigest) != 0 ||
      crypto_sign_verify_detached(e->signature, message.data(), message.size(), s->public_key.data()) != 0) {
    return refuse(Refusal::kBadSignature);
  }
  Seen& seen = seen_[s->id];
  if (e->epoch < seen.epoch) return refuse(Refusal::kStaleEpoch);
  if (e->sequence < 1) return refuse(Refusal::kReplay);
  if (e->epoch > seen.epoch) seen = Seen{e->epoch, 0, {}};
  if (e->sequence > seen.highest) {
    seen.window <<= static_cast<std::size_t>(std::min<std::int64_t>(e->sequence - seen.highest, kReplayWindow));
    seen.window.set(0);
    seen.highest = e->sequence;
  } else {
    const std::int64_t back = seen.highest - e->sequence;  // bit `back` stands for sequence highest − back
    if (back >= kReplayWindow || seen.window.test(static_cast<std::size_t>(back))) return refuse(Refusal::kReplay);
    seen.window.set(static_cast<std::size_t>(back));
  }
  payload = e->payload;
  payload_size = e->payload_size;
  if (from) *from = s;
  return std::nullopt;
}

std::optional<Refusal> Verifier::open(const std::string& channel, const std::uint8_t* data, std::size_t size,
                                      std::vector<std::uint8_t>& payload, const Sender** from) {
  const std::uint8_t* p = nullptr;
  std::size_t n = 0;
  const std::optional<Refusal> refused = open(channel, data, size, p, n, from);
  if (!refused) payload.assign(p, p + n);
  return refused;
}

}  // namespace copulacov::nodes
