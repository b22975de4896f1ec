// The safety layer (docs/safety.md, SPEC §7): hand-computed steps against circles, ellipses and robot pairs;
// the command untouched when nobody is near; and, over random scenarios, no avoidance-region entry with the
// layer on where the raw dynamics (layer off) enter them.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "copulacov/errors.hpp"
#include "copulacov/objectives.hpp"
#include "copulacov/safety.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::kPi;
using testing::uniform;
using testing::uniform_int;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A scenario with the given robots (avoidance radius r) and obstacles, dt = 0.1 s, margin 1 mm.
Scenario world(std::vector<Vector2d> robots, double r, std::vector<ObstacleConfig> obstacles = {}) {
  Scenario s;
  for (size_t i = 0; i < robots.size(); ++i) {
    RobotConfig robot;
    robot.name = "robot" + std::to_string(i);
    robot.position_m = robots[i];
    robot.avoidance_radius_m = r;
    s.robots.push_back(robot);
  }
  s.obstacles = std::move(obstacles);
  s.simulation.dt_s = 0.1;
  s.safety.margin_m = 1e-3;
  return s;
}

ObstacleConfig obstacle(Vector2d at, double r, Matrix2d P = Matrix2d::Identity()) {
  ObstacleConfig o;
  o.position_m = at;
  o.avoidance_radius_m = r;
  o.detection_radius_m = 6.0 * r;
  o.weight_matrix = P;
  return o;
}

// ---------------------------------------------------------------------------------------------------------
// Single steps, expected values worked out by hand (u1 = 1 m/s, dt = 0.1 s: a 0.1 m step; margin 0.001 m).

TEST(SafeStep, CircleHeadOn) {
  const Scenario s = world({{0.0, 0.0}}, 0.1, {obstacle({1.0, 0.0}, 0.1)});
  const SafetyFilter dut(s);
  // 0.3 m from the centre: the step ends 0.2 m away, outside r + margin = 0.101 m: untouched.
  EXPECT_EQ(dut.safe_step(0, {{0.7, 0.0}, 0.0}, 1.0, {{0.7, 0.0}}).scale, 1.0);
  // 0.15 m from the centre: only 0.15 − 0.101 = 0.049 m of the 0.1 m step are free.
  const SafeStep near = dut.safe_step(0, {{0.85, 0.0}, 0.0}, 1.0, {{0.85, 0.0}});
  EXPECT_NEAR(near.scale, 0.49, 1e-12);
  EXPECT_TRUE(near.by_obstacle);
  EXPECT_EQ(near.limiting, 0);
  // Reversing (u1 < 0) along the same heading moves away: untouched; so does facing away.
  EXPECT_EQ(dut.safe_step(0, {{0.85, 0.0}, 0.0}, -1.0, {{0.85, 0.0}}).scale, 1.0);
  EXPECT_EQ(dut.safe_step(0, {{0.85, 0.0}, kPi}, 1.0, {{0.85, 0.0}}).scale, 1.0);
  // Turning in place is always safe.
  EXPECT_EQ(dut.safe_step(0, {{0.85, 0.0}, 0.0}, 0.0, {{0.85, 0.0}}).scale, 1.0);
}

TEST(SafeStep, EllipseUsesThePWeightedDistance) {
  // P = diag(1, 0.5): along y the P-distance is |dy|/√2, so r + margin = 0.101 is reached at |dy| = 0.101·√2.
  Matrix2d P = Matrix2d::Identity();
  P(1, 1) = 0.5;
  const Scenario s = world({{0.0, 0.0}}, 0.1, {obstacle({0.0, 0.0}, 0.1, P)});
  const SafetyFilter dut(s);
  const double stop_y = 0.101 * std::sqrt(2.0);  // 0.142836…
  const Pose above{{0.0, 0.2}, 1.5 * kPi};       // heading −y, towards the obstacle
  EXPECT_NEAR(dut.safe_step(0, above, 1.0, {above.position_m}).scale, (0.2 - stop_y) / 0.1, 1e-12);
  const Pose further{{0.0, 0.3}, 1.5 * kPi};  // 0.3 − 0.1428 > 0.1: untouched
  EXPECT_EQ(dut.safe_step(0, further, 1.0, {further.position_m}).scale, 1.0);
  // Along x the weight is 1: the same start distance 0.2 leaves 0.099 m.
  const Pose right{{0.2, 0.0}, kPi};
  EXPECT_NEAR(dut.safe_step(0, right, 1.0, {right.position_m}).scale, 0.99, 1e-12);
}

