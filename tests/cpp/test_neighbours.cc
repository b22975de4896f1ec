// The neighbour index and team moments behind the pairwise objectives (issue: per-step cost grows with nearby
// pairs, not robots²), each checked against brute force over every pair.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/neighbours.hpp"
#include "copulacov/objectives.hpp"
#include "copulacov/safety.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::uniform;
using testing::uniform_int;

std::vector<Vector2d> random_points(std::mt19937& rng, int n, double side) {
  std::vector<Vector2d> points;
  for (int j = 0; j < n; ++j) points.emplace_back(uniform(rng, -side, side), uniform(rng, -side, side));
  // A few exact duplicates and points exactly on a query boundary.
  if (n > 4) {
    points[1] = points[0];
    points[3] = points[2] + Vector2d(1.0, 0.0);
  }
  return points;
}

TEST(NeighbourIndex, WithinEqualsBruteForce) {
  std::mt19937 rng(101);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 0, 120);
    const double side = uniform(rng, 0.5, 60.0);
    const auto points = random_points(rng, n, side);
    const NeighbourIndex dut(points, uniform(rng, 0.2, 10.0));
    std::vector<int> got;
    for (int q = 0; q < 20; ++q) {
      const Vector2d center =
          q < 5 && n > 0 ? points[static_cast<size_t>(uniform_int(rng, 0, n - 1))]
                         : Vector2d(uniform(rng, -1.5 * side, 1.5 * side), uniform(rng, -1.5 * side, 1.5 * side));
      const double radius = q == 0 ? 1.0 : uniform(rng, 0.0, q % 4 == 0 ? 4.0 * side : 0.5 * side);
      dut.within(center, radius, got);
      std::vector<int> want;
      for (int j = 0; j < n; ++j) {
        if ((points[static_cast<size_t>(j)] - center).squaredNorm() <= radius * radius) want.push_back(j);
      }
      ASSERT_EQ(got, want) << "trial " << trial << " query " << q << " radius " << radius;
    }
  }
}

TEST(NeighbourIndex, ExtremeCoordinatesAndBucketsStayExact) {
  // Far-out, infinite and NaN positions (a fuzzed scenario can make them) and absurd bucket sizes: no
  // overflow, and the same answers as brute force.
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Vector2d> with_non_finite{{0.0, 0.0},  {1e300, 1.0},        {-1e300, -1e300}, {inf, 0.0},
                                              {2.0, -inf}, {std::nan(""), 1.0}, {1.0, 1.0},       {1e-300, 0.0}};
  // Finite but far apart, with a cluster: the buckets must widen without losing anyone.
  std::vector<Vector2d> finite{{0.0, 0.0}, {1e300, 1.0}, {-1e300, -1e300}, {1e-300, 0.0}, {1.0, 1.0}};
  for (int k = 0; k < 12; ++k) finite.emplace_back(0.1 * k, -0.05 * k);
  for (const auto& points : {with_non_finite, finite}) {
    for (double bucket : {1e-300, 1e-9, 1.0, 1e300, inf, std::nan("")}) {
      const NeighbourIndex dut(points, bucket);
      for (const Vector2d& center :
           {Vector2d(0.0, 0.0), Vector2d(1e300, 1.0), Vector2d(-inf, 0.0), Vector2d(0.5, -0.25)}) {
        for (double radius : {0.0, 1.5, 1e301, inf}) {
          std::vector<int> got;
          dut.within(center, radius, got);
          std::vector<int> want;
          for (int j = 0; j < static_cast<int>(points.size()); ++j) {
            if ((points[static_cast<size_t>(j)] - center).squaredNorm() <= radius * radius) want.push_back(j);
          }
          EXPECT_EQ(got, want) << "bucket " << bucket << " radius " << radius;
        }
      }
    }
  }
}

