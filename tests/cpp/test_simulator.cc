// In-process simulator (SPEC §3 [R8], §5): the record of a short run of the paper's Section 4 scenario is
// self-consistent and deterministic; a head-on scenario without the avoidance objective records collisions.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::kPi;

const std::string kPaperScenario = std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml";

// Bitwise equality (NaN-safe) of two double arrays.
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

bool graph_connected(int n, const std::vector<bool>& linked) {  // linked: pairs (0,1), (0,2), …, (1,2), …
  std::vector<int> label(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) label[static_cast<size_t>(i)] = i;
  for (int pass = 0; pass < n; ++pass) {
    size_t p = 0;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j, ++p) {
        if (!linked[p]) continue;
        const int m = std::min(label[static_cast<size_t>(i)], label[static_cast<size_t>(j)]);
        label[static_cast<size_t>(i)] = label[static_cast<size_t>(j)] = m;
      }
    }
  }
  return std::all_of(label.begin(), label.end(), [](int l) { return l == 0; });
}

class PaperRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new Scenario(load_scenario_file(kPaperScenario));
    record_ = new SimulationRecord(simulate(*scenario_, 30.0));
  }
  static void TearDownTestSuite() {
    delete record_;
    delete scenario_;
  }
  static Scenario* scenario_;
  static SimulationRecord* record_;
};
Scenario* PaperRun::scenario_ = nullptr;
SimulationRecord* PaperRun::record_ = nullptr;

TEST_F(PaperRun, RecordShapesAndTimes) {
  const SimulationRecord& rec = *record_;
  const double dt = scenario_->simulation.dt_s;
  ASSERT_EQ(rec.robots, 3);
  ASSERT_EQ(rec.obstacles, 2);
  const size_t S = 301;  // samples at t = 0, dt, …, 30 s (full coverage takes far longer, SPEC §6)
  const size_t N = 3;
  const size_t K = 2;
  ASSERT_EQ(static_cast<size_t>(rec.samples), S);
  EXPECT_EQ(rec.steps, 300);
  EXPECT_NEAR(rec.simulated_s, 30.0, 1e-9);
  EXPECT_EQ(rec.t.size(), S);
  EXPECT_EQ(rec.poses.size(), S * N * 3);
  EXPECT_EQ(rec.controls.size(), S * N * 2);
  EXPECT_EQ(rec.values.size(), S * N * 4);
  EXPECT_EQ(rec.goal.size(), S * N);
  EXPECT_EQ(rec.nearest_uncovered.size(), S * N * 2);
  EXPECT_EQ(rec.coverage_error.size(), S * N);
  EXPECT_EQ(rec.covered_fraction.size(), S);
  EXPECT_EQ(rec.robot_distances.size(), S * N * (N - 1) / 2);
  EXPECT_EQ(rec.obstacle_distances.size(), S * N * K);
  EXPECT_EQ(rec.connected.size(), S);
  EXPECT_EQ(rec.all_within_range.size(), S);
  EXPECT_EQ(rec.final_maps.size(), N);
  for (size_t k = 0; k < S; ++k) EXPECT_NEAR(rec.t[k], static_cast<double>(k) * dt, 1e-12) << k;
  EXPECT_EQ(rec.collisions, static_cast<int>(rec.entries.size()));
  EXPECT_LT(rec.coverage_time_s, 0.0);
}

