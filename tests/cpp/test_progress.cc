// The progress extension (controller.progress = "reach", docs/progress.md): the option loads and is validated,
// the shipped paper scenarios keep the paper's law, and on a balanced situation where the paper's law (45)–(49)
// provably never moves again the extension covers every remaining cell.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/objectives.hpp"
#include "copulacov/scenario_loader.hpp"

namespace copulacov {
namespace {

const std::string kSource = "progress.toml";
const std::string kScenario = R"(name = "progress"
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
grid_points = [41, 41]
[robot_defaults]
objectives = ["avoidance", "proximity", "coverage", "global_coverage"]
indifference = [0.3, 0.65, 0.01, 0.01]
[[robots]]
position_m = [1.0, 1.0]
heading_rad = 0.0
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 8.0
)";

std::string error_of(const std::string& text, const std::vector<std::string>& overrides) {
  try {
    parse_scenario(text, kSource, overrides);
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

TEST(Progress, OptionLoadsWithTheExtensionAsDefault) {
  const Scenario s = parse_scenario(kScenario, kSource);
  EXPECT_EQ(s.controller.progress, Progress::kReach);
  EXPECT_EQ(ControllerOptions{}.progress, Progress::kReach);
  EXPECT_EQ(s.controller.progress_reach_fraction, 0.5);
  EXPECT_EQ(s.controller.progress_min_cosine, 0.5);
  EXPECT_EQ(s.controller.progress_clearance_m, 0.05);
  const Scenario p = parse_scenario(kScenario, kSource,
                                    {"controller.progress=paper", "controller.progress_reach_fraction=0.25",
                                     "controller.progress_min_cosine=1.0", "controller.progress_clearance_m=0.2"});
  EXPECT_EQ(p.controller.progress, Progress::kPaper);
  EXPECT_EQ(p.controller.progress_reach_fraction, 0.25);
  EXPECT_EQ(p.controller.progress_min_cosine, 1.0);
  EXPECT_EQ(p.controller.progress_clearance_m, 0.2);
  EXPECT_EQ(parse_scenario(kScenario + "[controller]\nprogress = \"reach\"\n", kSource).controller.progress,
            Progress::kReach);
}

TEST(Progress, BadValuesAreRejectedNamingTheKey) {
  for (const auto& [override_, fragment] : std::vector<std::pair<std::string, std::string>>{
           {"controller.progress=fast", "paper"},
           {"controller.progress_reach_fraction=1.0", "progress_reach_fraction"},
           {"controller.progress_reach_fraction=-0.1", "progress_reach_fraction"},
           {"controller.progress_min_cosine=0.0", "progress_min_cosine"},
           {"controller.progress_min_cosine=1.5", "progress_min_cosine"},
           {"controller.progress_clearance_m=0.0", "progress_clearance_m"}}) {
    const std::string message = error_of(kScenario, {override_});
    EXPECT_NE(message.find(fragment), std::string::npos) << override_ << ": " << message;
    EXPECT_NE(message.find(kSource), std::string::npos) << message;
  }
  const std::string typo = error_of(kScenario + "[controller]\nprogres = \"paper\"\n", {});
  EXPECT_NE(typo.find("progres"), std::string::npos) << typo;
}

TEST(Progress, ShippedPaperScenariosUseThePapersLaw) {
  for (const char* name : {"paper_simulation.toml", "experiment1.toml", "experiment2.toml"}) {
    const Scenario s = load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/" + name);
    EXPECT_EQ(s.controller.progress, Progress::kPaper) << name;
  }
}

// One robot alone (no avoidance or proximity term), the grid spacing h = 0.125 m and R̃ = 1.25 m = 10 h, both exact
// in binary. Every grid point is covered except the twelve at distance exactly R̃ from the robot's grid point:
// (±10, 0), (0, ±10), (±6, ±8), (±8, ±6) cells (3-4-5 triangles). Sensing (27) reaches only points strictly closer
// than R̃, so those points receive nothing; a_i (35) sums over the sensing disk, where nothing is under-covered,
// so it is exactly zero; the nearest uncovered point lies at ‖x − x̃*‖ = R̃, so (37) and (38) are zero. Hence
// ∇ρ = 0, (47)–(48) give u1 = u2 = 0, and nothing ever changes: the paper's law stalls for ever.
struct Ring {
  Scenario scenario;
  CoverageMap map;
  std::vector<int> ring;
};

Ring make_ring() {
  Ring r;
  Scenario& s = r.scenario;
  s.domain.min_m = {0.0, 0.0};
  s.domain.max_m = {5.0, 5.0};
  s.domain.grid.origin = {0.0, 0.0};
  s.domain.grid.spacing = 0.125;
  s.domain.grid.nx = 41;
  s.domain.grid.ny = 41;
  s.domain.c_star = 1.0;
  s.domain.d_max_m = 5.0 * std::sqrt(2.0);
  s.domain.centroid_m = {2.5, 2.5};
  RobotConfig robot;
  robot.name = "alone";
  robot.position_m = {2.5, 2.5};  // grid point (20, 20)
  robot.heading_rad = 0.3;
  robot.sensing_radius_m = 1.25;
  s.robots.push_back(robot);
  r.map = CoverageMap(s.domain.grid, 1.0);
  const int offsets[12][2] = {{10, 0}, {-10, 0}, {0, 10}, {0, -10}, {6, 8},  {-6, 8},
                              {6, -8}, {-6, -8}, {8, 6},  {-8, 6},  {8, -6}, {-8, -6}};
  for (int c = 0; c < s.domain.grid.cells(); ++c) r.map.set(c, 1.0);
  for (const auto& o : offsets) {
    const int cell = s.domain.grid.index(20 + o[0], 20 + o[1]);
    const Vector2d d = s.domain.grid.point(20 + o[0], 20 + o[1]) - robot.position_m;
    EXPECT_EQ(d.squaredNorm(), robot.sensing_radius_m * robot.sensing_radius_m);  // exactly on the rim
    r.map.set(cell, 0.0);
    r.ring.push_back(cell);
  }
  return r;
}

// Closed loop of one robot written out here: controls from the state and map at t, sensing (27)–(28) added with
// the position at t (left rectangle rule), then the Euler step (17). Returns the time at which every cell of the
// map is covered, or a negative number if that does not happen within t_max_s.
double run_alone(const Scenario& s, CoverageMap& map, Pose& pose, double dt_s, double t_max_s) {
  const RobotConfig& robot = s.robots.front();
  RobotController controller(robot, s.domain, s.controller);
  const GridGeometry& grid = s.domain.grid;
  const std::vector<ObstacleConfig> no_obstacles;
  for (int step = 0; step * dt_s < t_max_s; ++step) {
    if (map.uncovered_cells() == 0) return step * dt_s;
    const ControlOutput out = controller.compute(0, pose, std::vector<Vector2d>{pose.position_m}, no_obstacles, map);
    for (int c = 0; c < grid.cells(); ++c) {
      const double q = map.value(c);
      if (q >= s.domain.c_star) continue;
      const Vector2d p = grid.point(c % grid.nx, c / grid.nx);
      const double increment =
          dt_s * sensing((p - pose.position_m).squaredNorm(), robot.sensing_peak, robot.sensing_radius_m);
      if (increment > 0.0) map.set(c, std::min(s.domain.c_star, q + increment));
    }
    pose = unicycle_step(pose, out.u1_mps, out.u2_radps, dt_s);
  }
  return map.uncovered_cells() == 0 ? t_max_s : -1.0;
}

TEST(Progress, PapersLawStallsOnARingOfRimCellsAndTheExtensionCoversThem) {
  for (HeadingError heading : {HeadingError::kWrap, HeadingError::kHalfTurn}) {
    {
      Ring r = make_ring();
      r.scenario.controller.progress = Progress::kPaper;
      r.scenario.controller.heading_error = heading;
      Pose pose{r.scenario.robots.front().position_m, r.scenario.robots.front().heading_rad};
      const Pose start = pose;
      EXPECT_LT(run_alone(r.scenario, r.map, pose, 0.1, 200.0), 0.0);
      EXPECT_EQ(pose.position_m, start.position_m);  // never moved
      EXPECT_EQ(pose.heading_rad, start.heading_rad);
      EXPECT_EQ(r.map.uncovered_cells(), 12);
      for (int cell : r.ring) EXPECT_EQ(r.map.value(cell), 0.0);
    }
    {
      Ring r = make_ring();
      r.scenario.controller.progress = Progress::kReach;
      r.scenario.controller.heading_error = heading;
      Pose pose{r.scenario.robots.front().position_m, r.scenario.robots.front().heading_rad};
      const double t = run_alone(r.scenario, r.map, pose, 0.1, 200.0);
      EXPECT_GT(t, 0.0) << r.map.uncovered_cells() << " of 12 rim cells left uncovered";
      EXPECT_EQ(r.map.uncovered_cells(), 0);
    }
  }
}

// The same balance, and the extension's command at the balanced state: the paper's law gives zero inputs, the
// extension full-magnitude ones (u1 = ±k, u2 = ±k_θ, the paper's bang-bang structure) and reports the change.
TEST(Progress, TheExtensionsCommandAtTheBalanceIsBangBangAndMarkedChanged) {
  Ring r = make_ring();
  const RobotConfig& robot = r.scenario.robots.front();
  const Pose pose{robot.position_m, robot.heading_rad};
  const std::vector<Vector2d> positions{robot.position_m};
  r.scenario.controller.progress = Progress::kPaper;
  const ControlOutput paper =
      RobotController(robot, r.scenario.domain, r.scenario.controller).compute(0, pose, positions, {}, r.map);
  EXPECT_EQ(paper.u1_mps, 0.0);
  EXPECT_EQ(paper.u2_radps, 0.0);
  EXPECT_FALSE(paper.progress_changed);
  r.scenario.controller.progress = Progress::kReach;
  const ControlOutput reach =
      RobotController(robot, r.scenario.domain, r.scenario.controller).compute(0, pose, positions, {}, r.map);
  EXPECT_EQ(std::abs(reach.u1_mps), robot.speed_gain_mps);
  EXPECT_EQ(std::abs(reach.u2_radps), robot.turn_gain_radps);
  EXPECT_TRUE(reach.progress_changed);
  // (37) with the reach radius αR̃: v = (R̃² − (αR̃)²)²/d_max² at distance R̃ from the target.
  const double R = robot.sensing_radius_m;
  const double a = r.scenario.controller.progress_reach_fraction * R;
  const double d_max = r.scenario.domain.d_max_m;
  EXPECT_NEAR(reach.values[static_cast<size_t>(Objective::kGlobalCoverage)],
              (R * R - a * a) * (R * R - a * a) / (d_max * d_max), 1e-15);
}

// Behind an obstacle: the straight way to the only uncovered points crosses the obstacle, so the extension's target
// comes from the grid path in free space, whose waypoint is in straight free line of sight of the robot.
TEST(Progress, TargetBehindAnObstacleIsReachedAlongAFreePath) {
  Ring r = make_ring();
  for (int c = 0; c < r.scenario.domain.grid.cells(); ++c) r.map.set(c, 1.0);
  const GridGeometry& grid = r.scenario.domain.grid;
  const int target_cell = grid.index(36, 20);  // (4.5, 2.5)
  r.map.set(target_cell, 0.0);
  ObstacleConfig wall;
  wall.position_m = {3.5, 2.5};
  wall.avoidance_radius_m = 0.4;
  wall.detection_radius_m = 0.6;
  wall.weight_matrix << 4.0, 0.0, 0.0, 0.25;  // an ellipse: 0.2 m across x, 0.8 m along y
  const std::vector<ObstacleConfig> obstacles{wall};
  r.scenario.controller.progress = Progress::kReach;
  RobotController controller(r.scenario.robots.front(), r.scenario.domain, r.scenario.controller);
  const Vector2d x(2.5, 2.5);
  const NearestUncovered nearest = find_nearest_uncovered(
      r.map, x, r.scenario.domain.d_max_m, r.scenario.domain.centroid_m, NearestUncoveredMethod::kDiamond);
  ASSERT_TRUE(nearest.found);
  const auto target = controller.progress_target(x, nearest, obstacles, r.map);
  ASSERT_TRUE(target.found);
  EXPECT_EQ(target.target, grid.point(36, 20));
  // The waypoint is not on the blocked straight line, and the straight way to it keeps clear of the ellipse.
  EXPECT_GT(std::abs(target.waypoint.y() - 2.5), 0.5);
  for (int k = 0; k <= 100; ++k) {
    const Vector2d p = x + (k / 100.0) * (target.waypoint - x);
    const Vector2d d = p - wall.position_m;
    EXPECT_GE(std::sqrt(d.dot(wall.weight_matrix * d)), wall.avoidance_radius_m) << p.transpose();
  }
  EXPECT_GT(target.distance_m, (grid.point(36, 20) - x).norm());  // longer than the blocked straight line
}

}  // namespace
}  // namespace copulacov