TEST(SafeStep, ThePathBetweenTwoSafeStatesIsChecked) {
  // A 0.4 m step (u1 = 4 m/s) from (−0.2, 0.05) to (0.2, 0.05) ends outside the circle of radius 0.1 around the
  // origin but passes through it. The buffered circle (0.101) is entered at x = −√(0.101² − 0.05²).
  const Scenario s = world({{0.0, 0.0}}, 0.1, {obstacle({0.0, 0.0}, 0.1)});
  const SafetyFilter dut(s);
  const Pose start{{-0.2, 0.05}, 0.0};
  const double entry_x = -std::sqrt(0.101 * 0.101 - 0.05 * 0.05);
  EXPECT_NEAR(dut.safe_step(0, start, 4.0, {start.position_m}).scale, (entry_x + 0.2) / 0.4, 1e-12);
  // Passing at 0.2 m to the side is untouched, however long the step.
  const Pose aside{{-0.2, 0.2}, 0.0};
  EXPECT_EQ(dut.safe_step(0, aside, 4.0, {aside.position_m}).scale, 1.0);
}

TEST(SafeStep, RobotPairsShareTheGapAndBothMayMoveAtOnce) {
  // Two robots 0.3 m apart, r = 0.1, facing each other: each may take half of the free gap minus the margin,
  // (0.3 − 0.1)/2 − 0.001 = 0.099 m of its 0.1 m step.
  const std::vector<Vector2d> at{{0.0, 0.0}, {0.3, 0.0}};
  const Scenario s = world(at, 0.1);
  const SafetyFilter dut(s);
  const SafeStep a = dut.safe_step(0, {at[0], 0.0}, 1.0, at);
  const SafeStep b = dut.safe_step(1, {at[1], kPi}, 1.0, at);
  EXPECT_NEAR(a.scale, 0.99, 1e-12);
  EXPECT_NEAR(b.scale, 0.99, 1e-12);
  EXPECT_FALSE(a.by_obstacle);
  EXPECT_EQ(a.limiting, 1);
  // Both moving at once end 0.3 − 2·0.099 = 0.102 m apart: r + 2·margin.
  EXPECT_NEAR(0.3 - 0.1 * (a.scale + b.scale), 0.102, 1e-12);
  // Only the approach along the pair's axis counts: at 60° off the axis the approach is half the step.
  EXPECT_EQ(dut.safe_step(0, {at[0], kPi / 3.0}, 1.0, at).scale, 1.0);  // 0.05 m approach < 0.099 m
  const std::vector<Vector2d> close{{0.0, 0.0}, {0.16, 0.0}};           // free: (0.16 − 0.1)/2 − 0.001 = 0.029
  EXPECT_NEAR(SafetyFilter(world(close, 0.1)).safe_step(0, {close[0], kPi / 3.0}, 1.0, close).scale, 0.58, 1e-12);
  // Sideways or away: untouched.
  EXPECT_EQ(dut.safe_step(0, {at[0], kPi / 2.0}, 1.0, at).scale, 1.0);
  EXPECT_EQ(dut.safe_step(0, {at[0], kPi}, 1.0, at).scale, 1.0);
}

TEST(SafeStep, PairRadiusIsTheLargerOfTheTwo) {
  Scenario s = world({{0.0, 0.0}, {0.5, 0.0}}, 0.1);
  s.robots[1].avoidance_radius_m = 0.3;  // r_01 = 0.3: free (0.5 − 0.3)/2 − 0.001 = 0.099 m for either robot
  const SafetyFilter dut(s);
  const std::vector<Vector2d> at{{0.0, 0.0}, {0.5, 0.0}};
  EXPECT_NEAR(dut.safe_step(0, {at[0], 0.0}, 1.0, at).scale, 0.99, 1e-12);
  EXPECT_NEAR(dut.safe_step(1, {at[1], kPi}, 1.0, at).scale, 0.99, 1e-12);
}