TEST_F(PaperRun, PosesFollowRecordedControls) {
  const SimulationRecord& rec = *record_;
  const double dt = scenario_->simulation.dt_s;
  const size_t N = 3;
  // The initial state is the scenario's.
  for (size_t i = 0; i < N; ++i) {
    EXPECT_EQ(rec.poses[i * 3 + 0], scenario_->robots[i].position_m.x());
    EXPECT_EQ(rec.poses[i * 3 + 1], scenario_->robots[i].position_m.y());
    EXPECT_NEAR(rec.poses[i * 3 + 2], 3.0 * kPi / 4.0, 1e-15);  // SPEC [R12]
  }
  int moving = 0;
  for (size_t k = 0; k + 1 < static_cast<size_t>(rec.samples); ++k) {
    for (size_t i = 0; i < N; ++i) {
      const double* p = &rec.poses[(k * N + i) * 3];
      const double* q = &rec.poses[((k + 1) * N + i) * 3];
      const double u1 = rec.controls[(k * N + i) * 2];
      const double u2 = rec.controls[(k * N + i) * 2 + 1];
      // (17), explicit Euler, heading wrapped to [0, 2π).
      EXPECT_NEAR(q[0], p[0] + u1 * dt * std::cos(p[2]), 1e-12) << "k=" << k << " robot " << i;
      EXPECT_NEAR(q[1], p[1] + u1 * dt * std::sin(p[2]), 1e-12) << "k=" << k << " robot " << i;
      double heading = std::fmod(p[2] + u2 * dt, 2.0 * kPi);
      if (heading < 0.0) heading += 2.0 * kPi;
      const double diff = std::remainder(q[2] - heading, 2.0 * kPi);
      EXPECT_NEAR(diff, 0.0, 1e-12) << "k=" << k << " robot " << i;
      moving += u1 != 0.0;
    }
  }
  EXPECT_GT(moving, 0);
  // Bang-bang inputs (SPEC §7): |u1| ∈ {0, k}, |u2| ∈ {0, k_θ}; headings in [0, 2π).
  for (size_t k = 0; k < static_cast<size_t>(rec.samples); ++k) {
    for (size_t i = 0; i < N; ++i) {
      const double u1 = std::abs(rec.controls[(k * N + i) * 2]);
      const double u2 = std::abs(rec.controls[(k * N + i) * 2 + 1]);
      EXPECT_TRUE(u1 == 0.0 || u1 == scenario_->robots[i].speed_gain_mps) << u1;
      EXPECT_TRUE(u2 == 0.0 || u2 == scenario_->robots[i].turn_gain_radps) << u2;
      const double heading = rec.poses[(k * N + i) * 3 + 2];
      EXPECT_GE(heading, 0.0);
      EXPECT_LT(heading, 2.0 * kPi);
    }
  }
}

TEST_F(PaperRun, MetricsAreConsistentWithTheRecord) {
  const SimulationRecord& rec = *record_;
  const size_t S = static_cast<size_t>(rec.samples);
  const size_t N = 3;
  const size_t K = 2;
  const GridGeometry& grid = scenario_->domain.grid;
  EXPECT_EQ(rec.covered_fraction[0], 0.0);
  for (size_t k = 1; k < S; ++k) EXPECT_GE(rec.covered_fraction[k], rec.covered_fraction[k - 1]) << k;
  EXPECT_GT(rec.covered_fraction.back(), 0.0);
  // Final covered fraction from the final union map.
  int covered = 0;
  for (int c = 0; c < grid.cells(); ++c) covered += rec.final_union.data()[c] >= scenario_->domain.c_star;
  EXPECT_NEAR(rec.covered_fraction_final, static_cast<double>(covered) / grid.cells(), 1e-12);
  EXPECT_EQ(rec.covered_fraction_final, rec.covered_fraction.back());
  // [R8]: coverage is added with the positions at the start of each step, so the union is the sum of
  // dt·S (27) at the recorded poses of samples 0 … S−2.
  GridValues union_ref = GridValues::Zero(grid.nx, grid.ny);
  for (size_t k = 0; k + 1 < S; ++k) {
    for (size_t i = 0; i < N; ++i) {
      const RobotConfig& r = scenario_->robots[i];
      add_sensing(grid, union_ref, {rec.poses[(k * N + i) * 3], rec.poses[(k * N + i) * 3 + 1]}, r.sensing_peak,
                  r.sensing_radius_m, scenario_->simulation.dt_s);
    }
  }
  EXPECT_LT((union_ref - rec.final_union).cwiseAbs().maxCoeff(), 1e-9);
  // Every robot's view is part of the union: Q_i ≤ Σ_k own_k.
  for (const GridValues& q : rec.final_maps) {
    EXPECT_LE((q - rec.final_union).maxCoeff(), 1e-12);
    EXPECT_GT(q.maxCoeff(), 0.0);
  }
  size_t within = 0;
  size_t connected = 0;
  double least = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < S; ++k) {
    std::vector<bool> linked;
    bool all = true;
    size_t p = 0;
    for (size_t i = 0; i < N; ++i) {
      const Vector2d xi(rec.poses[(k * N + i) * 3], rec.poses[(k * N + i) * 3 + 1]);
      for (size_t j = i + 1; j < N; ++j, ++p) {
        const Vector2d xj(rec.poses[(k * N + j) * 3], rec.poses[(k * N + j) * 3 + 1]);
        const double d = (xi - xj).norm();
        EXPECT_NEAR(rec.robot_distances[k * 3 + p], d, 1e-12);
        least = std::min(least, d);
        const double range = link_radius(scenario_->robots[i], scenario_->robots[j]);
        linked.push_back(d <= range);
        all = all && d <= range;
      }
      for (size_t o = 0; o < K; ++o) {
        const ObstacleConfig& obstacle = scenario_->obstacles[o];
        const Vector2d z = xi - obstacle.position_m;
        EXPECT_NEAR(rec.obstacle_distances[(k * N + i) * K + o], std::sqrt(z.dot(obstacle.weight_matrix * z)), 1e-12);
      }
      // Objective values (all four used), goal ρ ≥ 0 and the normalised error in [0, 1], non-increasing.
      for (int v = 0; v < 4; ++v) EXPECT_FALSE(std::isnan(rec.values[(k * N + i) * 4 + static_cast<size_t>(v)]));
      EXPECT_GE(rec.goal[k * N + i], 0.0);
      const double e = rec.coverage_error[k * N + i];
      EXPECT_GE(e, 0.0);
      EXPECT_LE(e, 1.0);
      if (k > 0) {
        EXPECT_LE(e, rec.coverage_error[(k - 1) * N + i]) << "own maps only grow";
      }
    }
    EXPECT_EQ(rec.all_within_range[k] != 0, all) << k;
    EXPECT_EQ(rec.connected[k] != 0, graph_connected(3, linked)) << k;
    within += all;
    connected += rec.connected[k] != 0;
  }
  EXPECT_EQ(rec.coverage_error[0], 1.0);
  EXPECT_NEAR(rec.proximity_fraction, static_cast<double>(within) / static_cast<double>(S), 1e-12);
  EXPECT_NEAR(rec.connected_fraction, static_cast<double>(connected) / static_cast<double>(S), 1e-12);
  // The minimum along segments is at most the minimum over samples.
  EXPECT_LE(rec.min_robot_distance_m, least + 1e-12);
}

