#include "table_reader.hpp"

#include <array>
#include <charconv>
#include <sstream>

namespace copulacov::table_reading {

std::string render(const toml::node& node) {
  std::ostringstream os;
  node.visit([&](const auto& n) { os << n; });
  std::string s = os.str();
  std::replace(s.begin(), s.end(), '\n', ' ');  // a table renders over several lines; messages are one line
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

std::string render_number(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

/// The shortest text that reads back as `x` ("0.1", "500", "1e-6"), for the schema.
std::string shortest(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  std::array<char, 32> buffer{};
  char* end = std::to_chars(buffer.data(), buffer.data() + buffer.size(), x).ptr;
  std::string s(buffer.data(), end);
  const std::size_t e = s.find('e');
  if (e == std::string::npos) return s;
  // to_chars writes the exponent as e-06 or e+07; e-6 and e7 read the same and better.
  std::string exponent = s.substr(e + 1);
  const bool negative = exponent.front() == '-';
  if (exponent.front() == '-' || exponent.front() == '+') exponent.erase(0, 1);
  exponent.erase(0, std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
  return s.substr(0, e) + "e" + (negative ? "-" : "") + exponent;
}

// A default as a TOML value, for the schema.
std::string toml_text(double x) {
  std::string s = shortest(x);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";  // 500.0, not the integer 500
  return s;
}
std::string toml_text(std::int64_t x) { return std::to_string(x); }
std::string toml_text(bool x) { return x ? "true" : "false"; }
std::string toml_text(const std::string& x) {
  std::string out = "\"";
  for (const char c : x) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}
std::string toml_text(const Vector2d& x) { return "[" + toml_text(x.x()) + ", " + toml_text(x.y()) + "]"; }
std::string toml_text(const Matrix2d& x) {
  return "[[" + toml_text(x(0, 0)) + ", " + toml_text(x(0, 1)) + "], [" + toml_text(x(1, 0)) + ", " +
         toml_text(x(1, 1)) + "]]";
}

void check_shape(const std::string& text, const std::string& source_name) {
  std::string open;  // the [ and { open now, innermost last
  int line = 1;
  int key_dots = 0;
  bool in_key = true;  // in a key: before a top-level line's '=', in a header, or after { or an inline table's ,
  auto fail = [&](const std::string& why) { throw InputError(source_name + ":" + std::to_string(line) + ": " + why); };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      key_dots = 0;
      in_key = open.empty();
    } else if (c == '#') {
      while (i + 1 < text.size() && text[i + 1] != '\n') ++i;
    } else if (c == '"' || c == '\'') {
      const bool multi = text.compare(i, 3, std::string(3, c)) == 0;
      const std::string end = multi ? std::string(3, c) : std::string(1, c);
      std::size_t j = i + (multi ? 3 : 1);
      for (; j < text.size(); ++j) {
        if (c == '"' && text[j] == '\\') {
          ++j;
        } else if (text.compare(j, end.size(), end) == 0) {
          break;
        } else if (text[j] == '\n') {
          if (!multi) break;  // an unterminated string: the parser reports it
          ++line;
        }
      }
      i = j + (multi ? 2 : 0);
    } else if (c == '[' || c == '{') {
      open += c;
      if (open.size() > static_cast<std::size_t>(kMaxNesting)) {
        fail("nested deeper than " + std::to_string(kMaxNesting) + " levels");
      }
      if (c == '{') in_key = true;
    } else if (c == ']' || c == '}') {
      if (!open.empty()) open.pop_back();
    } else if (c == '=') {
      in_key = false;
    } else if (c == ',') {
      in_key = !open.empty() && open.back() == '{';  // the next key of an inline table; an array's next value
    } else if (c == '.' && in_key) {
      if (++key_dots > kMaxKeyParts) fail("a key of more than " + std::to_string(kMaxKeyParts) + " dotted parts");
    }
  }
}

}  // namespace copulacov::table_reading
