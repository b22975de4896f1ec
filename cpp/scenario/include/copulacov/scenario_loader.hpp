#pragma once
/// @file
/// Reading TOML scenarios (every key: docs/scenario_format.md, generated from scenario_schema(); commented
/// examples: scenarios/*.toml). Every check that needs the file's key names happens here, before anything runs;
/// a bad scenario raises one InputError whose message names the file, the key, the value and why.

#include <limits>
#include <string>
#include <vector>

#include "copulacov/scenario.hpp"

namespace copulacov {

/// Reads and validates the scenario at `path`. `overrides` are "key=value" strings applied before
/// validation: the key is a dotted path with array indices (`simulation.dt_s`, `robots[0].heading_rad`),
/// the value a TOML value (a bare word is taken as a string).
Scenario load_scenario_file(const std::string& path, const std::vector<std::string>& overrides = {});

/// The same for TOML text; `source_name` is used in messages.
Scenario parse_scenario(const std::string& toml_text, const std::string& source_name,
                        const std::vector<std::string>& overrides = {});

/// The scenario as TOML text with every key written out (no defaults, profiles or noise_scale left to
/// resolve), which parse_scenario reads back into an equal scenario: the record of exactly what a run ran.
/// `source` is not part of it.
std::string scenario_to_toml(const Scenario& scenario);

/// Bytes the in-process simulation needs for its coverage maps at worst: one view per robot plus the union
/// (TeamMaps). Each robot node holds N layers of its own.
double coverage_memory_bytes(int robots, long long cells);

/// One key of the scenario format as the loader reads it: where it is, what it takes, its default.
struct ScenarioKey {
  /// A dotted path (`simulation.dt_s`); `robots[].` and `obstacles[].` for a key of every entry of an array of
  /// tables (`robots[].position_m`); a table's own name (`domain`, `robots`) for the table itself.
  std::string path;
  /// The table of defaults that may give the key for every entry (`robot_defaults.position_m`), else empty.
  std::string defaults_path;
  /// One of: table, array of tables, number, integer, boolean, string, choice, 2 numbers, 2 integers,
  /// 2x2 matrix, list of numbers, list of choices.
  std::string kind;
  /// The names a choice takes (that each entry takes, for a list of choices).
  std::vector<std::string> choices;
  /// The range the loader checks on a number or an integer, or on every entry of 2 numbers, 2 integers or a
  /// list of numbers: ±infinity where unbounded. Every number must also be finite.
  double minimum = -std::numeric_limits<double>::infinity();
  double maximum = std::numeric_limits<double>::infinity();
  bool minimum_open = false;
  bool maximum_open = false;
  /// The same range as text: "[0, 1)", "> 0", ">= 2"; empty when unbounded.
  std::string range;
  /// Every scenario must give the key (for an entry of an array of tables: the entry or its defaults table).
  bool required = false;
  /// The default as a TOML value ("0.1", "\"frank\"", "[0.0, 0.0]"); empty for a required key, and for a
  /// default that is not one fixed value (then default_note says what it is).
  std::string default_value;
  /// What the default is when it follows from other keys ("the domain's diagonal"), or what leaving the key
  /// out means ("no limit"); empty otherwise.
  std::string default_note;
  std::string description;
};

/// Every key the loader reads, in the order it reads them, each with its kind, range, default and description:
/// the loader's reader records them while it loads a minimal scenario, so the list is what loading checks (no
/// read depends on what the file holds). The defaults are the config structs' (scenario.hpp).
std::vector<ScenarioKey> scenario_schema();

}  // namespace copulacov
