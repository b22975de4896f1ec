// Coverage-guided fuzzing (libFuzzer) of the scenario loader on arbitrary bytes, as every front end reads
// them: the scenario text, then one --set override taken from the input's last line. Each input must load or
// raise InputError; anything else (another exception, a crash, a stack overflow, undefined behaviour under
// the sanitizers it is built with) is a finding. A loaded scenario must write back to TOML that reads back.
// Built and run by tools/fuzz.sh.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov/scenario_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  const auto newline = text.rfind('\n');
  if (newline != std::string::npos && text.compare(newline + 1, 6, "--set ") == 0) {
    overrides.push_back(text.substr(newline + 7));
    text.resize(newline);
  }
  try {
    const copulacov::Scenario s = copulacov::parse_scenario(text, "fuzz.toml", overrides);
    const std::string written = copulacov::scenario_to_toml(s);
    copulacov::parse_scenario(written, "written.toml");  // throws (a finding) if the record cannot be read
  } catch (const copulacov::InputError&) {
  }
  return 0;
}