TEST(ProximityMoments, SumOverAllEqualsDirectSum) {
  std::mt19937 rng(102);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = uniform_int(rng, 1, 80);
    const double side = uniform(rng, 1.0, 150.0);
    const auto points = random_points(rng, n, side);
    const ProximityMoments dut(points);
    const Vector2d x(uniform(rng, -side, side), uniform(rng, -side, side));
    const double R_hat = uniform(rng, 0.5, 20.0);
    double want = 0.0;
    Vector2d want_gradient = Vector2d::Zero();
    for (const Vector2d& p : points) {
      const double m = (x - p).squaredNorm() - R_hat * R_hat;
      want += m * m;
      want_gradient += 4.0 * m * (x - p);
    }
    Vector2d gradient;
    const double got = dut.sum_over_all(x, R_hat, &gradient);
    EXPECT_NEAR(got, want, 1e-10 * want) << "trial " << trial;
    const double scale = 4.0 * n * std::pow(2.0 * side + R_hat, 3);  // size of the gradient's terms
    EXPECT_NEAR(gradient.x(), want_gradient.x(), 1e-12 * scale) << "trial " << trial;
    EXPECT_NEAR(gradient.y(), want_gradient.y(), 1e-12 * scale) << "trial " << trial;
  }
}

// A team of `n` robots with the paper's parameters scattered over a square, and point obstacles.
Scenario random_team(std::mt19937& rng, int n, double side, ProximitySum proximity) {
  Scenario s;
  s.domain.min_m = {0.0, 0.0};
  s.domain.max_m = {side, side};
  s.domain.grid.spacing = side / 40.0;
  s.domain.grid.nx = s.domain.grid.ny = 41;
  s.domain.d_max_m = side * std::sqrt(2.0);
  s.domain.centroid_m = {side / 2, side / 2};
  s.controller.proximity_sum = proximity;
  for (int i = 0; i < n; ++i) {
    RobotConfig r;
    r.name = "r" + std::to_string(i);
    r.position_m = {uniform(rng, 0.0, side), uniform(rng, 0.0, side)};
    r.heading_rad = uniform(rng, 0.0, 6.28);
    r.detection_radius_m = uniform(rng, 0.6, 3.0);
    r.avoidance_radius_m = 0.1;
    r.weight_matrix = testing::random_spd(rng);
    s.robots.push_back(r);
  }
  for (int k = 0; k < 5; ++k) {
    ObstacleConfig o;
    o.position_m = {uniform(rng, 0.0, side), uniform(rng, 0.0, side)};
    o.detection_radius_m = 2.0;
    o.weight_matrix = testing::random_spd(rng);
    s.obstacles.push_back(o);
  }
  return s;
}

std::vector<Vector2d> positions_of(const Scenario& s) {
  std::vector<Vector2d> p;
  for (const RobotConfig& r : s.robots) p.push_back(r.position_m);
  return p;
}

TEST(Controller, AvoidanceOverTheIndexIsBitForBitTheSumOverEveryRobot) {
  std::mt19937 rng(103);
  for (int trial = 0; trial < 30; ++trial) {
    const Scenario s = random_team(rng, uniform_int(rng, 2, 60), uniform(rng, 3.0, 30.0), ProximitySum::kDirect);
    const auto positions = positions_of(s);
    const CoverageMap map(s.domain.grid, s.domain.c_star);
    for (int i = 0; i < static_cast<int>(s.robots.size()); ++i) {
      const RobotConfig& r = s.robots[static_cast<size_t>(i)];
      const RobotController dut(r, s.domain, s.controller);
      const ControlOutput out =
          dut.compute(i, {r.position_m, r.heading_rad}, make_team_state(s, positions), s.obstacles, map);
      double want = 0.0;  // (18)–(22) over every other robot and obstacle, in index order
      for (int j = 0; j < static_cast<int>(positions.size()); ++j) {
        if (j != i) {
          want += avoidance_value(r.position_m, positions[static_cast<size_t>(j)], r.avoidance_radius_m,
                                  r.detection_radius_m, r.weight_matrix);
        }
      }
      for (const ObstacleConfig& o : s.obstacles) {
        want +=
            avoidance_value(r.position_m, o.position_m, o.avoidance_radius_m, o.detection_radius_m, o.weight_matrix);
      }
      EXPECT_EQ(out.values[static_cast<size_t>(Objective::kAvoidance)], want) << "trial " << trial << " robot " << i;
    }
  }
}

