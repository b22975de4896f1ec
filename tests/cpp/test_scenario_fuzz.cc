// Fuzz test of the scenario loader: mutants of the shipped scenarios (byte flips, deletions, duplicated and
// swapped lines, random values put into keys, type changes, unknown keys) must each give either a scenario
// that the simulator accepts, or one InputError with a one-line message. Nothing else may escape: no other
// exception, no crash, no undefined behaviour under the sanitizers. Fixed seed and mutant count.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"

namespace copulacov {
namespace {

constexpr int kMutantsPerScenario = 250;

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string join_lines(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

// TOML values of every type and edge (one a line), shared with the Python fuzz test.
const std::vector<std::string> kOddValues =
    split_lines(read_text(std::string(COPULACOV_SOURCE_DIR) + "/tests/data/odd_toml_values.txt"));

class Mutator {
 public:
  explicit Mutator(unsigned seed) : rng_(seed) {}

  std::string mutate(const std::string& original) {
    std::string text = original;
    const int edits = pick(1, 3);
    for (int e = 0; e < edits; ++e) text = edit(text);
    return text;
  }

 private:
  int pick(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  template <class T>
  const T& any_of(const std::vector<T>& v) {
    return v[static_cast<size_t>(pick(0, static_cast<int>(v.size()) - 1))];
  }

  std::string edit(std::string text) {
    std::vector<std::string> lines = split_lines(text);
    if (text.empty() || lines.empty()) return any_of(kOddValues);
    auto line_index = [&] { return static_cast<size_t>(pick(0, static_cast<int>(lines.size()) - 1)); };
    // Lines holding `key = value`.
    std::vector<size_t> assignments;
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].find('=') != std::string::npos && lines[i].find('#') != 0) assignments.push_back(i);
    }
    switch (pick(0, 8)) {
      case 0: {  // flip a byte
        const size_t at = static_cast<size_t>(pick(0, static_cast<int>(text.size()) - 1));
        text[at] = static_cast<char>(text[at] ^ static_cast<char>(pick(1, 255)));
        return text;
      }
      case 1: {  // delete a byte range
        const size_t at = static_cast<size_t>(pick(0, static_cast<int>(text.size()) - 1));
        text.erase(at, static_cast<size_t>(pick(1, 20)));
        return text;
      }
      case 2:  // delete a line
        lines.erase(lines.begin() + static_cast<long>(line_index()));
        break;
      case 3: {  // duplicate a line somewhere
        const std::string copy = lines[line_index()];
        lines.insert(lines.begin() + static_cast<long>(line_index()), copy);
        break;
      }
      case 4:
      case 5: {  // a random value into a key
        if (assignments.empty()) break;
        std::string& line = lines[any_of(assignments)];
        line = line.substr(0, line.find('=') + 1) + " " + any_of(kOddValues);
        break;
      }
      case 6: {  // change a value's type: quote it, take an array's first element, or unquote a string
        if (assignments.empty()) break;
        std::string& line = lines[any_of(assignments)];
        const size_t eq = line.find('=');
        std::string value = line.substr(eq + 1);
        const size_t comment = value.find(" #");
        if (comment != std::string::npos) value = value.substr(0, comment);
        if (value.find('"') != std::string::npos) {
          value.erase(std::remove(value.begin(), value.end(), '"'), value.end());
        } else if (value.find('[') != std::string::npos) {
          const size_t lo = value.find_first_not_of(" [");
          const size_t hi = value.find_first_of(",]", lo);
          value = lo == std::string::npos ? "[]" : value.substr(lo, hi - lo);
        } else {
          value = "\"" + value + "\"";
        }
        line = line.substr(0, eq + 1) + " " + value;
        break;
      }
      case 7: {  // an unknown key, or a key renamed
        const size_t i = line_index();
        if (pick(0, 1) == 0 || lines[i].find('=') == std::string::npos) {
          lines.insert(lines.begin() + static_cast<long>(i),
                       "bogus_key_" + std::to_string(pick(0, 99)) + " = " + any_of(kOddValues));
        } else {
          lines[i] = "renamed_" + lines[i];
        }
        break;
      }
      default:  // swap two lines (moves keys between tables)
        std::swap(lines[line_index()], lines[line_index()]);
    }
    return join_lines(lines);
  }

  std::mt19937 rng_;
};

TEST(ScenarioFuzz, MutatedShippedScenariosLoadOrFailCleanly) {
  int accepted = 0;
  int rejected = 0;
  for (const char* name : {"paper_simulation.toml", "experiment1.toml", "experiment2.toml"}) {
    const std::string original = read_text(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/" + name);
    ASSERT_FALSE(original.empty()) << name;
    ASSERT_NO_THROW(parse_scenario(original, name));
    Mutator mutator(4242);
    for (int m = 0; m < kMutantsPerScenario; ++m) {
      const std::string text = mutator.mutate(original);
      SCOPED_TRACE(::testing::Message() << name << " mutant " << m << ":\n" << text);
      Scenario scenario;
      try {
        scenario = parse_scenario(text, "mutant.toml");
      } catch (const InputError& e) {
        ++rejected;
        const std::string what = e.what();
        EXPECT_FALSE(what.empty());
        EXPECT_EQ(what.find('\n'), std::string::npos) << "not one line: " << what;
        EXPECT_EQ(what.rfind("mutant.toml", 0), 0u) << "does not name the file: " << what;
        continue;
      }
      ++accepted;
      // A scenario the loader accepts runs: the controllers build (the copula solves (16)) and steps go.
      ASSERT_FALSE(scenario.robots.empty());
      EXPECT_GT(scenario.simulation.dt_s, 0.0);
      EXPECT_GE(scenario.domain.grid.cells(), 4);
      const double layers = static_cast<double>(scenario.robots.size()) * static_cast<double>(scenario.robots.size());
      if (layers * scenario.domain.grid.cells() > 5e6) continue;  // big but valid: loading is what is tested
      Simulator sim(scenario);
      for (int s = 0; s < 3; ++s) sim.step();
      for (const Pose& p : sim.poses()) EXPECT_TRUE(p.position_m.allFinite());
    }
  }
  // The mutants exercised both outcomes.
  EXPECT_GT(accepted, 30);
  EXPECT_GT(rejected, 300);
}

TEST(ScenarioFuzz, MalformedOverridesFailCleanly) {
  const std::string original = read_text(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml");
  const std::vector<std::string> overrides{"robots[99999999999999999999].heading_rad=1",
                                           "robots[18446744073709551616].name=x",
                                           "robots[0]=1",
                                           "robots.0.heading_rad=1",
                                           "=1",
                                           "simulation",
                                           "simulation.dt_s",
                                           "simulation.dt_s=",
                                           "a.b.c.d=[",
                                           "robots[0].heading_rad.x=1",
                                           "domain.grid_points[0]=5",
                                           "robots[-1].heading_rad=1",
                                           "robots[]=1",
                                           "[0].x=1",
                                           "robots[0].\xff\xfe=1",
                                           "robots[\xd9\xa3].heading_rad=1",
                                           "simulation.dt_s=nan"};
  for (const std::string& o : overrides) {
    SCOPED_TRACE(o);
    try {
      parse_scenario(original, "paper.toml", {o});
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace copulacov