TEST_F(PaperRun, RunsAreDeterministic) {
  const SimulationRecord again = simulate(*scenario_, 30.0);
  const SimulationRecord& rec = *record_;
  EXPECT_TRUE(same_bits(again.t, rec.t));
  EXPECT_TRUE(same_bits(again.poses, rec.poses));
  EXPECT_TRUE(same_bits(again.controls, rec.controls));
  EXPECT_TRUE(same_bits(again.values, rec.values));
  EXPECT_TRUE(same_bits(again.goal, rec.goal));
  EXPECT_TRUE(same_bits(again.nearest_uncovered, rec.nearest_uncovered));
  EXPECT_TRUE(same_bits(again.coverage_error, rec.coverage_error));
  EXPECT_TRUE(same_bits(again.covered_fraction, rec.covered_fraction));
  EXPECT_TRUE(same_bits(again.robot_distances, rec.robot_distances));
  EXPECT_TRUE(same_bits(again.obstacle_distances, rec.obstacle_distances));
  EXPECT_EQ(again.connected, rec.connected);
  EXPECT_EQ(again.collisions, rec.collisions);
  for (size_t i = 0; i < rec.final_maps.size(); ++i) EXPECT_EQ(again.final_maps[i], rec.final_maps[i]);
  EXPECT_EQ(again.final_union, rec.final_union);
  // Stepwise use gives the same trajectory.
  Simulator dut(*scenario_);
  for (int k = 0; k < 100; ++k) dut.step();
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(dut.poses()[i].position_m.x(), rec.poses[(100 * 3 + i) * 3]);
    EXPECT_EQ(dut.poses()[i].position_m.y(), rec.poses[(100 * 3 + i) * 3 + 1]);
    EXPECT_EQ(dut.poses()[i].heading_rad, rec.poses[(100 * 3 + i) * 3 + 2]);
  }
  EXPECT_NEAR(dut.time_s(), 10.0, 1e-12);
}