TEST(SafeStep, InsideTheBufferOnlyMovesThatDoNotCloseIn) {
  // Start 0.1005 m from a circle of radius 0.1: inside r + margin. Heading in: stop; heading out: free.
  const Scenario s = world({{0.0, 0.0}}, 0.1, {obstacle({0.0, 0.0}, 0.1)});
  const SafetyFilter dut(s);
  const Pose in{{0.1005, 0.0}, kPi};
  const Pose out{{0.1005, 0.0}, 0.0};
  EXPECT_EQ(dut.safe_step(0, in, 1.0, {in.position_m}).scale, 0.0);
  EXPECT_EQ(dut.safe_step(0, out, 1.0, {out.position_m}).scale, 1.0);
}

TEST(SafetyFilter, ApplyShortensU1TurnsTowardsTheNearerTangentAndFlagsIt) {
  // Robot 0.15 m from a circle of radius 0.1 at (1, 0), heading 0.3 rad (left of the centre): the step stops at
  // the buffered circle (radius 0.101; the smaller root of |d0 + τΔ|² = 0.101², by the textbook formula) and
  // the robot turns left, towards the tangent direction +π/2, whatever the controller asked for.
  const Scenario s = world({{0.85, 0.0}}, 0.1, {obstacle({1.0, 0.0}, 0.1)});
  const SafetyFilter dut(s);
  ControlOutput left;
  left.u1_mps = 1.0;
  left.u2_radps = -1.0;
  const Pose heading_left{{0.85, 0.0}, 0.3};
  dut.apply(0, heading_left, {heading_left.position_m}, &left);
  const double b = -0.15 * 0.1 * std::cos(0.3);                          // d0·Δ
  const double a = 0.01;                                                 // Δ·Δ
  const double c = 0.15 * 0.15 - 0.101 * 0.101;                          // |d0|² − ρ²
  EXPECT_NEAR(left.u1_mps, (-b - std::sqrt(b * b - a * c)) / a, 1e-12);  // ≈ 0.5255
  EXPECT_EQ(left.u2_radps, 1.0);                                         // k_θ = 1, counter-clockwise
  EXPECT_TRUE(left.safety_intervened);
  // Heading right of the centre: turn right, towards −π/2.
  ControlOutput right;
  right.u1_mps = 1.0;
  right.u2_radps = 1.0;
  const Pose heading_right{{0.85, 0.0}, 2.0 * kPi - 0.3};
  dut.apply(0, heading_right, {heading_right.position_m}, &right);
  EXPECT_EQ(right.u2_radps, -1.0);
  // Reversing into the obstacle (heading π, u1 < 0) is limited the same way; the tangent is the same line.
  ControlOutput reverse;
  reverse.u1_mps = -1.0;
  const Pose backwards{{0.85, 0.0}, kPi - 0.3};
  dut.apply(0, backwards, {backwards.position_m}, &reverse);
  EXPECT_GT(reverse.u1_mps, -1.0);
  EXPECT_LT(reverse.u1_mps, 0.0);
  EXPECT_EQ(reverse.u2_radps, -1.0);  // π − 0.3 is 1.27 rad from the tangent π/2, 1.87 from 3π/2: clockwise
  // A robot pair: the tangent is perpendicular to the pair's axis.
  const std::vector<Vector2d> at{{0.0, 0.0}, {0.3, 0.0}};
  ControlOutput pair;
  pair.u1_mps = 1.0;
  SafetyFilter(world(at, 0.1)).apply(0, {at[0], 0.1}, at, &pair);  // approach 0.1·cos 0.1 > 0.099 free
  EXPECT_TRUE(pair.safety_intervened);
  EXPECT_EQ(pair.u2_radps, 1.0);
  // Off: nothing changes.
  Scenario off = s;
  off.safety.enabled = false;
  ControlOutput raw;
  raw.u1_mps = 1.0;
  raw.u2_radps = -1.0;
  SafetyFilter(off).apply(0, heading_left, {heading_left.position_m}, &raw);
  EXPECT_EQ(raw.u1_mps, 1.0);
  EXPECT_EQ(raw.u2_radps, -1.0);
  EXPECT_FALSE(raw.safety_intervened);
}

