#pragma once
/// @file
/// The names of every enumerated option, one table per enum: the scenario loader reads and writes scenarios
/// with them (scenario_loader.cc), the Python bindings return and parse them, and Python lists them
/// (copulacov._core.option_names). Nothing else spells an option's names, so reordering an enum cannot leave
/// a second copy out of step. An enumerator added without a name here makes name_of throw a logic_error
/// naming the option (scenario_to_toml of a scenario using it fails); tests/cpp/test_option_names.cc checks
/// that each table maps its enumerators 0, 1, … one to one.

#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "copulacov/scenario.hpp"

namespace copulacov {

/// OptionNames<E>::key (where the option lives in a scenario file) and ::names (every value's name, in the
/// order the docs and error messages list them); defined for each enumerated option below.
template <class E>
struct OptionNames;

template <class E, std::size_t N>
using NameTable = std::array<std::pair<std::string_view, E>, N>;

template <>
struct OptionNames<Objective> {
  static constexpr std::string_view key = "robots[].objectives";
  static constexpr NameTable<Objective, 4> names{{{"avoidance", Objective::kAvoidance},
                                                  {"proximity", Objective::kProximity},
                                                  {"coverage", Objective::kCoverage},
                                                  {"global_coverage", Objective::kGlobalCoverage}}};
};

template <>
struct OptionNames<MapSharing> {
  static constexpr std::string_view key = "simulation.map_sharing";
  static constexpr NameTable<MapSharing, 4> names{{{"component", MapSharing::kComponent},
                                                   {"global", MapSharing::kGlobal},
                                                   {"all", MapSharing::kAll},
                                                   {"none", MapSharing::kNone}}};
};

template <>
struct OptionNames<HeadingError> {
  static constexpr std::string_view key = "controller.heading_error";
  static constexpr NameTable<HeadingError, 3> names{
      {{"wrap", HeadingError::kWrap}, {"half_turn", HeadingError::kHalfTurn}, {"literal", HeadingError::kLiteral}}};
};

template <>
struct OptionNames<CoverageScaling> {
  static constexpr std::string_view key = "controller.coverage_scaling";
  static constexpr NameTable<CoverageScaling, 2> names{
      {{"normalized", CoverageScaling::kNormalized}, {"raw", CoverageScaling::kRaw}}};
};

template <>
struct OptionNames<NearestUncoveredMethod> {
  static constexpr std::string_view key = "controller.nearest_uncovered";
  static constexpr NameTable<NearestUncoveredMethod, 2> names{
      {{"diamond", NearestUncoveredMethod::kDiamond}, {"euclidean", NearestUncoveredMethod::kEuclidean}}};
};

template <>
struct OptionNames<ProximitySum> {
  static constexpr std::string_view key = "controller.proximity_sum";
  static constexpr NameTable<ProximitySum, 3> names{
      {{"auto", ProximitySum::kAuto}, {"direct", ProximitySum::kDirect}, {"moments", ProximitySum::kMoments}}};
};

template <>
struct OptionNames<Progress> {
  static constexpr std::string_view key = "controller.progress";
  static constexpr NameTable<Progress, 2> names{{{"paper", Progress::kPaper}, {"reach", Progress::kReach}}};
};

template <>
struct OptionNames<SensingCredit> {
  static constexpr std::string_view key = "uncertainty.sensing_credit";
  static constexpr NameTable<SensingCredit, 2> names{
      {{"bounded", SensingCredit::kBounded}, {"measured", SensingCredit::kMeasured}}};
};

/// Calls f(E{}) once for every enumerated option E that has a table above, in the order of the tables: the
/// one list of them, for whoever needs all (the bindings' option_names, the tables' test).
template <class F>
void for_each_option(F&& f) {
  f(Objective{});
  f(MapSharing{});
  f(HeadingError{});
  f(CoverageScaling{});
  f(NearestUncoveredMethod{});
  f(ProximitySum{});
  f(Progress{});
  f(SensingCredit{});
}

/// The name of `value`; std::logic_error for an enumerator the table lacks (a programming error).
template <class E>
std::string_view name_of(E value) {
  for (const auto& [name, v] : OptionNames<E>::names) {
    if (v == value) return name;
  }
  throw std::logic_error(std::string(OptionNames<E>::key) + ": an enumerator without a name in option_names.hpp");
}

/// The value named `name`, or nullopt.
template <class E>
std::optional<E> value_named(std::string_view name) {
  for (const auto& [n, v] : OptionNames<E>::names) {
    if (n == name) return v;
  }
  return std::nullopt;
}

/// The names as a list for a message: "a, b or c".
template <class E>
std::string name_list(std::string_view last_separator = " or ") {
  std::string out;
  const auto& names = OptionNames<E>::names;
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (k > 0) out += k + 1 == names.size() ? std::string(last_separator) : std::string(", ");
    out += names[k].first;
  }
  return out;
}

}  // namespace copulacov
