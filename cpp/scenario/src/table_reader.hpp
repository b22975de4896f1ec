#pragma once
// Internal to copulacov::scenario (not installed): the machinery that reads a TOML table key by key, checking
// each value's type and range, naming the file, line and key of a bad one, and recording every key's kind,
// range, default and description for the schema (scenario_schema, docs/scenario_format.md). The scenario's own
// keys are read with it in scenario_loader.cc.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "copulacov/errors.hpp"
#include "copulacov/option_names.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/types.hpp"

namespace copulacov::table_reading {

/// A TOML value as one line of text (cut at 80 characters), for messages.
std::string render(const toml::node& node);
/// A number with 10 significant digits, for messages.
std::string render_number(double x);
/// The shortest text that reads back as `x` ("0.1", "500", "1e-6"), for the schema.
std::string shortest(double x);

// A default as a TOML value, for the schema.
std::string toml_text(double x);
std::string toml_text(std::int64_t x);
std::string toml_text(bool x);
std::string toml_text(const std::string& x);
std::string toml_text(const Vector2d& x);
std::string toml_text(const Matrix2d& x);
template <class E, std::enable_if_t<std::is_enum_v<E>, int> = 0>
std::string toml_text(E x) {
  return toml_text(std::string(name_of(x)));
}
template <class T>
std::string toml_text(const std::vector<T>& x) {
  std::string out;
  for (const T& v : x) out += (out.empty() ? "" : ", ") + toml_text(v);
  return "[" + out + "]";
}

/// A key's default as a read applies it: a value (normally the config struct's own), or that value with a note
/// saying what it stands for when it follows from other keys (the note is what the schema shows), or none: the
/// key is required (kRequired; Required{"..."} says what is missing, for the message).
struct Required {
  const char* what = nullptr;
};
constexpr Required kRequired{};

template <class T>
struct Default {
  // Implicit: the call sites pass the struct's value, or kRequired, as they would pass a plain fallback.
  Default(T v) : value(std::move(v)) {}  // NOLINT(misc-explicit-constructor)
  Default(T v, const char* means) : value(std::move(v)), note(means) {}
  Default(Required r) : note(r.what) {}  // NOLINT(misc-explicit-constructor)
  std::optional<T> value;
  const char* note = nullptr;
};

/// Collects the keys the readers are asked for (scenario_schema); each path once, in the order first read.
class SchemaRecorder {
 public:
  void add(ScenarioKey key) {
    if (paths_.insert(key.path).second) keys_.push_back(std::move(key));
  }
  std::vector<ScenarioKey> keys() const { return keys_; }

 private:
  std::set<std::string> paths_;
  std::vector<ScenarioKey> keys_;
};

/// Where a value came from, for messages; and, for scenario_schema(), where the reads are recorded.
struct Context {
  std::string source;
  std::set<std::string> overridden;  // paths set with --set
  SchemaRecorder* schema = nullptr;  // none: a plain load

