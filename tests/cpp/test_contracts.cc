// Contracts between parts of the program (COPULACOV_DEMAND): a caller that breaks one gets a ContractViolation
// naming what was wrong and where it was checked, not a read past the end of a vector.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/reference.hpp"
#include "copulacov/scenario_loader.hpp"

namespace copulacov {
namespace {

Scenario paper() { return load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml"); }

// Runs f, which must throw a ContractViolation whose message contains `fragment`.
template <class F>
void expect_violation(F&& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "no ContractViolation (expected one mentioning '" << fragment << "')";
  } catch (const ContractViolation& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Contracts, TeamMapsNeedOnePositionPerRobotAndGroupsOfItsRobots) {
  const Scenario s = paper();
  std::vector<SensorModel> sensors(3, SensorModel{1.0, 1.0});
  TeamMaps maps(s.domain.grid, s.domain.c_star, sensors);
  expect_violation([&] { maps.sense({{1.0, 1.0}, {2.0, 2.0}}, 0.1); }, "2 positions for 3 robots");
  maps.sense({{1.0, 1.0}, {2.0, 2.0}, {3.0, 3.0}}, 0.1);
  expect_violation([&] { maps.share({{0, 1}, {2, 3}}); }, "group 1 names robot 3 of 3");
}

TEST(Contracts, TheControllerNeedsItsRobotInTheTeam) {
  const Scenario s = paper();
  const RobotController controller(s.robots[0], s.domain, s.controller);
  const CoverageMap map(s.domain.grid, s.domain.c_star);
  const Pose pose{{1.0, 1.0}, 0.5};
  expect_violation([&] { controller.compute(2, pose, {{1.0, 1.0}, {2.0, 2.0}}, {}, map); }, "robot 2 of a team of 2");
}

TEST(Contracts, GridFunctionsNeedValuesOfTheGridsShape) {
  const Scenario s = paper();
  const GridGeometry& g = s.domain.grid;
  GridValues wrong = GridValues::Zero(g.nx, g.ny - 1);
  const std::string shape = "values of " + std::to_string(g.nx) + " x " + std::to_string(g.ny - 1);
  expect_violation([&] { add_sensing(g, wrong, {1.0, 1.0}, 1.0, 1.0, 0.1); }, shape);
  expect_violation([&] { coverage_error(g, wrong, 1.0); }, shape);
  expect_violation([&] { coverage_direction(g, wrong, 1.0, {1.0, 1.0}, 1.0, 1.0); }, shape);
  expect_violation(
      [&] { find_nearest_uncovered(g, wrong, 1.0, {1.0, 1.0}, 5.0, {5.0, 5.0}, NearestUncoveredMethod::kDiamond); },
      shape);
  expect_violation([&] { reference::coverage_error(g, wrong, 1.0); }, "another shape");
}

}  // namespace
}  // namespace copulacov