TEST(Controller, ProximityFromMomentsMatchesTheDirectSum) {
  std::mt19937 rng(104);
  for (int trial = 0; trial < 30; ++trial) {
    const auto seed = static_cast<unsigned>(rng());
    std::mt19937 a(seed), b(seed);
    const int n = uniform_int(rng, 2, 60);
    const double side = uniform(rng, 3.0, 60.0);
    const Scenario direct = random_team(a, n, side, ProximitySum::kDirect);
    const Scenario moments = random_team(b, n, side, ProximitySum::kMoments);
    const auto positions = positions_of(direct);
    const CoverageMap map(direct.domain.grid, direct.domain.c_star);
    for (int i = 0; i < n; ++i) {
      const RobotConfig& r = direct.robots[static_cast<size_t>(i)];
      const Pose pose{r.position_m, r.heading_rad};
      const ControlOutput want = RobotController(r, direct.domain, direct.controller)
                                     .compute(i, pose, make_team_state(direct, positions), direct.obstacles, map);
      const ControlOutput got = RobotController(r, moments.domain, moments.controller)
                                    .compute(i, pose, make_team_state(moments, positions), moments.obstacles, map);
      const double v = want.values[static_cast<size_t>(Objective::kProximity)];
      const double scale = n * std::pow(2.0 * side * side, 2);  // size of the moments' terms
      EXPECT_NEAR(got.values[static_cast<size_t>(Objective::kProximity)], v, 1e-12 * scale) << "trial " << trial;
      if (v == 0.0) {
        EXPECT_EQ(got.values[static_cast<size_t>(Objective::kProximity)], 0.0);
      }
    }
  }
}

TEST(SafetyFilter, IndexedPairsGiveTheSameStepAsEveryPair) {
  std::mt19937 rng(107);
  int limited = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Scenario s = random_team(rng, uniform_int(rng, 2, 80), uniform(rng, 1.0, 8.0), ProximitySum::kAuto);
    s.simulation.dt_s = uniform(rng, 0.05, 0.5);
    for (RobotConfig& r : s.robots) r.avoidance_radius_m = uniform(rng, 0.02, 0.15);
    const auto positions = positions_of(s);
    const SafetyFilter dut(s);
    const TeamState team = make_team_state(s, positions);
    for (int i = 0; i < static_cast<int>(positions.size()); ++i) {
      const Pose pose{positions[static_cast<size_t>(i)], uniform(rng, 0.0, 6.28)};
      const double u1 = uniform(rng, -1.0, 1.0);
      const SafeStep all = dut.safe_step(i, pose, u1, positions);
      const SafeStep indexed = dut.safe_step(i, pose, u1, positions, &team.index());
      EXPECT_EQ(indexed.scale, all.scale) << "trial " << trial << " robot " << i;
      EXPECT_EQ(indexed.limiting, all.limiting) << "trial " << trial << " robot " << i;
      EXPECT_EQ(indexed.by_obstacle, all.by_obstacle);
      limited += all.scale < 1.0 && !all.by_obstacle;
    }
  }
  EXPECT_GT(limited, 20);  // robot pairs do limit steps in these crowded teams
}

TEST(LinkGraph, EqualsTheAllPairsGraph) {
  std::mt19937 rng(105);
  for (int trial = 0; trial < 40; ++trial) {
    Scenario s = random_team(rng, uniform_int(rng, 1, 90), uniform(rng, 2.0, 80.0), ProximitySum::kAuto);
    for (RobotConfig& r : s.robots) r.communication_radius_m = uniform(rng, 1.0, 12.0);  // heterogeneous R̂
    const auto positions = positions_of(s);
    const int n = static_cast<int>(positions.size());
    std::vector<std::vector<int>> want(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const double range = link_radius(s.robots[static_cast<size_t>(i)], s.robots[static_cast<size_t>(j)]);
        if (i != j && (positions[static_cast<size_t>(i)] - positions[static_cast<size_t>(j)]).norm() <= range) {
          want[static_cast<size_t>(i)].push_back(j);
        }
      }
    }
    EXPECT_EQ(link_graph(s, positions), want) << "trial " << trial;
  }
}