  [[noreturn]] void fail(const std::string& path, const toml::node* node, const std::string& why) const {
    std::string where = source;
    if (overridden.count(path)) {
      where += " (--set " + path + ")";
    } else if (node && node->source().begin.line > 0) {
      where += ":" + std::to_string(node->source().begin.line);
    }
    std::string what = path;
    if (node) what += " = " + render(*node);
    throw InputError(where + ": " + what + ": " + why);
  }
};

/// Bounds on a number, with the phrase that explains them.
struct Bounds {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  bool check(double x) const {
    if (!std::isfinite(x)) return false;
    if (lo_open ? !(x > lo) : !(x >= lo)) return false;
    if (hi_open ? !(x < hi) : !(x <= hi)) return false;
    return true;
  }
  std::string describe() const {
    const bool has_lo = std::isfinite(lo);
    const bool has_hi = std::isfinite(hi);
    if (has_lo && has_hi) {
      return std::string("must be in ") + (lo_open ? "(" : "[") + render_number(lo) + ", " + render_number(hi) +
             (hi_open ? ")" : "]");
    }
    if (has_lo) return std::string("must be ") + (lo_open ? "> " : ">= ") + render_number(lo);
    if (has_hi) return std::string("must be ") + (hi_open ? "< " : "<= ") + render_number(hi);
    return "must be a finite number";
  }
  /// The range as the schema writes it: "[0, 1)", "> 0"; empty when unbounded.
  std::string interval() const {
    const bool has_lo = std::isfinite(lo);
    const bool has_hi = std::isfinite(hi);
    if (has_lo && has_hi) {
      return (lo_open ? "(" : "[") + shortest(lo) + ", " + shortest(hi) + (hi_open ? ")" : "]");
    }
    if (has_lo) return (lo_open ? "> " : ">= ") + shortest(lo);
    if (has_hi) return (hi_open ? "< " : "<= ") + shortest(hi);
    return "";
  }
};
const Bounds kAny{};
const Bounds kPositive{0.0, std::numeric_limits<double>::infinity(), true, false};
// Beyond these the arithmetic stops meaning anything (a step count past 2^53, lengths whose squares overflow):
// a lab robot is far inside them.
const Bounds kLength{0.0, 1e7, true, false};  // m: radii and gains of distance
const Bounds kRate{0.0, 1e4, true, false};    // m/s and rad/s: the inputs' gains
const Bounds kCoordinate{-1e7, 1e7};          // m: x, y of the domain's corners
constexpr double kSymmetryTolerance = 1e-12;  // |P12 − P21| relative to P's largest entry

// The TOML parser recurses on dotted keys and nested arrays and tables: a header of 40,000 dotted parts
// overflows the stack. No scenario comes near these limits.
constexpr int kMaxNesting = 64;   // [ and { open at once, outside strings and comments
constexpr int kMaxKeyParts = 64;  // dots in one key or table header
constexpr std::size_t kMaxScenarioBytes = 16u << 20;

/// Throws InputError naming `source_name`'s line when `text` nests deeper, or has keys of more dotted parts,
/// than the parser can take (kMaxNesting, kMaxKeyParts).
void check_shape(const std::string& text, const std::string& source_name);

/// Reads the keys of one table (optionally with a table of defaults behind it), checking type and range;
/// `finish()` rejects keys that were never asked for, naming the keys the table takes. Each read states the
/// key's kind, range, default and description, which it records when the context records (scenario_schema);
/// a plain load only tests that pointer.
class TableReader {
 public:
  TableReader(const Context& ctx, const toml::table* table, std::string path, const toml::table* defaults = nullptr,
              std::string defaults_path = {})
      : ctx_(ctx),
        table_(table),
        path_(std::move(path)),
        defaults_(defaults),
        defaults_path_(std::move(defaults_path)) {}

  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  /// The node for `key` and the path to name it by (the defaults table's path if it came from there); `key` is
  /// one this table takes.
  std::pair<const toml::node*, std::string> find(const std::string& key) {
    known_.push_back(key);
    return locate(key);
  }

  /// The same for a key already read, to name it in a message.
  std::pair<const toml::node*, std::string> locate(const std::string& key) const {
    if (table_) {
      if (const toml::node* n = table_->get(key)) return {n, key_path(key)};
    }
    if (defaults_) {
      if (const toml::node* n = defaults_->get(key)) {
        return {n, defaults_path_.empty() ? key : defaults_path_ + "." + key};
      }
    }
    return {nullptr, key_path(key)};
  }

  /// A table (or an array of tables) that a reader of its own reads: only its name is known here.
  void table(const std::string& key, bool array_of_tables, bool required, const char* description) {
    if (ctx_.schema) {
      ScenarioKey k = entry(key, array_of_tables ? "array of tables" : "table", description, kAny);
      k.required = required;
      ctx_.schema->add(std::move(k));
    }
    find(key);
  }

  double number(const std::string& key, const Bounds& bounds, Default<double> fallback, const char* description) {
    if (ctx_.schema) record(key, "number", description, fallback, bounds);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "a number");
    return to_number(*node, path, bounds);
  }

  /// A number the scenario may leave out; `absent` says what that means.
  std::optional<double> optional_number(const std::string& key, const Bounds& bounds, const char* absent,
                                        const char* description) {
    if (ctx_.schema) record_optional(key, "number", description, bounds, absent);
    auto [node, path] = find(key);
    if (!node) return std::nullopt;
    return to_number(*node, path, bounds);
  }