// Two robots driven head-on by proximity alone (no avoidance objective), robot 0 through an obstacle; the
// safety layer is off: the paper's raw dynamics (test_safety.cc runs the same with it on).
// half_turn keeps them on the x axis (E ≡ 0 mod π), so the kinematics are exact: at 1 m/s each, dt = 0.1 s,
// robot 0 passes the obstacle at x = 2.55 during the step starting at t = 0.4 s (2.4 → 2.5 m, P-distance
// 0.05 ≤ r) and the robots meet during the step starting at t = 0.9 s (gap 0.2 → 0), then stop (gap < R̂).
const char* kHeadOn = R"(
name = "head_on"
[safety]
enabled = false
[simulation]
dt_s = 0.1
t_max_s = 3.0
stop_at_full_coverage = false
map_sharing = "none"
[controller]
heading_error = "half_turn"
progress = "paper"
[domain]
min_m = [0.0, 0.0]
max_m = [6.0, 10.0]
grid_points = [61, 101]
[robot_defaults]
objectives = ["proximity"]
indifference = [0.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 0.05
[[robots]]
position_m = [2.0, 5.0]
heading_rad = 0.0
[[robots]]
position_m = [4.0, 5.0]
heading_rad = 3.141592653589793
[[obstacles]]
position_m = [2.55, 5.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
weight_matrix = [[1.0, 0.0], [0.0, 0.5]]
)";

TEST(Simulator, HeadOnRobotsWithoutAvoidanceRecordCollisions) {
  const Scenario scenario = parse_scenario(kHeadOn, "head_on.toml");
  const SimulationRecord rec = simulate(scenario, 3.0);
  ASSERT_EQ(rec.samples, 31);
  EXPECT_EQ(rec.collisions, 2);
  ASSERT_EQ(rec.entries.size(), 2u);
  const AvoidanceEntry& obstacle = rec.entries[0];
  EXPECT_TRUE(obstacle.is_obstacle);
  EXPECT_EQ(obstacle.robot, 0);
  EXPECT_EQ(obstacle.other, 0);
  EXPECT_NEAR(obstacle.time_s, 0.4, 1e-9);
  EXPECT_NEAR(obstacle.distance_m, 0.05, 1e-9);
  const AvoidanceEntry& robots = rec.entries[1];
  EXPECT_FALSE(robots.is_obstacle);
  EXPECT_EQ(robots.robot, 0);
  EXPECT_EQ(robots.other, 1);
  EXPECT_NEAR(robots.time_s, 0.9, 1e-9);
  EXPECT_LE(robots.distance_m, scenario.robots[0].avoidance_radius_m);
  EXPECT_LE(rec.min_robot_distance_m, scenario.robots[0].avoidance_radius_m);
  EXPECT_NEAR(rec.min_robot_distance_m, 0.0, 1e-9);
  EXPECT_NEAR(rec.min_obstacle_distance_m, 0.0, 1e-9);
  // The avoidance objective is absent: its value is NaN in the record, never a silent 0.
  for (int k = 0; k < rec.samples; ++k) {
    for (int i = 0; i < 2; ++i) {
      EXPECT_TRUE(std::isnan(rec.values[static_cast<size_t>((k * 2 + i) * 4)]));
    }
  }
  // They stop once within R̂: the last poses are at x ≈ 3.
  const size_t last = static_cast<size_t>(rec.samples - 1) * 2 * 3;
  EXPECT_NEAR(rec.poses[last], 3.0, 1e-9);
  EXPECT_NEAR(rec.poses[last + 3], 3.0, 1e-9);
  EXPECT_EQ(rec.poses[last + 1], 5.0);
  EXPECT_EQ(rec.safety_interventions, 0);
}

// Robots on crossing loops through obstacles of assorted weight matrices (one with no usable eigenvalue bound)
// and through each other: the recorder's entries and least distances against every pair at every step, for a
// team that uses the neighbour index (20 robots) and one that compares every pair (12).
TEST(RunRecorder, AvoidanceEntriesAndLeastDistancesMatchEveryPairAtEveryStep) {
  std::string toml = R"(
name = "loops"
[simulation]
dt_s = 0.1
[domain]
min_m = [0.0, 0.0]
max_m = [10.0, 10.0]
grid_points = [11, 11]
[robot_defaults]
objectives = ["avoidance"]
indifference = [0.0]
avoidance_radius_m = 0.15
detection_radius_m = 0.6
communication_radius_m = 8.0
)";
  const double weights[5][3] = {
      {1.0, 0.0, 0.5}, {0.3, 0.1, 2.0}, {2.0, 0.0, 2.0}, {1.0, 0.45, 0.25}, {0.2, -0.05, 0.6}};
  for (int k = 0; k < 5; ++k) {
    toml += "[[obstacles]]\nposition_m = [" + std::to_string(2.0 + 1.5 * k) + ", " + std::to_string(3.0 + 0.8 * k) +
            "]\navoidance_radius_m = 0.2\ndetection_radius_m = 0.7\nweight_matrix = [[" +
            std::to_string(weights[k][0]) + ", " + std::to_string(weights[k][1]) + "], [" +
            std::to_string(weights[k][1]) + ", " + std::to_string(weights[k][2]) + "]]\n";
  }
  for (int robots : {20, 12}) {
    // Each robot runs an ellipse around the middle; neighbours share centres, so they cross one another.
    const int samples = 260;
    std::vector<std::vector<Pose>> poses(samples, std::vector<Pose>(static_cast<size_t>(robots)));
    for (int s = 0; s < samples; ++s) {
      for (int i = 0; i < robots; ++i) {
        Pose& pose = poses[static_cast<size_t>(s)][static_cast<size_t>(i)];
        if (i == 0) {
          // Robot 0 crosses obstacle 0's region within one long step, makes a short step far from it, and
          // crosses back: every crossing is a new entry.
          const Vector2d cycle[4] = {{2.0, 0.3}, {2.0, 5.0}, {2.0, 5.7}, {2.0, 1.0}};
          pose = {cycle[s % 4], 0.0};
          continue;
        }
        const double phase = 0.05 * s * (1.0 + 0.07 * i) + 0.9 * i + 0.1;  // nobody starts inside a region
        const Vector2d centre(4.0 + 0.3 * (i % 4), 5.0 + 0.25 * (i % 3));
        pose = {centre + Vector2d((2.0 + 0.2 * i) * std::cos(phase), (1.0 + 0.15 * i) * std::sin(phase)), 0.0};
      }
    }
    std::string team = toml;
    for (const Pose& p : poses[0]) {
      team += "[[robots]]\nposition_m = [" + std::to_string(p.position_m.x()) + ", " +
              std::to_string(p.position_m.y()) + "]\nheading_rad = 0.0\n";
    }
    const Scenario scenario = parse_scenario(team, "loops.toml");
    const std::vector<std::vector<ControlOutput>> outputs(samples,
                                                          std::vector<ControlOutput>(static_cast<size_t>(robots)));
    const SimulationRecord rec = evaluate_run(scenario, poses, outputs);
    // Every pair at every step: the least P-weighted distance along the straight move (P = I between robots).
    auto closest = [](const Vector2d& d0, const Vector2d& delta, const Matrix2d& P) {
      const double a = delta.dot(P * delta);
      const double t = a > 0.0 ? std::clamp(-d0.dot(P * delta) / a, 0.0, 1.0) : 0.0;
      const Vector2d d = d0 + t * delta;
      return std::sqrt(std::max(0.0, d.dot(P * d)));
    };
    std::vector<AvoidanceEntry> want;
    std::vector<char> inside(static_cast<size_t>(robots * (robots + 5)), 0);
    double least_robot = std::numeric_limits<double>::infinity();
    double least_obstacle = std::numeric_limits<double>::infinity();
    for (int s = -1; s + 1 < samples; ++s) {  // s = −1: the initial state, not moving
      const std::vector<Pose>& a = poses[static_cast<size_t>(std::max(s, 0))];
      const std::vector<Pose>& b = poses[static_cast<size_t>(s < 0 ? 0 : s + 1)];
      for (int i = 0; i < robots; ++i) {
        const Vector2d move = b[static_cast<size_t>(i)].position_m - a[static_cast<size_t>(i)].position_m;
        auto mark = [&](int other, bool obstacle, double d, double r) {
          char& flag = inside[static_cast<size_t>(i * (robots + 5) + (obstacle ? robots + other : other))];
          if (d <= r && !flag) want.push_back({0.1 * std::max(s, 0), i, other, obstacle, d});
          flag = d <= r;
        };
        for (int j = i + 1; j < robots; ++j) {
          const Vector2d move_j = b[static_cast<size_t>(j)].position_m - a[static_cast<size_t>(j)].position_m;
          const double d = closest(a[static_cast<size_t>(i)].position_m - a[static_cast<size_t>(j)].position_m,
                                   move - move_j, Matrix2d::Identity());
          least_robot = std::min(least_robot, d);
          mark(j, false, d, 0.15);
        }
        for (int k = 0; k < 5; ++k) {
          const ObstacleConfig& o = scenario.obstacles[static_cast<size_t>(k)];
          const double d = closest(a[static_cast<size_t>(i)].position_m - o.position_m, move, o.weight_matrix);
          least_obstacle = std::min(least_obstacle, d);
          mark(k, true, d, 0.2);
        }
      }
    }
    int obstacle_entries = 0;
    for (const AvoidanceEntry& e : want) obstacle_entries += e.is_obstacle;
    ASSERT_GT(obstacle_entries, 10) << robots << " robots: the loops must pass through obstacle regions";
    ASSERT_EQ(rec.entries.size(), want.size()) << robots << " robots";
    for (size_t e = 0; e < want.size(); ++e) {
      EXPECT_NEAR(rec.entries[e].time_s, want[e].time_s, 1e-12) << robots << " robots, entry " << e;
      EXPECT_EQ(rec.entries[e].robot, want[e].robot) << robots << " robots, entry " << e;
      EXPECT_EQ(rec.entries[e].other, want[e].other) << robots << " robots, entry " << e;
      EXPECT_EQ(rec.entries[e].is_obstacle, want[e].is_obstacle) << robots << " robots, entry " << e;
      EXPECT_NEAR(rec.entries[e].distance_m, want[e].distance_m, 1e-12) << robots << " robots, entry " << e;
    }
    EXPECT_NEAR(rec.min_robot_distance_m, least_robot, 1e-12) << robots << " robots";
    EXPECT_NEAR(rec.min_obstacle_distance_m, least_obstacle, 1e-12) << robots << " robots";
  }
}