TEST(TeamState, LinkListsAnswerTheProximityQueriesBitForBit) {
  // A team with one R̂ (the simulator hands its link lists to the controller's proximity queries): every
  // output is bit for bit the output from the index, for sums from moments and direct; a query of another
  // radius, or about another point, still goes to the index.
  std::mt19937 rng(109);
  for (int trial = 0; trial < 12; ++trial) {
    const int n = uniform_int(rng, 2, 70);
    Scenario s =
        random_team(rng, n, uniform(rng, 3.0, 40.0), trial % 2 ? ProximitySum::kMoments : ProximitySum::kDirect);
    const double radius = uniform(rng, 1.0, 10.0);
    for (RobotConfig& r : s.robots) r.communication_radius_m = radius;
    const auto positions = positions_of(s);
    const auto links = link_graph(s, positions);
    TeamState plain = make_team_state(s, positions);
    TeamState linked = make_team_state(s, positions);
    linked.set_links(&links, radius);
    const CoverageMap map(s.domain.grid, s.domain.c_star);
    std::vector<int> a, b;
    for (int i = 0; i < n; ++i) {
      const RobotController controller(s.robots[static_cast<size_t>(i)], s.domain, s.controller);
      const Pose pose{positions[static_cast<size_t>(i)], s.robots[static_cast<size_t>(i)].heading_rad};
      const ControlOutput want = controller.compute(i, pose, plain, s.obstacles, map);
      const ControlOutput got = controller.compute(i, pose, linked, s.obstacles, map);
      EXPECT_EQ(std::memcmp(&want.goal_gradient, &got.goal_gradient, sizeof want.goal_gradient), 0)
          << "trial " << trial;
      EXPECT_EQ(std::memcmp(want.values.data(), got.values.data(), sizeof(double) * want.values.size()), 0);
      EXPECT_EQ(want.u1_mps, got.u1_mps);
      EXPECT_EQ(want.u2_radps, got.u2_radps);
      plain.index().within(positions[static_cast<size_t>(i)], radius, a);
      linked.within(i, positions[static_cast<size_t>(i)], radius, b);
      EXPECT_EQ(a, b) << "trial " << trial << " robot " << i;
      const Vector2d elsewhere = positions[static_cast<size_t>(i)] + Vector2d(0.3, -0.2);
      plain.index().within(elsewhere, radius, a);
      linked.within(i, elsewhere, radius, b);
      EXPECT_EQ(a, b) << "trial " << trial << " robot " << i << ", another point";
      plain.index().within(positions[static_cast<size_t>(i)], 0.5 * radius, a);
      linked.within(i, positions[static_cast<size_t>(i)], 0.5 * radius, b);
      EXPECT_EQ(a, b) << "trial " << trial << " robot " << i << ", another radius";
    }
  }
}

