#pragma once
/// @file
/// Reading TOML scenarios (the format is documented in README.md and scenarios/*.toml).
/// Every check that needs the file's key names happens here, before anything runs; a bad scenario raises
/// one InputError whose message names the file, the key, the value and why.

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

}  // namespace copulacov
