// Property tests of the coverage grid (SPEC §2, Algorithm 1 [R9]) on random maps kept by CoverageMap, whose
// uncovered-cell index (8×8 blocks, 64×64 super-blocks) is updated cell by cell: both searches against the
// reference layer (copulacov/reference.hpp: Algorithm 1's ring scan, the brute-force Euclidean-nearest cell),
// and coverage that never decreases under random sensing and sharing.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <random>
#include <tuple>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/reference.hpp"
#include "search_references.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::expect_same;
using testing::uniform;
using testing::uniform_int;

const std::vector<unsigned> kSeeds{11u, 22u, 33u, 44u};

// A random map built through CoverageMap::set in random order, with cells covered, uncovered again and
// covered again, so the incremental block counts are exercised in both directions.
CoverageMap random_map(std::mt19937& rng, const GridGeometry& g, double c_star, double density) {
  CoverageMap map(g, c_star);
  std::vector<int> order(static_cast<size_t>(g.cells()));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  for (int cell : order) {
    if (uniform(rng, 0.0, 1.0) >= density)
      map.set(cell, uniform_int(rng, 0, 2) == 0 ? c_star : uniform(rng, c_star, 2 * c_star));
  }
  const int toggles = uniform_int(rng, 0, std::max(1, g.cells() / 20));
  for (int t = 0; t < toggles; ++t) {
    const int cell = uniform_int(rng, 0, g.cells() - 1);
    map.set(cell, uniform_int(rng, 0, 1) ? std::nextafter(c_star, 0.0) : uniform(rng, 0.0, 3 * c_star));
  }
  return map;
}

GridGeometry random_grid(std::mt19937& rng, int trial) {
  GridGeometry g;
  g.spacing = uniform(rng, 0.05, 0.4);
  g.origin = {uniform(rng, -5.0, 5.0), uniform(rng, -5.0, 5.0)};
  // Small, medium and large sides (more than one 64×64 super-block), mixed.
  auto side = [&](int kind) {
    if (kind == 0) return uniform_int(rng, 1, 9);
    if (kind == 1) return uniform_int(rng, 10, 64);
    return uniform_int(rng, 65, 210);
  };
  g.nx = side((trial + uniform_int(rng, 0, 1)) % 3);
  g.ny = side((trial + uniform_int(rng, 0, 2)) % 3);
  return g;
}

// Random grids, maps and robot positions (also beyond the grid's edges); the search with the map's own
// incremental index and without any index against the reference layer's search of `method`.
void check_search_against_brute_force(NearestUncoveredMethod method) {
  const bool diamond = method == NearestUncoveredMethod::kDiamond;
  for (unsigned seed : kSeeds) {
    std::mt19937 rng(seed + (diamond ? 0u : 100u));
    for (int trial = 0; trial < 45; ++trial) {
      GridGeometry g = random_grid(rng, trial);
      const bool dyadic = !diamond && trial % 3 == 0;  // exact Euclidean distance ties
      if (dyadic) {
        g.spacing = 0.25;
        g.origin = {static_cast<double>(uniform_int(rng, -4, 4)), static_cast<double>(uniform_int(rng, -4, 4))};
      }
      const double c_star = diamond ? uniform(rng, 0.5, 2.0) : 1.0;
      const double density = std::vector<double>{0.0, 0.0003, 0.003, 0.03, 0.3, 1.0}[static_cast<size_t>(trial % 6)];
      const CoverageMap map = random_map(rng, g, c_star, density);
      const Vector2d centroid = g.origin + 0.5 * g.spacing * Vector2d(g.nx - 1, g.ny - 1);
      for (int s = 0; s < 6; ++s) {
        // Diamond: half-integer ring counts keep ⌊d_max/h⌋ unambiguous.
        const double d_max = diamond ? (uniform_int(rng, 0, g.nx + g.ny + 10) + 0.5) * g.spacing
                                     : uniform(rng, 0.0, 1.2) * g.spacing * (g.nx + g.ny);
        const double margin = 10.0 * g.spacing;
        const Vector2d pos =
            dyadic ? Vector2d(g.origin + 0.125 * Vector2d(uniform_int(rng, -40, 2 * g.nx + 40),
                                                          uniform_int(rng, -40, 2 * g.ny + 40)))
                   : Vector2d(g.origin + Vector2d(uniform(rng, -margin, (g.nx - 1) * g.spacing + margin),
                                                  uniform(rng, -margin, (g.ny - 1) * g.spacing + margin)));
        SCOPED_TRACE(::testing::Message() << "seed " << seed << " trial " << trial << " grid " << g.nx << "x" << g.ny
                                          << " pos " << pos.transpose() << " d_max " << d_max);
        const NearestUncovered want =
            diamond ? reference::nearest_uncovered_diamond(g, map.values(), c_star, pos, d_max, centroid)
                    : reference::nearest_uncovered_euclidean(g, map.values(), c_star, pos, d_max, centroid);
        expect_same(find_nearest_uncovered(g, map.values(), c_star, pos, d_max, centroid, method, &map.blocks()), want,
                    "incremental index");
        expect_same(find_nearest_uncovered(g, map.values(), c_star, pos, d_max, centroid, method), want, "no index");
      }
      if (::testing::Test::HasFailure()) return;
    }
  }
}