TEST(RunRecorder, PrunedClosestApproachesEqualEveryPair) {
  // 40 robots in a 6 m square with the raw (paper) dynamics: many close passes and some entries.
  std::mt19937 rng(106);
  Scenario s = random_team(rng, 40, 6.0, ProximitySum::kAuto);
  for (RobotConfig& r : s.robots) {
    r.weight_matrix = Matrix2d::Identity();
    r.detection_radius_m = 0.6;
  }
  s.obstacles.clear();
  s.simulation.stop_at_full_coverage = false;
  const SimulationRecord rec = simulate(s, 20.0);
  const int n = rec.robots;
  double want_min = std::numeric_limits<double>::infinity();
  int entries = 0;
  std::vector<char> inside(static_cast<size_t>(n * n), 0);
  for (int t = 0; t + 1 < rec.samples; ++t) {
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        auto at = [&](int sample, int k) {
          const size_t o = (static_cast<size_t>(sample) * n + k) * 3;
          return Vector2d(rec.poses[o], rec.poses[o + 1]);
        };
        const Vector2d d0 = at(t, i) - at(t, j);
        const Vector2d delta = (at(t + 1, i) - at(t, i)) - (at(t + 1, j) - at(t, j));
        const double tau = delta.squaredNorm() > 0.0 ? std::clamp(-d0.dot(delta) / delta.squaredNorm(), 0.0, 1.0) : 0.0;
        const double d = (d0 + tau * delta).norm();
        want_min = std::min(want_min, d);
        const bool in = d <= 0.1;
        if (in && !inside[static_cast<size_t>(i * n + j)]) ++entries;
        inside[static_cast<size_t>(i * n + j)] = in;
      }
    }
  }
  EXPECT_GT(entries, 0);  // the scenario does exercise entries
  EXPECT_DOUBLE_EQ(rec.min_robot_distance_m, want_min);
  EXPECT_EQ(rec.collisions, entries);
}

TEST(RunRecorder, NearestRobotDistancesAndProximityShareWithoutPairDistances) {
  // A spread team (some robots with nobody within R̂, so the fallback over every robot runs) and heterogeneous
  // R̂: each robot's nearest distance and the proximity and connected shares against all pairs; turning pair
  // distances off changes nothing else.
  // With one R̂ for every robot the recorder reads the nearest robot off the link lists instead.
  for (bool one_radius : {false, true}) {
    std::mt19937 rng(107);
    Scenario s = random_team(rng, 30, 120.0, ProximitySum::kAuto);
    for (RobotConfig& r : s.robots) r.communication_radius_m = one_radius ? 5.0 : uniform(rng, 2.0, 6.0);
    s.robots[0].position_m = {1.0, 1.0};
    s.robots[1].position_m = {1.5, 1.0};  // one pair certainly within every R̂
    s.simulation.stop_at_full_coverage = false;
    const SimulationRecord rec = simulate(s, 5.0);
    const int n = rec.robots;
    ASSERT_EQ(rec.nearest_robot_distance.size(), static_cast<size_t>(rec.samples * n));
    int isolated = 0;
    for (int t = 0; t < rec.samples; ++t) {
      auto at = [&](int k) {
        const size_t o = (static_cast<size_t>(t) * n + k) * 3;
        return Vector2d(rec.poses[o], rec.poses[o + 1]);
      };
      bool all_within = true;
      for (int i = 0; i < n; ++i) {
        double want = std::numeric_limits<double>::infinity();
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          const double d = (at(i) - at(j)).norm();
          want = std::min(want, d);
          all_within =
              all_within && d <= link_radius(s.robots[static_cast<size_t>(i)], s.robots[static_cast<size_t>(j)]);
        }
        EXPECT_EQ(rec.nearest_robot_distance[static_cast<size_t>(t * n + i)], want) << "sample " << t << " robot " << i;
        double longest = 0.0;
        for (const RobotConfig& r : s.robots) longest = std::max(longest, r.communication_radius_m);
        isolated += want > longest;
      }
      EXPECT_EQ(rec.all_within_range[static_cast<size_t>(t)] != 0, all_within) << "sample " << t;
    }
    EXPECT_GT(isolated, 0);  // the fallback was exercised
    Scenario without = s;
    without.simulation.record_pair_distances = false;
    const SimulationRecord lean = simulate(without, 5.0);
    EXPECT_TRUE(lean.robot_distances.empty());
    EXPECT_EQ(rec.robot_distances.size(), static_cast<size_t>(rec.samples * n * (n - 1) / 2));
    EXPECT_EQ(lean.poses, rec.poses);
    EXPECT_EQ(lean.nearest_robot_distance, rec.nearest_robot_distance);
    EXPECT_EQ(lean.all_within_range, rec.all_within_range);
    EXPECT_EQ(lean.connected, rec.connected);
  }
}

}  // namespace
}  // namespace copulacov
