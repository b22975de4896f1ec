// The reference layer (copulacov/reference.hpp) against the paper, and the fast kernels against the reference
// layer: the maps of the in-process simulator (TeamMaps: disk rows, copy-on-write tiles, fixed-point increments,
// uncovered-cell bits) and of a robot node (RobotMaps), their coverage error (29), coverage direction (35) and
// nearest-uncovered searches (Algorithm 1), on random grids, teams and paths.
//
// The reference states (28) in doubles; the kernels round every increment dt·S to a multiple of the quantum
// q < 2⁻³⁹·C* and saturate at the cap (the least multiple of q not below C*), which changes nothing the controller
// sees, since only max{0, C* − Q} enters (29), (35) and Algorithm 1. So the maps are compared through that
// deficit, within the stated rounding: half a quantum per increment added, plus the reference's own sums.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/objectives.hpp"
#include "copulacov/reference.hpp"
#include "search_references.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::expect_same;
using testing::make_grid;
using testing::uniform;
using testing::uniform_int;

TEST(ReferenceLayer, SensingAndErrorAtPointsThePaperGives) {
  // The paper's grid (101 × 101 points, h = 0.1): e(0) = 102.01 for C* = 1 (SPEC §2).
  const GridGeometry g = make_grid({0.0, 0.0}, 0.1, 101, 101);
  GridValues q = GridValues::Zero(101, 101);
  EXPECT_NEAR(reference::coverage_error(g, q, 1.0), 102.01, 1e-9);
  // (27) with M = 1, R̃ = 1 about grid point (50, 50), for dt = 0.1.
  reference::add_sensing(g, q, {5.0, 5.0}, 1.0, 1.0, 0.1);
  EXPECT_NEAR(q(50, 50), 0.1, 1e-15);           // S(0) = M
  EXPECT_NEAR(q(55, 50), 0.1 * 0.5625, 1e-15);  // p = 0.25: (1 − 0.25)²
  EXPECT_NEAR(q(53, 54), 0.1 * 0.5625, 1e-15);  // p = 0.09 + 0.16
  EXPECT_NEAR(q(56, 58), 0.0, 1e-15);           // on the rim
  EXPECT_EQ(q(60, 50), 0.0);                    // outside
  // A robot on a covered half-plane's edge is drawn towards the uncovered half (S′ ≤ 0 in (35)).
  GridValues half = GridValues::Zero(101, 101);
  half.topRows(50).setConstant(1.0);  // i < 50, x < 5 covered
  const Vector2d a = reference::coverage_direction(g, half, 1.0, {4.97, 5.0}, 1.0, 1.0);
  EXPECT_GT(a.x(), 0.0);
  EXPECT_LT(std::abs(a.y()), 1e-9 * a.x());
}

// Σ_p̃ |2 h′(C* − Q)·S′(p)|·‖x − p̃‖·h²: the size of (35)'s terms, against which the rounding of their sum is stated.
double direction_magnitude(const GridGeometry& g, const GridValues& q, double c_star, const Vector2d& x, double M,
                           double radius) {
  double sum = 0.0;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i)
      sum += std::abs(2.0 * coverage_penalty_derivative(c_star - q(i, j)) *
                      sensing_derivative((x - g.point(i, j)).squaredNorm(), M, radius)) *
             (x - g.point(i, j)).norm() * g.cell_area();
  return sum;
}

TEST(ReferenceLayer, CoverageDirectionIsTheGradientOfTheErrorDecreaseRate) {
  // d/dt e = −Σ h′(C* − Q)·S(‖x − p̃‖²)·h² for a robot at x, so a_i = −∇_x of it (SPEC [R6]): checked by central
  // differences, independently of how (35) is written; and the fast kernel on plain values against it.
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const GridGeometry g = make_grid({0.0, 0.0}, uniform(rng, 0.05, 0.15), 30, 30);
    const double c_star = uniform(rng, 0.5, 2.0);
    const double M = uniform(rng, 0.5, 2.0);
    const double radius = uniform(rng, 0.4, 1.2);
    GridValues q(g.nx, g.ny);
    for (int c = 0; c < g.cells(); ++c) q.data()[c] = uniform(rng, 0.0, 1.5 * c_star);
    const Vector2d x(uniform(rng, 0.3, 2.0), uniform(rng, 0.3, 2.0));
    auto decrease_rate = [&](const Vector2d& p) {
      double sum = 0.0;
      for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i)
          sum += coverage_penalty_derivative(c_star - q(i, j)) * sensing((g.point(i, j) - p).squaredNorm(), M, radius) *
                 g.cell_area();
      return sum;
    };
    const Vector2d fd = testing::central_gradient(decrease_rate, x, 1e-6);
    const Vector2d a = reference::coverage_direction(g, q, c_star, x, M, radius);
    EXPECT_NEAR((a - fd).norm(), 0.0, 1e-6 * (1.0 + fd.norm())) << "trial " << trial;
    // The fast kernel on plain values (the disk's uncovered cells only) sums the same terms in its own way.
    EXPECT_NEAR((coverage_direction(g, q, c_star, x, M, radius) - a).norm(), 0.0,
                1e-13 * direction_magnitude(g, q, c_star, x, M, radius))
        << "trial " << trial;
  }
}

