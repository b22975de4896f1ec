// Workspaces (ControlWorkspace, NearestSearch, GraphWorkspace) hold storage and search hints that callers pass
// explicitly: a result never depends on what a workspace held before, whichever robots, maps and grids it served.

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"
#include "search_references.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::expect_same;
using testing::uniform;

Scenario scenario(const std::string& name, std::vector<std::string> overrides = {}) {
  return load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/" + name, overrides);
}

void expect_equal(const ControlOutput& a, const ControlOutput& b) {
  EXPECT_EQ(a.u1_mps, b.u1_mps);
  EXPECT_EQ(a.u2_radps, b.u2_radps);
  EXPECT_EQ(a.goal, b.goal);
  EXPECT_EQ(a.goal_gradient, b.goal_gradient);
  EXPECT_EQ(a.nearest.cell, b.nearest.cell);
  EXPECT_EQ(a.safety_intervened, b.safety_intervened);
  EXPECT_EQ(a.progress_changed, b.progress_changed);
}

TEST(Workspaces, ControlsDoNotDependOnWhatTheWorkspaceServedBefore) {
  // Two teams on different grids, the progress extension and both searches: one workspace passed between all
  // their robots, in a shuffled order, computes what a fresh workspace computes for each.
  std::vector<Simulator> sims;
  sims.emplace_back(scenario("paper_simulation.toml", {"controller.progress=reach"}));
  sims.emplace_back(scenario("experiment1.toml", {"controller.nearest_uncovered=euclidean"}));
  for (int s = 0; s < 150; ++s) {
    for (Simulator& sim : sims) sim.step();
  }
  ControlWorkspace shared;
  std::mt19937 rng(4);
  for (int round = 0; round < 30; ++round) {
    Simulator& sim = sims[static_cast<size_t>(round % 2)];
    const int n = static_cast<int>(sim.poses().size());
    const int i = static_cast<int>(uniform(rng, 0.0, n - 1e-9));
    std::vector<Vector2d> positions;
    for (const Pose& p : sim.poses()) positions.push_back(p.position_m);
    const Scenario& sc = round % 2 == 0 ? scenario("paper_simulation.toml") : scenario("experiment1.toml");
    const TeamState team = make_team_state(sc, positions);
    const Pose& pose = sim.poses()[static_cast<size_t>(i)];
    const ControlOutput reused =
        sim.controller(i).compute(i, pose, team, sc.obstacles, sim.maps().robot_map(i), nullptr, shared);
    ControlWorkspace fresh;
    const ControlOutput alone =
        sim.controller(i).compute(i, pose, team, sc.obstacles, sim.maps().robot_map(i), nullptr, fresh);
    SCOPED_TRACE(::testing::Message() << "round " << round << " robot " << i);
    expect_equal(reused, alone);
  }
}

TEST(Workspaces, SearchHintsFromOtherMapsNeverChangeAnAnswer) {
  // A NearestSearch that answered on one map keeps those answers as hints; on another map of another size they
  // must be checked, never taken.
  std::mt19937 rng(8);
  NearestSearch shared;
  for (int trial = 0; trial < 200; ++trial) {
    GridGeometry g;
    g.spacing = 0.1;
    g.nx = 60 + trial % 90;
    g.ny = 70 + (trial * 7) % 80;
    CoverageMap map(g, 1.0);
    for (int c = 0; c < g.cells(); ++c) {
      if (uniform(rng, 0.0, 1.0) > 0.002) map.set(c, 1.0);
    }
    const Vector2d x(uniform(rng, 0.0, g.nx * g.spacing), uniform(rng, 0.0, g.ny * g.spacing));
    const Vector2d centroid(1.0, 1.0);
    for (auto method : {NearestUncoveredMethod::kDiamond, NearestUncoveredMethod::kEuclidean}) {
      NearestSearch fresh;
      expect_same(find_nearest_uncovered(map, x, 20.0, centroid, method, shared),
                  find_nearest_uncovered(map, x, 20.0, centroid, method, fresh), "shared against fresh");
    }
    if (::testing::Test::HasFailure()) return;
  }
}

}  // namespace
}  // namespace copulacov
