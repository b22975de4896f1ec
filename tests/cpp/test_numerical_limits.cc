// Numerical limits (paper §5.3, SPEC §7): objective values so large that w = e^{−v} underflows. The closed
// loop must produce no NaN, and the record must count, per objective, the (sample, robot) pairs in which the
// objective was inactive for that reason, so the run's summary can warn about it.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"

namespace copulacov {
namespace {

Scenario paper(std::vector<std::string> overrides) {
  return load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml", overrides);
}

// The definition, applied to the recorded values: w = e^{−v} below the smallest normal double.
std::array<std::int64_t, kNumObjectiveKinds> count_underflows(const SimulationRecord& rec) {
  std::array<std::int64_t, kNumObjectiveKinds> counts{};
  for (size_t at = 0; at < rec.values.size(); ++at) {
    const double v = rec.values[at];
    if (!std::isnan(v) && std::exp(-v) < std::numeric_limits<double>::min()) ++counts[at % kNumObjectiveKinds];
  }
  return counts;
}

void expect_no_nan(const SimulationRecord& rec) {
  for (double g : rec.goal) EXPECT_FALSE(std::isnan(g));
  for (double v : rec.values) EXPECT_FALSE(std::isnan(v));  // every robot uses all four objectives here
  for (double u : rec.controls) EXPECT_TRUE(std::isfinite(u));
  for (double p : rec.poses) EXPECT_TRUE(std::isfinite(p));
  for (double e : rec.coverage_error) EXPECT_TRUE(std::isfinite(e));
}

TEST(NumericalLimits, HealthyRunHasNoInactiveObjectives) {
  const SimulationRecord rec = simulate(paper({}), 20.0);
  expect_no_nan(rec);
  for (int k = 0; k < kNumObjectiveKinds; ++k) EXPECT_EQ(rec.inactive_objective_steps[static_cast<size_t>(k)], 0) << k;
}

TEST(NumericalLimits, RawCoverageErrorOnALargeDomainUnderflows) {
  // e(0) = n·C*³·h² = 301²·0.01 ≈ 906 > −ln(smallest normal) ≈ 708: with `raw` scaling, w_3 = 0 from the
  // start (the paper's reason to pre-scale).
  const Scenario scenario =
      paper({"domain.max_m=[30.0, 30.0]", "domain.grid_points=[301, 301]", "controller.coverage_scaling=raw"});
  const SimulationRecord rec = simulate(scenario, 3.0);
  expect_no_nan(rec);
  EXPECT_NEAR(rec.values[static_cast<size_t>(Objective::kCoverage)], 301.0 * 301.0 * 0.01, 1e-6);
  const auto expected = count_underflows(rec);
  EXPECT_EQ(rec.inactive_objective_steps, expected);
  // Every robot at every sample: 3 s of sensing cannot bring e below 708.
  EXPECT_EQ(rec.inactive_objective_steps[static_cast<size_t>(Objective::kCoverage)],
            static_cast<std::int64_t>(rec.samples) * rec.robots);
}

TEST(NumericalLimits, HugeProximityViolationUnderflows) {
  // Robot 3 starts about 11.4 m from the others with R̂ = 8: v_2 ≥ (130 − 64)² ≈ 4400.
  const SimulationRecord rec = simulate(paper({"robots[2].position_m=[1.0, 1.0]"}), 3.0);
  expect_no_nan(rec);
  EXPECT_EQ(rec.inactive_objective_steps, count_underflows(rec));
  EXPECT_GE(rec.inactive_objective_steps[static_cast<size_t>(Objective::kProximity)], 3 * 10);  // 3 robots, ≥ 1 s
}

TEST(NumericalLimits, RobotDeepInAnObstacleDetectionRegionUnderflows) {
  // Obstacle 0.12 m from robot 1 (r = 0.1, R = 0.6): v_1 = ((0.0144 − 0.36)/(0.0144 − 0.01))² ≈ 6200.
  const SimulationRecord rec = simulate(paper({"obstacles[0].position_m=[8.12, 10.0]"}), 3.0);
  expect_no_nan(rec);
  EXPECT_EQ(rec.inactive_objective_steps, count_underflows(rec));
  EXPECT_GE(rec.inactive_objective_steps[static_cast<size_t>(Objective::kAvoidance)], 1);
  EXPECT_GT(rec.values[static_cast<size_t>(Objective::kAvoidance)], 708.0);  // robot 0, sample 0
}

}  // namespace
}  // namespace copulacov