struct Team {
  GridGeometry grid;
  double c_star;
  std::vector<SensorModel> sensors;
  double dt;
};

Team random_team(std::mt19937& rng) {
  Team t;
  // Sides from a part of one 32 × 32 tile to several tiles; disks up to many cells across.
  t.grid = make_grid({uniform(rng, -3, 3), uniform(rng, -3, 3)}, uniform(rng, 0.04, 0.2), uniform_int(rng, 5, 90),
                     uniform_int(rng, 5, 90));
  t.c_star = uniform(rng, 0.3, 3.0);
  const int robots = uniform_int(rng, 1, 4);
  for (int k = 0; k < robots; ++k) t.sensors.push_back({uniform(rng, 0.3, 3.0), uniform(rng, 0.1, 1.5)});
  t.dt = uniform(rng, 0.02, 0.5);
  return t;
}

// A position near the grid, sometimes beyond its edges.
Vector2d random_position(std::mt19937& rng, const GridGeometry& g) {
  const double margin = 5.0 * g.spacing;
  return g.origin + Vector2d(uniform(rng, -margin, (g.nx - 1) * g.spacing + margin),
                             uniform(rng, -margin, (g.ny - 1) * g.spacing + margin));
}

TEST(ReferenceLayer, SimulatorMapsMatchTheReferenceCoverage) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 60; ++trial) {
    const Team team = random_team(rng);
    const GridGeometry& g = team.grid;
    const int n = static_cast<int>(team.sensors.size());
    TeamMaps maps(g, team.c_star, team.sensors);
    GridValues q = GridValues::Zero(g.nx, g.ny);  // the reference: (28) in doubles, every robot into one map
    std::vector<std::vector<int>> everybody(1);
    for (int k = 0; k < n; ++k) everybody[0].push_back(k);
    const int steps = uniform_int(rng, 1, 40);
    std::vector<Vector2d> positions(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) positions[static_cast<size_t>(k)] = random_position(rng, g);
    for (int s = 0; s < steps; ++s) {
      maps.sense(positions, team.dt);
      maps.share(everybody);  // one group: every view holds every robot's sensing
      for (int k = 0; k < n; ++k) {
        const SensorModel& sensor = team.sensors[static_cast<size_t>(k)];
        reference::add_sensing(g, q, positions[static_cast<size_t>(k)], sensor.peak, sensor.radius_m, team.dt);
        // Short moves, so disks overlap from step to step, and a jump now and then.
        Vector2d& x = positions[static_cast<size_t>(k)];
        x = uniform_int(rng, 0, 9) == 0 ? random_position(rng, g)
                                        : Vector2d(x + Vector2d(uniform(rng, -1, 1), uniform(rng, -1, 1)) * g.spacing);
      }
    }
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " grid " << g.nx << "x" << g.ny << " robots " << n
                                      << " steps " << steps);
    const CoverageMap& map = maps.robot_map(0);
    const double quantum = maps.arithmetic().quantum();
    ASSERT_LT(quantum, std::ldexp(team.c_star, -39));  // the power of two just above C*·2⁻⁴⁰
    // Deficits max{0, C* − Q}: half a quantum per increment, and the reference's sum of up to `steps`·n terms.
    const double tolerance = steps * n * (0.5 * quantum + 4.0 * std::numeric_limits<double>::epsilon() * team.c_star);
    const GridValues fast = map.values();
    const GridValues union_fast = maps.union_values();
    int uncovered = 0;
    for (int c = 0; c < g.cells(); ++c) {
      const double want = std::max(0.0, team.c_star - q.data()[c]);
      ASSERT_NEAR(std::max(0.0, team.c_star - fast.data()[c]), want, tolerance) << "cell " << c;
      // The union sums the same increments unsaturated, each at most the cap (a single dt·S above C* is cut there).
      ASSERT_NEAR(std::max(0.0, team.c_star - union_fast.data()[c]), want, tolerance) << "union, cell " << c;
      uncovered += fast.data()[c] < team.c_star;
    }
    EXPECT_EQ(map.uncovered_cells(), uncovered);
    // (29): |Δh| ≤ 3C*²·|Δ deficit| per cell, plus the map's fixed-point penalties (2⁻⁶² of C*³ per cell).
    const double error_tolerance =
        g.cells() * g.cell_area() *
        (3.0 * team.c_star * team.c_star * tolerance + std::ldexp(1.0, -60) * std::pow(team.c_star, 3));
    EXPECT_NEAR(map.error(), reference::coverage_error(g, q, team.c_star),
                error_tolerance + 1e-12 * reference::coverage_error(g, q, team.c_star));
    // (35) and Algorithm 1 on the map's own values: the kernels' sums in their order, the searches exactly.
    for (int s = 0; s < 5; ++s) {
      const Vector2d x = random_position(rng, g);
      const SensorModel& sensor = team.sensors[static_cast<size_t>(s % n)];
      const Vector2d want = reference::coverage_direction(g, fast, team.c_star, x, sensor.peak, sensor.radius_m);
      const double size = direction_magnitude(g, fast, team.c_star, x, sensor.peak, sensor.radius_m);
      EXPECT_NEAR((coverage_direction(map, x, sensor.peak, sensor.radius_m) - want).norm(), 0.0, 1e-13 * size)
          << "direction at " << x.transpose();
      GridGeometry::Disk disk;
      g.make_disk(x, sensor.radius_m, disk);
      EXPECT_NEAR((coverage_direction(map, x, sensor.peak, sensor.radius_m, &disk) - want).norm(), 0.0, 1e-13 * size)
          << "direction with a kept disk at " << x.transpose();
      const Vector2d centroid = g.origin + 0.5 * g.spacing * Vector2d(g.nx - 1, g.ny - 1);
      const double d_max = (uniform_int(rng, 1, g.nx + g.ny) + 0.5) * g.spacing;
      expect_same(find_nearest_uncovered(map, x, d_max, centroid, NearestUncoveredMethod::kDiamond),
                  reference::nearest_uncovered_diamond(g, fast, team.c_star, x, d_max, centroid), "diamond");
      expect_same(find_nearest_uncovered(map, x, d_max, centroid, NearestUncoveredMethod::kEuclidean),
                  reference::nearest_uncovered_euclidean(g, fast, team.c_star, x, d_max, centroid), "euclidean");
    }
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(ReferenceLayer, RobotNodeMapsMatchTheReferenceCoverage) {
  // A robot node's RobotMaps: its own layer from its own sensing, another robot's layer received whole.
  std::mt19937 rng(6);
  for (int trial = 0; trial < 60; ++trial) {
    const Team team = random_team(rng);
    const GridGeometry& g = team.grid;
    const int n = static_cast<int>(team.sensors.size());
    RobotMaps maps(g, team.c_star, n);
    GridValues q = GridValues::Zero(g.nx, g.ny);
    const int steps = uniform_int(rng, 1, 30);
    for (int s = 0; s < steps; ++s) {
      for (int k = 0; k < n; ++k) {
        const Vector2d x = random_position(rng, g);
        const SensorModel& sensor = team.sensors[static_cast<size_t>(k)];
        maps.add_sensing(k, x, sensor, team.dt);
        reference::add_sensing(g, q, x, sensor.peak, sensor.radius_m, team.dt);
      }
    }
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " grid " << g.nx << "x" << g.ny << " robots " << n);
    const double quantum = maps.arithmetic().quantum();
    const double tolerance = steps * n * (0.5 * quantum + 4.0 * std::numeric_limits<double>::epsilon() * team.c_star);
    const GridValues fast = maps.map().values();
    for (int c = 0; c < g.cells(); ++c) {
      ASSERT_NEAR(std::max(0.0, team.c_star - fast.data()[c]), std::max(0.0, team.c_star - q.data()[c]), tolerance)
          << "cell " << c;
    }
    EXPECT_NEAR(maps.map().error(), reference::coverage_error(g, q, team.c_star),
                g.cells() * g.cell_area() * 3.0 * team.c_star * team.c_star * tolerance +
                    1e-12 * reference::coverage_error(g, q, team.c_star) +
                    g.cells() * g.cell_area() * std::ldexp(1.0, -60) * std::pow(team.c_star, 3));
  }
}

}  // namespace
}  // namespace copulacov