// The same with the safety layer on (docs/safety.md, margin 1 mm): both robots stop r + margin = 0.101 short of
// the obstacle between them (P weighs x by 1), robot 0 at x = 2.449 and robot 1 at x = 2.651.
TEST(Simulator, HeadOnRobotsWithTheSafetyLayerStopShortOfEveryAvoidanceRegion) {
  const Scenario scenario = parse_scenario(kHeadOn, "head_on.toml", {"safety.enabled=true"});
  ASSERT_EQ(scenario.safety.margin_m, 1e-3);
  const SimulationRecord rec = simulate(scenario, 3.0);
  EXPECT_EQ(rec.collisions, 0);
  EXPECT_GT(rec.safety_interventions, 0);
  EXPECT_GE(rec.min_obstacle_distance_m, 0.101 - 1e-12);
  const size_t last = static_cast<size_t>(rec.samples - 1) * 2 * 3;
  EXPECT_NEAR(rec.poses[last], 2.449, 1e-12);
  EXPECT_NEAR(rec.poses[last + 3], 2.651, 1e-12);
  // Without the obstacle the robots meet head on, both moving at once: 0.1 m steps while each half of the free
  // gap, (d − 0.1)/2 − 0.001, is at least 0.1 (d = 2.0, 1.8, …, 0.4, 0.2), then 0.049 m each: d = 0.102 = r + 2·margin.
  const SimulationRecord pair = simulate(
      parse_scenario(kHeadOn, "head_on.toml", {"safety.enabled=true", "obstacles[0].position_m=[2.55, 9.0]"}), 3.0);
  EXPECT_EQ(pair.collisions, 0);
  EXPECT_NEAR(pair.poses[last], 2.949, 1e-12);
  EXPECT_NEAR(pair.poses[last + 3], 3.051, 1e-12);
  EXPECT_GE(pair.min_robot_distance_m, 0.102 - 1e-12);
  // Only u1 is shortened, never lengthened or reversed, and the flag marks exactly the shortened commands.
  for (int k = 0; k < rec.samples; ++k) {
    for (int i = 0; i < 2; ++i) {
      const double u1 = rec.controls[static_cast<size_t>((k * 2 + i) * 2)];
      EXPECT_LE(std::abs(u1), 1.0);
      if (rec.safety_intervened[static_cast<size_t>(k * 2 + i)] == 0) {
        EXPECT_TRUE(u1 == 0.0 || std::abs(u1) == 1.0);
      }
    }
  }
}

}  // namespace
}  // namespace copulacov