  /// An integer in [minimum, maximum]; `unit` names what it counts, for the message ("frames").
  std::int64_t integer(const std::string& key, std::int64_t minimum, std::int64_t maximum,
                       Default<std::int64_t> fallback, const char* unit, const char* description) {
    const bool unbounded_above = maximum == std::numeric_limits<std::int64_t>::max();
    const Bounds bounds{static_cast<double>(minimum),
                        unbounded_above ? std::numeric_limits<double>::infinity() : static_cast<double>(maximum)};
    if (ctx_.schema) record(key, "integer", description, fallback, bounds);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "an integer");
    if (!node->is_integer() || *node->value<std::int64_t>() < minimum || *node->value<std::int64_t>() > maximum) {
      const std::string range = unbounded_above
                                    ? ">= " + std::to_string(minimum)
                                    : "in [" + std::to_string(minimum) + ", " + std::to_string(maximum) + "]";
      ctx_.fail(
          path, node,
          std::string("expected ") + (unit ? std::string("a whole number of ") + unit : "an integer") + " " + range);
    }
    return *node->value<std::int64_t>();
  }

  bool boolean(const std::string& key, bool fallback, const char* description) {
    if (ctx_.schema) record(key, "boolean", description, Default<bool>(fallback), kAny);
    auto [node, path] = find(key);
    if (!node) return fallback;
    if (!node->is_boolean()) ctx_.fail(path, node, "expected true or false");
    return *node->value<bool>();
  }

  std::string string(const std::string& key, Default<std::string> fallback, const char* description) {
    if (ctx_.schema) record(key, "string", description, fallback, kAny);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "a string");
    if (!node->is_string()) ctx_.fail(path, node, "expected a string");
    return *node->value<std::string>();
  }

  /// One of `names`.
  std::string choice(const std::string& key, const std::vector<std::string>& names, Default<std::string> fallback,
                     const char* description) {
    if (ctx_.schema) record(key, "choice", description, fallback, kAny, names);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "a name");
    std::string list;
    for (const std::string& name : names) list += (list.empty() ? "" : ", ") + name;
    if (!node->is_string()) ctx_.fail(path, node, "expected one of " + list);
    const std::string s = *node->value<std::string>();
    if (std::find(names.begin(), names.end(), s) == names.end())
      ctx_.fail(path, node, "unknown; choose one of " + list);
    return s;
  }

  /// An enumerated option, by the names of option_names.hpp.
  template <class E>
  E choice(const std::string& key, E fallback, const char* description) {
    if (ctx_.schema) record(key, "choice", description, Default<E>(fallback), kAny, names_of<E>());
    auto [node, path] = find(key);
    if (!node) return fallback;
    const std::string names = name_list<E>(", ");
    if (!node->is_string()) ctx_.fail(path, node, "expected one of " + names);
    if (const std::optional<E> value = value_named<E>(*node->value<std::string>())) return *value;
    ctx_.fail(path, node, "unknown; choose one of " + names);
  }

  /// A list of distinct enumerated options (at least one), by the names of option_names.hpp; `noun` names one
  /// of them in messages ("objective").
  template <class E>
  std::vector<E> choice_list(const std::string& key, const char* noun, Default<std::vector<E>> fallback,
                             const char* description) {
    if (ctx_.schema) record(key, "list of choices", description, fallback, kAny, names_of<E>());
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "an array of names");
    const toml::array* arr = node->as_array();
    if (!arr) ctx_.fail(path, node, "expected an array of strings");
    std::vector<E> out;
    for (const toml::node& item : *arr) {
      if (!item.is_string()) ctx_.fail(path, node, "expected an array of strings");
      const std::string name = *item.value<std::string>();
      const std::optional<E> value = value_named<E>(name);
      if (!value) {
        ctx_.fail(path, node, "unknown " + std::string(noun) + " '" + name + "'; choose from " + name_list<E>(", "));
      }
      if (std::find(out.begin(), out.end(), *value) != out.end()) {
        ctx_.fail(path, node, std::string(noun) + " '" + name + "' is listed twice");
      }
      out.push_back(*value);
    }
    if (out.empty()) ctx_.fail(path, node, "needs at least one " + std::string(noun));
    return out;
  }

  Vector2d vector2(const std::string& key, const Bounds& bounds, Default<Vector2d> fallback, const char* description) {
    if (ctx_.schema) record(key, "2 numbers", description, fallback, bounds);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "an array of 2 numbers");
    const std::vector<double> v = numbers(*node, path, bounds, 2);
    return {v[0], v[1]};
  }

  /// `count` integers >= `minimum`, which the scenario may leave out; `absent` says what that means.
  std::optional<std::vector<long long>> optional_integers(const std::string& key, size_t count, long long minimum,
                                                          const char* absent, const char* description) {
    if (ctx_.schema) {
      record_optional(key, std::to_string(count) + " integers", description, Bounds{static_cast<double>(minimum)},
                      absent);
    }
    auto [node, path] = find(key);
    if (!node) return std::nullopt;
    const toml::array* arr = node->as_array();
    const std::string expected =
        "expected an array of " + std::to_string(count) + " integers >= " + std::to_string(minimum);
    if (!arr || arr->size() != count) ctx_.fail(path, node, expected);
    std::vector<long long> out;
    for (const toml::node& item : *arr) {
      if (!item.is_integer() || *item.value<long long>() < minimum) ctx_.fail(path, node, expected);
      out.push_back(*item.value<long long>());
    }
    return out;
  }

  /// A symmetric positive-definite 2×2 matrix [[a, b], [b, c]].
  Matrix2d weight_matrix(const std::string& key, Default<Matrix2d> fallback, const char* description) {
    if (ctx_.schema) record(key, "2x2 matrix", description, fallback, kAny);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "a 2x2 matrix");
    const char* expected = "expected a symmetric positive-definite 2x2 matrix [[a, b], [b, c]]";
    const toml::array* rows = node->as_array();
    if (!rows || rows->size() != 2) ctx_.fail(path, node, expected);
    Matrix2d P;
    for (int r = 0; r < 2; ++r) {
      const toml::node& row = *rows->get(static_cast<size_t>(r));
      const toml::array* cols = row.as_array();
      if (!cols || cols->size() != 2) ctx_.fail(path, node, expected);
      for (int c = 0; c < 2; ++c) {
        const auto x = cols->get(static_cast<size_t>(c))->value<double>();
        if (!x || !std::isfinite(*x)) ctx_.fail(path, node, expected);
        P(r, c) = *x;
      }
    }
    // Symmetric up to rounding is symmetric: R·D·Rᵀ computed in doubles differs from its transpose by an ulp.
    // The mean of the two off-diagonal entries is used, so P is exactly symmetric from here on.
    if (std::abs(P(0, 1) - P(1, 0)) > kSymmetryTolerance * P.cwiseAbs().maxCoeff()) {
      ctx_.fail(path, node, std::string(expected) + " (symmetric within a relative 1e-12)");
    }
    P(0, 1) = P(1, 0) = 0.5 * (P(0, 1) + P(1, 0));
    if (!(P(0, 0) > 0.0) || !(P.determinant() > 0.0)) ctx_.fail(path, node, expected);
    return P;
  }

  std::vector<double> number_list(const std::string& key, const Bounds& bounds, Default<std::vector<double>> fallback,
                                  const char* description) {
    if (ctx_.schema) record(key, "list of numbers", description, fallback, bounds);
    auto [node, path] = find(key);
    if (!node) return required(path, fallback, "an array of numbers");
    return numbers(*node, path, bounds, 0);
  }

  /// Rejects every key of the table (and of its defaults) that no read asked for.
  void finish() const {
    check_unknown(table_, path_);
    check_unknown(defaults_, defaults_path_);
  }

  const toml::node* node_of(const std::string& key) const {
    if (table_ && table_->get(key)) return table_->get(key);
    return defaults_ ? defaults_->get(key) : nullptr;
  }

 private:
  template <class E>
  static std::vector<std::string> names_of() {
    std::vector<std::string> out;
    for (const auto& entry : OptionNames<E>::names) out.emplace_back(entry.first);
    return out;
  }

  /// The entry of scenario_schema() for a read of `key`, without its default.
  ScenarioKey entry(const std::string& key, std::string kind, const char* description, const Bounds& bounds) const {
    ScenarioKey k;
    // "robots[3]" is one entry of [[robots]]: the schema names the key of every entry, robots[].
    std::string table;
    bool in_index = false;
    for (const char c : path_) {
      if (c == '[') table += "[]";
      if (c == '[' || c == ']') {
        in_index = c == '[';
      } else if (!in_index) {
        table += c;
      }
    }
    k.path = table.empty() ? key : table + "." + key;
    if (!defaults_path_.empty()) k.defaults_path = defaults_path_ + "." + key;
    k.kind = std::move(kind);
    k.minimum = bounds.lo;
    k.maximum = bounds.hi;
    k.minimum_open = bounds.lo_open;
    k.maximum_open = bounds.hi_open;
    k.range = bounds.interval();
    k.description = description;
    return k;
  }

  template <class T>
  void record(const std::string& key, std::string kind, const char* description, const Default<T>& fallback,
              const Bounds& bounds, std::vector<std::string> choices = {}) const {
    ScenarioKey k = entry(key, std::move(kind), description, bounds);
    k.choices = std::move(choices);
    k.required = !fallback.value;
    if (fallback.value && fallback.note) {
      k.default_note = fallback.note;
    } else if (fallback.value) {
      k.default_value = toml_text(*fallback.value);
    }
    ctx_.schema->add(std::move(k));
  }

  /// The entry of a key that the scenario may leave out, with no default; `absent` says what that means.
  void record_optional(const std::string& key, std::string kind, const char* description, const Bounds& bounds,
                       const char* absent) const {
    ScenarioKey k = entry(key, std::move(kind), description, bounds);
    k.default_note = absent;
    ctx_.schema->add(std::move(k));
  }

  /// The default of a key the scenario leaves out (moved out of `fallback`), or the message that it is missing.
  template <class T>
  T required(const std::string& path, Default<T>& fallback, const char* what) const {
    if (!fallback.value) {
      ctx_.fail(path, nullptr, std::string("missing (") + (fallback.note ? fallback.note : what) + ")");
    }
    return std::move(*fallback.value);
  }

  double to_number(const toml::node& node, const std::string& path, const Bounds& bounds) const {
    if (!node.is_number()) ctx_.fail(path, &node, "expected a number");
    const double x = *node.value<double>();
    if (!bounds.check(x)) ctx_.fail(path, &node, bounds.describe());
    return x;
  }

  std::vector<double> numbers(const toml::node& node, const std::string& path, const Bounds& bounds,
                              size_t count) const {
    const toml::array* arr = node.as_array();
    const std::string expected =
        count ? "expected an array of " + std::to_string(count) + " numbers" : "expected an array of numbers";
    if (!arr || (count && arr->size() != count)) ctx_.fail(path, &node, expected);
    std::vector<double> out;
    for (const toml::node& item : *arr) {
      if (!item.is_number()) ctx_.fail(path, &node, expected);
      const double x = *item.value<double>();
      if (!bounds.check(x)) ctx_.fail(path, &node, "every entry " + bounds.describe());
      out.push_back(x);
    }
    return out;
  }

  void check_unknown(const toml::table* table, const std::string& path) const {
    if (!table) return;
    for (auto&& [key, node] : *table) {
      const std::string k(key.str());
      if (std::find(known_.begin(), known_.end(), k) != known_.end()) continue;
      std::string keys;
      for (const std::string& known : known_) keys += (keys.empty() ? "" : ", ") + known;
      const std::string name = path.empty() ? "the top level" : "[" + path + "]";
      ctx_.fail(path.empty() ? k : path + "." + k, &node, "unknown key; " + name + " takes: " + keys);
    }
  }

  const Context& ctx_;
  const toml::table* table_;
  std::string path_;
  const toml::table* defaults_;
  std::string defaults_path_;
  std::vector<std::string> known_;
};

}  // namespace copulacov::table_reading
