// The names of the enumerated options (option_names.hpp), the one table the loader, scenario_to_toml, the
// bindings and Python use: every name reads back as its value and every value writes as its name, names and
// values are distinct, and each name, written into a scenario, loads as that value.

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "copulacov/option_names.hpp"
#include "copulacov/scenario_loader.hpp"

namespace copulacov {
namespace {

template <class E>
void check_table() {
  std::set<std::string_view> names;
  std::set<int> values;
  for (const auto& [name, value] : OptionNames<E>::names) {
    EXPECT_TRUE(names.insert(name).second) << OptionNames<E>::key << ": " << name << " twice";
    EXPECT_TRUE(values.insert(static_cast<int>(value)).second) << OptionNames<E>::key << ": a value named twice";
    EXPECT_EQ(name_of(value), name);
    EXPECT_EQ(value_named<E>(name), value);
  }
  // The enums number their enumerators 0, 1, …: the table holds exactly those.
  for (int k = 0; k < static_cast<int>(OptionNames<E>::names.size()); ++k) EXPECT_TRUE(values.count(k)) << k;
  EXPECT_EQ(value_named<E>("no such name"), std::nullopt);
}

TEST(OptionNames, EveryTableIsAOneToOneMapOfItsEnumerators) {
  int tables = 0;
  for_each_option([&tables](auto tag) {
    check_table<decltype(tag)>();
    ++tables;
  });
  EXPECT_EQ(tables, 8);
  EXPECT_EQ(name_list<Progress>(), "paper or reach");
  EXPECT_EQ(name_list<MapSharing>(", "), "component, global, all, none");
}

template <class E, class Field>
void check_loads(const std::string& base, Field field) {
  for (const auto& [name, value] : OptionNames<E>::names) {
    const std::string key(OptionNames<E>::key);
    const Scenario s = load_scenario_file(base, {key + "=\"" + std::string(name) + "\""});
    EXPECT_EQ(field(s), value) << key << " = " << name;
    // And scenario_to_toml writes it back under the same name.
    EXPECT_NE(scenario_to_toml(s).find(key.substr(key.find('.') + 1) + " = \"" + std::string(name) + "\""),
              std::string::npos)
        << key << " = " << name;
  }
}

TEST(OptionNames, EachNameLoadsAsItsValueAndIsWrittenBack) {
  const std::string base = std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml";
  check_loads<MapSharing>(base, [](const Scenario& s) { return s.simulation.map_sharing; });
  check_loads<HeadingError>(base, [](const Scenario& s) { return s.controller.heading_error; });
  check_loads<CoverageScaling>(base, [](const Scenario& s) { return s.controller.coverage_scaling; });
  check_loads<NearestUncoveredMethod>(base, [](const Scenario& s) { return s.controller.nearest_uncovered; });
  check_loads<ProximitySum>(base, [](const Scenario& s) { return s.controller.proximity_sum; });
  check_loads<Progress>(base, [](const Scenario& s) { return s.controller.progress; });
  check_loads<SensingCredit>(base, [](const Scenario& s) { return s.uncertainty.sensing_credit; });
}

}  // namespace
}  // namespace copulacov