// ---------------------------------------------------------------------------------------------------------
// With nobody inside a detection region the command is bit-for-bit the controller's. docs/safety.md: this
// holds when R − r ≥ 2(k·dt + margin) for robot pairs and R_k − r_k ≥ √λmax(P_k)·k·dt + margin for obstacles
// (true of every scenario shipped); random configurations satisfying it, random commands.

TEST(SafetyFilter, NoRobotInADetectionRegionLeavesTheCommandBitIdentical) {
  std::mt19937 rng(20140612);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = uniform_int(rng, 2, 12);
    const int k_obstacles = uniform_int(rng, 0, 6);
    Scenario s;
    s.simulation.dt_s = uniform(rng, 0.01, 0.2);
    s.safety.margin_m = uniform(rng, 1e-4, 1e-2);
    const double speed = uniform(rng, 0.1, 2.0);
    const double step = speed * s.simulation.dt_s;
    for (int i = 0; i < n; ++i) {
      RobotConfig robot;
      robot.name = std::to_string(i);
      robot.speed_gain_mps = speed;
      robot.avoidance_radius_m = uniform(rng, 0.05, 0.3);
      robot.detection_radius_m = robot.avoidance_radius_m + 2.0 * (step + s.safety.margin_m) + uniform(rng, 0.0, 0.5);
      s.robots.push_back(robot);
    }
    for (int k = 0; k < k_obstacles; ++k) {
      const Matrix2d P = testing::random_spd(rng);
      const double lmax = Eigen::SelfAdjointEigenSolver<Matrix2d>(P).eigenvalues().maxCoeff();
      ObstacleConfig o = obstacle({uniform(rng, 0.0, 20.0), uniform(rng, 0.0, 20.0)}, uniform(rng, 0.05, 0.3), P);
      o.detection_radius_m = o.avoidance_radius_m + std::sqrt(lmax) * step + s.safety.margin_m + uniform(rng, 0.0, 0.5);
      s.obstacles.push_back(o);
    }
    // Positions by rejection: outside every detection region (robot pairs: the larger R of the two).
    std::vector<Vector2d> positions;
    for (int i = 0; i < n; ++i) {
      for (int attempt = 0; attempt < 1000; ++attempt) {
        const Vector2d x(uniform(rng, 0.0, 20.0), uniform(rng, 0.0, 20.0));
        bool clear = true;
        for (int j = 0; j < i && clear; ++j) {
          const double R = std::max(s.robots[static_cast<size_t>(i)].detection_radius_m,
                                    s.robots[static_cast<size_t>(j)].detection_radius_m);
          clear = (x - positions[static_cast<size_t>(j)]).norm() >= R;
        }
        for (const ObstacleConfig& o : s.obstacles) {
          clear = clear && std::sqrt(weighted_norm_sq(x - o.position_m, o.weight_matrix)) >= o.detection_radius_m;
        }
        if (clear) {
          positions.push_back(x);
          break;
        }
      }
      if (positions.size() != static_cast<size_t>(i + 1)) break;
    }
    if (positions.size() != static_cast<size_t>(n)) continue;
    const SafetyFilter dut(s);
    for (int i = 0; i < n; ++i) {
      ControlOutput out;
      out.u1_mps = uniform(rng, 0.0, 1.0) < 0.5 ? -speed : speed;
      out.u2_radps = uniform(rng, -1.0, 1.0);
      const ControlOutput raw = out;
      dut.apply(i, {positions[static_cast<size_t>(i)], uniform(rng, 0.0, 2.0 * kPi)}, positions, &out);
      ASSERT_TRUE(same_bits(out.u1_mps, raw.u1_mps)) << "trial " << trial << " robot " << i;
      ASSERT_TRUE(same_bits(out.u2_radps, raw.u2_radps));
      ASSERT_FALSE(out.safety_intervened);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

// The paper's Section 4 run with the layer on is bit-identical to the raw run up to the first state in which a
// robot is inside a detection region (R = 0.6 for pairs and obstacles there; R − r = 0.5 ≥ 2(0.1 + 0.001)).
TEST(SafetyFilter, PaperRunIsRawUntilTheFirstDetectionRegion) {
  const std::string path = std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml";
  const SimulationRecord on = simulate(load_scenario_file(path), 500.0);
  const SimulationRecord off = simulate(load_scenario_file(path, {"safety.enabled=false"}), 500.0);
  const size_t n = 3;
  const size_t k_obstacles = 2;
  size_t first = static_cast<size_t>(off.samples);
  for (size_t k = 0; k < static_cast<size_t>(off.samples) && first == static_cast<size_t>(off.samples); ++k) {
    for (size_t p = 0; p < n * (n - 1) / 2; ++p) first = off.robot_distances[k * 3 + p] < 0.6 ? k : first;
    for (size_t q = 0; q < n * k_obstacles; ++q)
      first = off.obstacle_distances[k * n * k_obstacles + q] < 0.6 ? k : first;
  }
  ASSERT_GT(first, 0u);
  ASSERT_LT(first, static_cast<size_t>(off.samples)) << "the raw run never comes near anything";
  ASSERT_GE(on.samples, static_cast<int>(first) + 1);
  EXPECT_EQ(std::memcmp(on.poses.data(), off.poses.data(), (first + 1) * n * 3 * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(on.controls.data(), off.controls.data(), first * n * 2 * sizeof(double)), 0);
}

// ---------------------------------------------------------------------------------------------------------
// Property: random scenarios (2–12 robots, 0–6 elliptic obstacles, random headings, gains, radii, dt, P and
// objective subsets — many robots lack the avoidance objective and drive straight into things). With the
// layer on no run records an avoidance-region entry (the recorder checks every state and the closest approach
// along every straight Euler segment, SPEC §5); with it off the same scenarios do enter, so they test something.

struct RandomRuns {
  int scenarios = 0;
  int entries = 0;
  int runs_with_entries = 0;
  long long interventions = 0;
};

Scenario random_scenario(std::mt19937& rng) {
  Scenario s;
  s.name = "random";
  const double side = uniform(rng, 2.0, 6.0);
  s.domain.min_m = {0.0, 0.0};
  s.domain.max_m = {side, side};
  s.domain.grid.origin = {0.0, 0.0};
  s.domain.grid.nx = s.domain.grid.ny = 31;
  s.domain.grid.spacing = side / 30.0;
  s.domain.d_max_m = side * std::sqrt(2.0);
  s.domain.centroid_m = {side / 2.0, side / 2.0};
  s.simulation.dt_s = uniform(rng, 0.02, 0.2);
  s.simulation.stop_at_full_coverage = false;
  s.simulation.map_sharing = MapSharing::kComponent;
  s.controller.heading_error = uniform_int(rng, 0, 1) ? HeadingError::kWrap : HeadingError::kHalfTurn;
  s.safety.margin_m = uniform(rng, 1e-4, 5e-3);
  const int n = uniform_int(rng, 2, 12);
  const std::vector<Objective> all{Objective::kAvoidance, Objective::kProximity, Objective::kCoverage,
                                   Objective::kGlobalCoverage};
  for (int i = 0; i < n; ++i) {
    RobotConfig robot;
    robot.name = "robot" + std::to_string(i);
    robot.heading_rad = uniform(rng, 0.0, 2.0 * kPi);
    robot.objectives.clear();
    for (Objective o : all) {
      if (uniform(rng, 0.0, 1.0) < 0.5) robot.objectives.push_back(o);
    }
    if (robot.objectives.empty()) robot.objectives.push_back(all[static_cast<size_t>(uniform_int(rng, 1, 3))]);
    robot.indifference.clear();
    const size_t m = robot.objectives.size();
    for (size_t j = 0; j < m; ++j)
      robot.indifference.push_back(m == 1 ? 0.0 : uniform(rng, 0.001, 0.9 / static_cast<double>(m)));
    robot.copula_parameter = uniform(rng, 0.5, 3.0);
    robot.speed_gain_mps = uniform(rng, 0.2, 2.0);
    robot.turn_gain_radps = uniform(rng, 0.5, 3.0);
    robot.sensing_radius_m = uniform(rng, 0.3, 1.2);
    robot.avoidance_radius_m = uniform(rng, 0.05, 0.3);
    robot.detection_radius_m = robot.avoidance_radius_m + uniform(rng, 0.02, 0.6);  // may be < 2·k·dt wide
    robot.communication_radius_m = uniform(rng, 0.3, 3.0);  // small: proximity pulls robots together
    s.robots.push_back(robot);
  }
  const int k_obstacles = uniform_int(rng, 0, 6);
  for (int k = 0; k < k_obstacles; ++k) {
    ObstacleConfig o =
        obstacle({uniform(rng, 0.0, side), uniform(rng, 0.0, side)}, uniform(rng, 0.05, 0.4), testing::random_spd(rng));
    o.detection_radius_m = o.avoidance_radius_m + uniform(rng, 0.02, 0.6);
    s.obstacles.push_back(o);
  }
  // Start positions outside every avoidance region (as the loader requires), by rejection.
  for (int i = 0; i < n; ++i) {
    RobotConfig& robot = s.robots[static_cast<size_t>(i)];
    for (int attempt = 0; attempt < 10000; ++attempt) {
      robot.position_m = {uniform(rng, 0.0, side), uniform(rng, 0.0, side)};
      bool clear = true;
      for (int j = 0; j < i && clear; ++j) {
        const RobotConfig& other = s.robots[static_cast<size_t>(j)];
        clear = (robot.position_m - other.position_m).norm() >
                1.05 * std::max(robot.avoidance_radius_m, other.avoidance_radius_m);
      }
      for (const ObstacleConfig& o : s.obstacles) {
        clear = clear && std::sqrt(weighted_norm_sq(robot.position_m - o.position_m, o.weight_matrix)) >
                             1.05 * o.avoidance_radius_m;
      }
      if (clear) break;
    }
  }
  return s;
}

RandomRuns run_random(int count, unsigned seed, bool safety, double margin_override = -1.0) {
  std::mt19937 rng(seed);
  RandomRuns out;
  while (out.scenarios < count) {
    Scenario s = random_scenario(rng);
    s.safety.enabled = safety;
    if (margin_override >= 0.0) s.safety.margin_m = margin_override;
    SimulationRecord rec;
    try {
      rec = simulate(s, 200.0 * s.simulation.dt_s);  // 200 steps
    } catch (const InputError&) {
      continue;  // an unsolvable copula (16) for the drawn U: draw again
    }
    ++out.scenarios;
    out.entries += rec.collisions;
    out.runs_with_entries += rec.collisions > 0;
    out.interventions += rec.safety_interventions;
  }
  return out;
}

constexpr int kRandomScenarios = 150;
constexpr unsigned kSeed = 6;

TEST(SafetyProperty, NoAvoidanceRegionIsEnteredWithTheLayerOn) {
  const RandomRuns on = run_random(kRandomScenarios, kSeed, true);
  EXPECT_EQ(on.scenarios, kRandomScenarios);
  EXPECT_EQ(on.entries, 0) << "in " << on.runs_with_entries << " of " << on.scenarios << " random scenarios";
  EXPECT_GT(on.interventions, 0);
  RecordProperty("interventions", std::to_string(on.interventions));
}

TEST(SafetyProperty, TheSameScenariosEnterAvoidanceRegionsWithTheLayerOff) {
  const RandomRuns off = run_random(kRandomScenarios, kSeed, false);
  EXPECT_EQ(off.scenarios, kRandomScenarios);
  EXPECT_GT(off.runs_with_entries, kRandomScenarios / 10) << "the random scenarios must be dangerous";
  EXPECT_EQ(off.interventions, 0);
  RecordProperty("entries", std::to_string(off.entries));
  RecordProperty("runs_with_entries", std::to_string(off.runs_with_entries));
}

// The property test can fail: without the margin (the loader requires margin_m > 0; set here by hand) robots
// stop exactly on the boundary of the avoidance regions, and rounding puts some of them on or inside it.
TEST(SafetyProperty, WithoutTheMarginRobotsTouchTheRegions) {
  const RandomRuns unbuffered = run_random(kRandomScenarios, kSeed, true, 0.0);
  EXPECT_GT(unbuffered.entries, 0);
  RecordProperty("entries", std::to_string(unbuffered.entries));
  RecordProperty("runs_with_entries", std::to_string(unbuffered.runs_with_entries));
}

}  // namespace
}  // namespace copulacov