TEST(GridProperties, WindowBitsAreTheCellsBelowCStar) {
  // ChunkedValues::window_bits reads up to 32 cells of a row, across a tile edge or not, as one word: bit c is
  // set exactly when cell (i + c, j) is uncovered.
  for (unsigned seed : kSeeds) {
    std::mt19937 rng(seed + 200u);
    for (int trial = 0; trial < 30; ++trial) {
      const GridGeometry g = random_grid(rng, trial);
      const double density = std::vector<double>{0.03, 0.5, 0.97}[static_cast<size_t>(trial % 3)];
      const CoverageMap map = random_map(rng, g, 1.0, density);
      const GridValues q = map.values();
      for (int s = 0; s < 200; ++s) {
        const int j = uniform_int(rng, 0, g.ny - 1);
        const int i = uniform_int(rng, 0, g.nx - 1);
        const int n = uniform_int(rng, 1, std::min(ChunkedValues::kTile, g.nx - i));
        std::uint32_t want = 0;
        for (int c = 0; c < n; ++c) want |= static_cast<std::uint32_t>(q(i + c, j) < 1.0) << c;
        ASSERT_EQ(map.chunks().window_bits(i, j, n), want)
            << "grid " << g.nx << "x" << g.ny << " cells (" << i << ".." << i + n - 1 << ", " << j << ")";
      }
    }
  }
}

TEST(GridProperties, DiamondSearchMatchesBruteForceRingScan) {
  check_search_against_brute_force(NearestUncoveredMethod::kDiamond);
}

TEST(GridProperties, EuclideanSearchMatchesBruteForceNearest) {
  check_search_against_brute_force(NearestUncoveredMethod::kEuclidean);
}

int count_uncovered(const GridValues& q, double c_star) {
  int n = 0;
  for (Eigen::Index c = 0; c < q.size(); ++c) n += q.data()[c] < c_star;
  return n;
}

TEST(GridProperties, CoverageNeverDecreases) {
  // Random sensing sequences (random sensors, jumps, robots leaving the grid) with random sharing groups:
  // every Q_i and the union grow cell by cell, errors and uncovered counts never rise, and the running
  // error and index agree with a recomputation from the values.
  for (unsigned seed : kSeeds) {
    std::mt19937 rng(seed + 200);
    GridGeometry g;
    g.spacing = uniform(rng, 0.05, 0.2);
    g.nx = uniform_int(rng, 20, 90);
    g.ny = uniform_int(rng, 20, 90);
    const double c_star = uniform(rng, 0.3, 2.0);
    const int n = uniform_int(rng, 1, 4);
    std::vector<SensorModel> sensors;
    for (int k = 0; k < n; ++k) sensors.push_back({uniform(rng, 0.2, 3.0), uniform(rng, 0.1, 1.5)});
    TeamMaps dut(g, c_star, sensors);
    std::vector<Vector2d> positions;
    for (int k = 0; k < n; ++k)
      positions.emplace_back(uniform(rng, 0.0, g.nx * g.spacing), uniform(rng, 0.0, g.ny * g.spacing));
    std::vector<GridValues> before(static_cast<size_t>(n), GridValues::Zero(g.nx, g.ny));
    std::vector<double> error_before(static_cast<size_t>(n), dut.robot_map(0).error());
    std::vector<int> uncovered_before(static_cast<size_t>(n), g.cells());
    GridValues union_before = GridValues::Zero(g.nx, g.ny);
    for (int step = 0; step < 150; ++step) {
      for (auto& p : positions) {
        p += uniform_int(rng, 0, 9) == 0 ? Vector2d(uniform(rng, -3, 3), uniform(rng, -3, 3))
                                         : Vector2d(uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2));
      }
      dut.sense(positions, uniform(rng, 0.001, 0.3));
      std::vector<std::vector<int>> groups;
      std::vector<int> order(static_cast<size_t>(n));
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng);
      for (size_t at = 0; at < order.size();) {
        const size_t size = static_cast<size_t>(uniform_int(rng, 1, n));
        std::vector<int> group(order.begin() + static_cast<long>(at),
                               order.begin() + static_cast<long>(std::min(order.size(), at + size)));
        at += size;
        if (group.size() >= 2) groups.push_back(group);
      }
      dut.share(groups);
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " step " << step);
      for (int i = 0; i < n; ++i) {
        const CoverageMap& q = dut.robot_map(i);
        const GridValues& now = q.values();
        EXPECT_TRUE((now.array() >= before[static_cast<size_t>(i)].array()).all()) << "Q_" << i << " decreased";
        EXPECT_LE(q.error(), error_before[static_cast<size_t>(i)]) << "error of Q_" << i << " rose";
        EXPECT_LE(q.uncovered_cells(), uncovered_before[static_cast<size_t>(i)]);
        EXPECT_EQ(q.uncovered_cells(), count_uncovered(now, c_star));
        const double e = coverage_error(g, now, c_star);
        EXPECT_NEAR(q.error(), e, 1e-9 * initial_coverage_error(g, c_star));
        before[static_cast<size_t>(i)] = now;
        error_before[static_cast<size_t>(i)] = q.error();
        uncovered_before[static_cast<size_t>(i)] = q.uncovered_cells();
      }
      const GridValues u = dut.union_values();
      EXPECT_TRUE((u.array() >= union_before.array()).all()) << "union decreased";
      EXPECT_EQ(dut.union_uncovered_cells(), count_uncovered(u, c_star));
      union_before = u;
      if (::testing::Test::HasFailure()) return;
    }
  }
}

}  // namespace
}  // namespace copulacov
