// Runs one scenario in C++ alone and prints simulated seconds per wall second: the core's speed without
// Python around it. Usage: copulacov_bench_simulate SCENARIO [T_MAX_S] [KEY=VALUE ...]
#include <chrono>
#include <cstdio>
#include <ctime>
#include <exception>
#include <string>
#include <vector>

#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENARIO [T_MAX_S] [KEY=VALUE ...]\n", argv[0]);
    return 2;
  }
  try {
    std::vector<std::string> overrides{"simulation.stop_at_full_coverage=false"};
    for (int i = 3; i < argc; ++i) overrides.emplace_back(argv[i]);
    const copulacov::Scenario scenario = copulacov::load_scenario_file(argv[1], overrides);
    const double t_max = argc > 2 ? std::stod(argv[2]) : scenario.simulation.t_max_s;
    const auto start = std::chrono::steady_clock::now();
    const std::clock_t cpu_start = std::clock();
    const copulacov::SimulationRecord rec = copulacov::simulate(scenario, t_max);
    const double cpu = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // CPU time is what a shared machine's other jobs inflate least.
    std::printf(
        "%s: %lld steps, %.1f simulated s in %.4f wall s (%.4f CPU s): %.0fx real time (%.0fx per CPU s), "
        "%.1f us/step\n",
        scenario.name.c_str(), static_cast<long long>(rec.steps), rec.simulated_s, wall, cpu, rec.simulated_s / wall,
        rec.simulated_s / cpu, 1e6 * wall / static_cast<double>(rec.steps));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
