// Coverage grid (SPEC §2, eqs. 27–36, Algorithm 1 [R9]): sensing, coverage error, coverage direction,
// nearest-uncovered searches (against the reference layer, copulacov/reference.hpp, and points the paper and the
// SPEC print) and CoverageMap.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_arithmetic.hpp"
#include "copulacov/kernels/coverage_map.hpp"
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

GridGeometry paper_grid() { return make_grid({0.0, 0.0}, 0.1, 101, 101); }

using Offset = std::pair<int, int>;

// A random map: each cell uncovered (Q < C*) with probability `density`; covered cells sit at or above
// C*, uncovered ones at or just below it, so the strict Q < C* test is exercised.
GridValues random_map(std::mt19937& rng, const GridGeometry& g, double c_star, double density) {
  GridValues q(g.nx, g.ny);
  for (int c = 0; c < g.cells(); ++c) {
    const bool uncovered = uniform(rng, 0.0, 1.0) < density;
    const int kind = uniform_int(rng, 0, 2);
    if (uncovered) {
      q.data()[c] = kind == 0 ? std::nextafter(c_star, 0.0) : uniform(rng, 0.0, c_star * 0.999);
    } else {
      q.data()[c] = kind == 0 ? c_star : uniform(rng, c_star, 2.0 * c_star);
    }
  }
  return q;
}

TEST(CoverageGrid, DisksFarAwayHugeOrNotFiniteAreEmptyOrClipped) {
  // A malformed pose or radius must give a defined answer: the grid points strictly within the radius.
  const GridGeometry g = paper_grid();
  const double inf = std::numeric_limits<double>::infinity();
  auto count = [&](const Vector2d& p, double radius) {
    int n = 0;
    g.for_each_in_disk(p, radius, [&](int, double, double, double) { ++n; });
    return n;
  };
  auto brute = [&](const Vector2d& p, double radius) {
    int n = 0;
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) n += (g.point(i, j) - p).squaredNorm() < radius * radius;
    return n;
  };
  EXPECT_EQ(count({std::nan(""), 5.0}, 1.0), 0);
  EXPECT_EQ(count({5.0, inf}, 1.0), 0);
  EXPECT_EQ(count({1e300, 0.0}, 1.0), 0);
  EXPECT_EQ(count({-1e12, 5.0}, 1.0), 0);
  EXPECT_EQ(count({5.0, 5.0}, std::nan("")), 0);
  EXPECT_EQ(count({5.0, 5.0}, 1e300), g.cells());
  EXPECT_EQ(count({5.0, 5.0}, inf), g.cells());
  for (const Vector2d& p : {Vector2d(-0.75, 5.0), Vector2d(10.6, 10.6), Vector2d(5.0, -1.01), Vector2d(-3e5, 2.0)}) {
    for (double radius : {1.0, 3.7, 1e6}) {
      EXPECT_EQ(count(p, radius), brute(p, radius)) << p.transpose() << " " << radius;
    }
  }
}

TEST(CoverageGrid, DiskEnumerationIsExactlyTheBruteForceDisk) {
  // Random grids, positions (also off the grid) and radii from a fraction of a cell to more than 128 columns
  // (the enumeration's batches of rows and its column table both overflow): the points visited, and their
  // offsets, are those of a test of every grid point.
  std::mt19937 rng(33);
  for (int trial = 0; trial < 300; ++trial) {
    const double h = uniform(rng, 0.01, 0.5);
    const GridGeometry g =
        make_grid({uniform(rng, -5, 5), uniform(rng, -5, 5)}, h, uniform_int(rng, 1, 300), uniform_int(rng, 1, 300));
    const double radius = h * std::vector<double>{0.3, 1.0, 4.5, 10.2, 40.0, 150.0}[static_cast<size_t>(trial % 6)] *
                          uniform(rng, 0.8, 1.2);
    const Vector2d span = g.point(g.nx - 1, g.ny - 1) - g.origin;
    const Vector2d p = g.origin + Vector2d(uniform(rng, -0.2, 1.2) * span.x(), uniform(rng, -0.2, 1.2) * span.y());
    std::vector<std::array<double, 4>> got;
    g.for_each_in_disk(p, radius,
                       [&](int cell, double d2, double dx, double dy) { got.push_back({double(cell), d2, dx, dy}); });
    std::vector<std::array<double, 4>> want;
    for (int j = 0; j < g.ny; ++j) {
      for (int i = 0; i < g.nx; ++i) {
        const double dx = g.origin.x() + h * i - p.x();
        const double dy = g.origin.y() + h * j - p.y();
        if (dx * dx + dy * dy < radius * radius) want.push_back({double(g.index(i, j)), dx * dx + dy * dy, dx, dy});
      }
    }
    ASSERT_EQ(got, want) << "trial " << trial << " radius " << radius << " at " << p.transpose();
  }
}

TEST(CoverageGrid, AKeptDiskIsTheSameEnumerationAndAStaleOneIsNotUsed) {
  // GridGeometry::Disk, reused from disk to disk (it grows and shrinks), walks exactly the rows of
  // for_each_row_in_disk; for_each_row_in_disk(disk, …) uses it only for its own position and radius, and the
  // coverage direction is the same number with and without it.
  std::mt19937 rng(34);
  auto rows_of = [](auto&& walk) {
    std::vector<std::array<double, 7>> rows;
    walk([&](const GridGeometry::DiskRow& r) {
      for (int i = r.i_lo; i <= r.i_hi; ++i) {
        rows.push_back({double(r.j), double(r.row), double(i), r.dy, r.dy2, r.dx(i), r.dx2(i)});
      }
    });
    return rows;
  };
  GridGeometry::Disk disk;
  const double c_star = 1.0;
  for (int trial = 0; trial < 200; ++trial) {
    const double h = uniform(rng, 0.02, 0.3);
    const GridGeometry g =
        make_grid({uniform(rng, -5, 5), uniform(rng, -5, 5)}, h, uniform_int(rng, 1, 200), uniform_int(rng, 1, 200));
    const double radius = h * std::vector<double>{0.3, 1.0, 10.2, 70.0}[static_cast<size_t>(trial % 4)];
    const Vector2d span = g.point(g.nx - 1, g.ny - 1) - g.origin;
    const Vector2d p = g.origin + Vector2d(uniform(rng, -0.2, 1.2) * span.x(), uniform(rng, -0.2, 1.2) * span.y());
    g.make_disk(p, radius, disk);
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " radius " << radius << " at " << p.transpose());
    ASSERT_TRUE(disk.is(p, radius));
    const auto want = rows_of([&](auto&& f) { g.for_each_row_in_disk(p, radius, f); });
    EXPECT_EQ(rows_of([&](auto&& f) { disk.for_each_row(f); }), want);
    EXPECT_EQ(rows_of([&](auto&& f) { g.for_each_row_in_disk(&disk, p, radius, f); }), want);
    // Another position or radius: the kept disk is not this one and is not used.
    const Vector2d q = p + Vector2d(0.37 * h, -0.21 * h);
    EXPECT_FALSE(disk.is(q, radius));
    EXPECT_FALSE(disk.is(p, 1.5 * radius));
    EXPECT_EQ(rows_of([&](auto&& f) { g.for_each_row_in_disk(&disk, q, radius, f); }),
              rows_of([&](auto&& f) { g.for_each_row_in_disk(q, radius, f); }));
    EXPECT_EQ(rows_of([&](auto&& f) { g.for_each_row_in_disk(&disk, p, 1.5 * radius, f); }),
              rows_of([&](auto&& f) { g.for_each_row_in_disk(p, 1.5 * radius, f); }));
    CoverageMap map(g, c_star);
    const CoverageArithmetic arithmetic(c_star);
    arithmetic.for_each_increment_run(g, q, {1.0, radius}, 0.7, [&](int i0, int j, int count, const double* inc) {
      map.add_run(i0, j, count, inc, arithmetic.cap());
    });
    EXPECT_EQ(coverage_direction(map, p, 1.0, radius, &disk), coverage_direction(map, p, 1.0, radius));
    EXPECT_EQ(coverage_direction(map, q, 1.0, radius, &disk), coverage_direction(map, q, 1.0, radius));
  }
}

TEST(CoverageGrid, NearestCellRoundsHalvesAwayFromZeroExactlyAsLround) {
  // Cases a naive floor(x + 0.5) gets wrong, halves of both signs, the ends of the exact range, and values
  // no integer can hold: the inline rounding must give std::lround's value for each.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> xs = {0.0,
                            -0.0,
                            0.5,
                            -0.5,
                            1.5,
                            -1.5,
                            2.5,
                            -2.5,
                            0.49999999999999994,
                            -0.49999999999999994,
                            0x1p52 - 0.5,
                            -(0x1p52 - 0.5),
                            0x1p52,
                            -0x1p52,
                            0x1p52 + 1.0,
                            0x1p62,
                            -0x1p62,
                            1e300,
                            -1e300,
                            inf,
                            -inf,
                            std::numeric_limits<double>::quiet_NaN(),
                            5e-324,
                            -5e-324};
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> wide(-1e6, 1e6);
  std::uniform_int_distribution<int> halves(-4000, 4000);
  for (int t = 0; t < 20000; ++t) {
    xs.push_back(wide(rng));
    const double h = 0.5 * halves(rng);
    xs.push_back(h);
    xs.push_back(std::nextafter(h, inf));
    xs.push_back(std::nextafter(h, -inf));
  }
  for (double x : xs) EXPECT_EQ(GridGeometry::round_half_away(x), std::lround(x)) << x;
  // Through nearest_cell: a point half a spacing past a grid point goes to the farther one, either side.
  const GridGeometry grid = make_grid({0.0, 0.0}, 0.5, 11, 11);
  EXPECT_EQ(grid.nearest_cell(Vector2d(1.25, -1.25)), Eigen::Vector2i(3, -3));
  EXPECT_EQ(grid.nearest_cell(Vector2d(1.2, -1.2)), Eigen::Vector2i(2, -2));
}

TEST(CoverageGrid, InitialErrorOfPaperGrid) {
  const GridGeometry g = paper_grid();
  // SPEC §2: e(0) = 101² · 1³ · 0.1² = 102.01.
  EXPECT_NEAR(initial_coverage_error(g, 1.0), 102.01, 1e-9);
  EXPECT_NEAR(coverage_error(g, GridValues::Zero(101, 101), 1.0), 102.01, 1e-9);
  EXPECT_NEAR(CoverageMap(g, 1.0).error(), 102.01, 1e-9);
  EXPECT_EQ(CoverageMap(g, 1.0).uncovered_cells(), 101 * 101);
  // e = Σ max{0, C* − Q}³ h² for a non-trivial map.
  std::mt19937 rng(8);
  GridValues q(101, 101);
  double expected = 0.0;
  for (int c = 0; c < g.cells(); ++c) {
    q.data()[c] = uniform(rng, 0.0, 1.5);
    expected += std::pow(std::max(0.0, 1.0 - q.data()[c]), 3) * 0.01;
  }
  EXPECT_NEAR(coverage_error(g, q, 1.0), expected, 1e-10 * expected);
}

TEST(CoverageGrid, AddSensingAddsDtTimesSWithinRadiusOnly) {
  std::mt19937 rng(9);
  for (int trial = 0; trial < 40; ++trial) {
    const GridGeometry g = make_grid({uniform(rng, -2, 2), uniform(rng, -2, 2)}, uniform(rng, 0.03, 0.2),
                                     uniform_int(rng, 10, 60), uniform_int(rng, 10, 60));
    const double M = uniform(rng, 0.5, 2.0);
    const double radius = uniform(rng, 0.2, 1.2);
    const double dt = uniform(rng, 0.01, 0.2);
    // Anywhere near or on the grid, including beyond its edges.
    const Vector2d pos =
        g.origin + Vector2d(uniform(rng, -1.0, g.nx * g.spacing + 1.0), uniform(rng, -1.0, g.ny * g.spacing + 1.0));
    GridValues q(g.nx, g.ny);
    for (int c = 0; c < g.cells(); ++c) q.data()[c] = uniform(rng, 0.0, 1.0);
    const GridValues before = q;
    add_sensing(g, q, pos, M, radius, dt);
    GridValues want = before;
    reference::add_sensing(g, want, pos, M, radius, dt);  // (28) over every grid point
    for (int j = 0; j < g.ny; ++j) {
      for (int i = 0; i < g.nx; ++i) {
        const double p = (g.point(i, j) - pos).squaredNorm();
        if (p >= radius * radius) {
          EXPECT_EQ(q(i, j), before(i, j)) << "outside the sensing radius, cell " << i << "," << j;
        } else {
          EXPECT_NEAR(q(i, j), want(i, j), 1e-14);
        }
      }
    }
  }
  // A few points of (27) on the paper grid (R̃ = 1, M = 1), robot on grid point (50, 50).
  const GridGeometry g = paper_grid();
  GridValues q = GridValues::Zero(101, 101);
  add_sensing(g, q, {5.0, 5.0}, 1.0, 1.0, 0.1);
  EXPECT_NEAR(q(50, 50), 0.1, 1e-15);           // S(0) = M
  EXPECT_NEAR(q(55, 50), 0.1 * 0.5625, 1e-15);  // p = 0.25: (1 − 0.25)² = 0.5625
  EXPECT_NEAR(q(53, 54), 0.1 * 0.5625, 1e-15);  // p = 0.09 + 0.16
  EXPECT_NEAR(q(56, 58), 0.0, 1e-15);           // p = 0.36 + 0.64 = 1: on the rim, S = 0
  EXPECT_EQ(q(60, 50), 0.0);
  EXPECT_EQ(q(50, 61), 0.0);
}

TEST(CoverageGrid, CoverageDirectionPointsTowardsUncoveredRegion) {
  const GridGeometry g = paper_grid();
  // Left half (x < 5) covered, right half empty; robot on the boundary.
  GridValues q = GridValues::Zero(101, 101);
  for (int j = 0; j < 101; ++j)
    for (int i = 0; i < 50; ++i) q(i, j) = 1.0;
  const Vector2d a = coverage_direction(g, q, 1.0, {4.97, 5.0}, 1.0, 1.0);
  EXPECT_GT(a.x(), 0.0);
  EXPECT_LT(std::abs(a.y()), 1e-9 * a.x());
  // A single uncovered spot: a points from the robot at it.
  GridValues spot = GridValues::Constant(101, 101, 1.0);
  spot(62, 47) = 0.0;
  const Vector2d x(6.0, 5.0);
  const Vector2d b = coverage_direction(g, spot, 1.0, x, 1.0, 1.0);
  const Vector2d towards = g.point(62, 47) - x;
  EXPECT_NEAR(b.normalized().dot(towards.normalized()), 1.0, 1e-12);
  // Fully covered: zero.
  EXPECT_EQ(coverage_direction(g, GridValues::Constant(101, 101, 1.0), 1.0, x, 1.0, 1.0), Vector2d::Zero());
}

TEST(CoverageGrid, UniformBlockIndexIsTheScanOfAConstantMap) {
  // A new map's index is made without scanning a grid of zeros: every count, partial blocks and super-blocks at
  // the grid's edges included, must be what the scan gives.
  for (const auto& [nx, ny] :
       std::vector<std::pair<int, int>>{{1, 1}, {7, 9}, {8, 8}, {64, 65}, {101, 101}, {513, 130}}) {
    const GridGeometry g = make_grid({0.0, 0.0}, 0.1, nx, ny);
    for (bool uncovered : {true, false}) {
      const UncoveredBlocks scanned(g, GridValues::Constant(nx, ny, uncovered ? 0.0 : 2.0), 1.0);
      const UncoveredBlocks uniform = UncoveredBlocks::uniform(g, uncovered);
      SCOPED_TRACE(::testing::Message() << nx << " x " << ny << (uncovered ? " uncovered" : " covered"));
      ASSERT_EQ(uniform.total(), scanned.total());
      ASSERT_EQ(uniform.blocks_x(), scanned.blocks_x());
      ASSERT_EQ(uniform.blocks_y(), scanned.blocks_y());
      ASSERT_EQ(uniform.supers_x(), scanned.supers_x());
      ASSERT_EQ(uniform.supers_y(), scanned.supers_y());
      for (int by = 0; by < scanned.blocks_y(); ++by)
        for (int bx = 0; bx < scanned.blocks_x(); ++bx) ASSERT_EQ(uniform.count(bx, by), scanned.count(bx, by));
      for (int sy = 0; sy < scanned.supers_y(); ++sy)
        for (int sx = 0; sx < scanned.supers_x(); ++sx)
          ASSERT_EQ(uniform.super_count(sx, sy), scanned.super_count(sx, sy));
    }
  }
}

TEST(CoverageGrid, DiamondRingOrderIsTheSpecs) {
  // SPEC [R9] prints rings 1 and 2 explicitly.
  const std::vector<Offset> ring1{{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  const std::vector<Offset> ring2{{-2, 0}, {2, 0}, {-1, -1}, {1, 1}, {0, -2}, {0, 2}, {-1, 1}, {1, -1}};
  auto ring_offsets = [](int d) {  // the reference layer's ring, as pairs
    std::vector<Offset> ring;
    for (const Eigen::Vector2i& o : reference::ring_offsets(d)) ring.emplace_back(o.x(), o.y());
    return ring;
  };
  EXPECT_EQ(ring_offsets(1), ring1);
  EXPECT_EQ(ring_offsets(2), ring2);
  for (int d = 1; d <= 6; ++d) {  // each ring visits its 4d cells once
    const auto ring = ring_offsets(d);
    EXPECT_EQ(ring.size(), static_cast<size_t>(4 * d));
    EXPECT_EQ(std::set<Offset>(ring.begin(), ring.end()).size(), ring.size());
    for (const auto& [dx, dy] : ring) EXPECT_EQ(std::abs(dx) + std::abs(dy), d);
  }

  const GridGeometry g = make_grid({0.0, 0.0}, 0.1, 41, 41);
  const Vector2d robot(2.02, 1.98);  // nearest cell (20, 20)
  const Vector2d centroid(2.0, 2.0);
  auto check_ring = [&](const std::vector<Offset>& ring, int d) {
    // Uncover ring cells k.. (and everything beyond ring d, and the robot's own cell): ring[k] must win.
    for (size_t k = 0; k < ring.size(); ++k) {
      GridValues q = GridValues::Constant(41, 41, 1.0);
      for (int j = 0; j < 41; ++j)
        for (int i = 0; i < 41; ++i)
          if (std::abs(i - 20) + std::abs(j - 20) > d) q(i, j) = 0.0;
      q(20, 20) = 0.0;
      for (size_t m = k; m < ring.size(); ++m) q(20 + ring[m].first, 20 + ring[m].second) = 0.5;
      const UncoveredBlocks blocks(g, q, 1.0);
      for (const UncoveredBlocks* b : {static_cast<const UncoveredBlocks*>(nullptr), &blocks}) {
        const NearestUncovered got =
            find_nearest_uncovered(g, q, 1.0, robot, 4.05, centroid, NearestUncoveredMethod::kDiamond, b);
        ASSERT_TRUE(got.found) << "ring " << d << " k=" << k;
        EXPECT_EQ(got.cell, Eigen::Vector2i(20 + ring[k].first, 20 + ring[k].second))
            << "ring " << d << ": expected offset (" << ring[k].first << ", " << ring[k].second << ")"
            << (b ? " with blocks" : "");
        EXPECT_NEAR((got.point - g.point(got.cell.x(), got.cell.y())).norm(), 0.0, 1e-15);
      }
    }
  };
  check_ring(ring1, 1);
  check_ring(ring2, 2);
  for (int d : {3, 4, 7, 8, 9, 12, 13}) check_ring(ring_offsets(d), d);  // within and beyond the directly read rings
}

TEST(CoverageGrid, DiamondSkipsOwnCellAndReturnsCentroidBeyondDmax) {
  const GridGeometry g = make_grid({0.0, 0.0}, 0.1, 41, 41);
  const Vector2d centroid(2.0, 2.0);
  GridValues q = GridValues::Constant(41, 41, 1.0);
  q(20, 20) = 0.0;  // only the robot's own cell is uncovered: rings start at d = 1
  NearestUncovered got =
      find_nearest_uncovered(g, q, 1.0, {2.0, 2.0}, 4.05, centroid, NearestUncoveredMethod::kDiamond);
  EXPECT_FALSE(got.found);
  EXPECT_EQ(got.point, centroid);
  // An uncovered cell at L1 distance 10 cells: found with d_max = 1.05 m, not with d_max = 0.95 m.
  q = GridValues::Constant(41, 41, 1.0);
  q(26, 24) = 0.0;
  got = find_nearest_uncovered(g, q, 1.0, {2.0, 2.0}, 1.05, centroid, NearestUncoveredMethod::kDiamond);
  EXPECT_TRUE(got.found);
  EXPECT_EQ(got.cell, Eigen::Vector2i(26, 24));
  got = find_nearest_uncovered(g, q, 1.0, {2.0, 2.0}, 0.95, centroid, NearestUncoveredMethod::kDiamond);
  EXPECT_FALSE(got.found);
  EXPECT_EQ(got.point, centroid);
  // Nothing uncovered at all, with and without the block index.
  q = GridValues::Constant(41, 41, 1.0);
  const UncoveredBlocks blocks(g, q, 1.0);
  for (auto method : {NearestUncoveredMethod::kDiamond, NearestUncoveredMethod::kEuclidean}) {
    got = find_nearest_uncovered(g, q, 1.0, {1.0, 3.0}, 10.0, centroid, method, &blocks);
    EXPECT_FALSE(got.found);
    EXPECT_EQ(got.point, centroid);
  }
}

TEST(CoverageGrid, DiamondMatchesBruteForceRingScanOnRandomMaps) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 400; ++trial) {
    const double h = uniform(rng, 0.05, 0.3);
    const GridGeometry g =
        make_grid({uniform(rng, -3, 3), uniform(rng, -3, 3)}, h, uniform_int(rng, 3, 45), uniform_int(rng, 3, 45));
    const double c_star = uniform(rng, 0.5, 2.0);
    const double density = std::vector<double>{0.0005, 0.005, 0.05, 0.3, 0.9}[static_cast<size_t>(trial % 5)];
    const GridValues q = random_map(rng, g, c_star, density);
    const UncoveredBlocks blocks(g, q, c_star);
    const Vector2d centroid = g.origin + 0.5 * h * Vector2d(g.nx - 1, g.ny - 1);
    // Half-integer ring counts keep ⌊d_max/h⌋ unambiguous.
    const double d_max = (uniform_int(rng, 1, 60) + 0.5) * h;
    for (int s = 0; s < 5; ++s) {
      const double margin = 8.0 * h;  // robot positions also outside the grid
      const Vector2d pos = g.origin + Vector2d(uniform(rng, -margin, (g.nx - 1) * h + margin),
                                               uniform(rng, -margin, (g.ny - 1) * h + margin));
      SCOPED_TRACE(::testing::Message() << "trial " << trial << " pos " << pos.transpose());
      const NearestUncovered want = reference::nearest_uncovered_diamond(g, q, c_star, pos, d_max, centroid);
      expect_same(find_nearest_uncovered(g, q, c_star, pos, d_max, centroid, NearestUncoveredMethod::kDiamond), want,
                  "diamond");
      expect_same(find_nearest_uncovered(g, q, c_star, pos, d_max, centroid, NearestUncoveredMethod::kDiamond, &blocks),
                  want, "diamond with blocks");
    }
  }
}

TEST(CoverageGrid, EuclideanMatchesBruteForceNearestOnRandomMaps) {
  std::mt19937 rng(13);
  for (int trial = 0; trial < 400; ++trial) {
    // Every other trial: a dyadic grid and quarter-cell positions, so exact distance ties occur.
    const bool dyadic = trial % 2 == 0;
    const double h = dyadic ? 0.5 : uniform(rng, 0.05, 0.3);
    const Vector2d origin = dyadic ? Vector2d(uniform_int(rng, -4, 4), uniform_int(rng, -4, 4))
                                   : Vector2d(uniform(rng, -3, 3), uniform(rng, -3, 3));
    const GridGeometry g = make_grid(origin, h, uniform_int(rng, 3, 45), uniform_int(rng, 3, 45));
    const double c_star = 1.0;
    const double density = std::vector<double>{0.0005, 0.005, 0.05, 0.3, 0.9}[static_cast<size_t>(trial % 5)];
    const GridValues q = random_map(rng, g, c_star, density);
    const UncoveredBlocks blocks(g, q, c_star);
    const Vector2d centroid = g.origin + 0.5 * h * Vector2d(g.nx - 1, g.ny - 1);
    const double d_max = uniform(rng, 0.5, 1.5) * h * std::max(g.nx, g.ny);
    for (int s = 0; s < 5; ++s) {
      Vector2d pos;
      if (dyadic) {
        pos =
            g.origin + 0.25 * h * Vector2d(uniform_int(rng, -20, 4 * g.nx + 20), uniform_int(rng, -20, 4 * g.ny + 20));
      } else {
        pos = g.origin + Vector2d(uniform(rng, -1.0, g.nx * h + 1.0), uniform(rng, -1.0, g.ny * h + 1.0));
      }
      SCOPED_TRACE(::testing::Message() << "trial " << trial << " pos " << pos.transpose());
      const NearestUncovered want = reference::nearest_uncovered_euclidean(g, q, c_star, pos, d_max, centroid);
      expect_same(find_nearest_uncovered(g, q, c_star, pos, d_max, centroid, NearestUncoveredMethod::kEuclidean), want,
                  "euclidean");
      expect_same(
          find_nearest_uncovered(g, q, c_star, pos, d_max, centroid, NearestUncoveredMethod::kEuclidean, &blocks), want,
          "euclidean with blocks");
    }
  }
}

TEST(CoverageGrid, SearchesOnLargeSparseGridsMatchBruteForce) {
  // Grids spanning many 64×64 super-blocks, nearly covered: the two-level index must prune exactly.
  std::mt19937 rng(14);
  for (int trial = 0; trial < 40; ++trial) {
    const double h = 0.1;
    const GridGeometry g = make_grid({uniform(rng, -3, 3), uniform(rng, -3, 3)}, h, uniform_int(rng, 130, 300),
                                     uniform_int(rng, 130, 300));
    const double density = std::vector<double>{0.00002, 0.0002, 0.002, 0.02}[static_cast<size_t>(trial % 4)];
    const GridValues q = random_map(rng, g, 1.0, density);
    const UncoveredBlocks blocks(g, q, 1.0);
    const Vector2d centroid = g.origin + 0.5 * h * Vector2d(g.nx - 1, g.ny - 1);
    const double d_max = (uniform_int(rng, 20, 250) + 0.5) * h;
    for (int s = 0; s < 4; ++s) {
      const Vector2d pos = g.origin + Vector2d(uniform(rng, -1.0, g.nx * h + 1.0), uniform(rng, -1.0, g.ny * h + 1.0));
      SCOPED_TRACE(::testing::Message() << "trial " << trial << " pos " << pos.transpose());
      expect_same(find_nearest_uncovered(g, q, 1.0, pos, d_max, centroid, NearestUncoveredMethod::kDiamond, &blocks),
                  reference::nearest_uncovered_diamond(g, q, 1.0, pos, d_max, centroid), "diamond with blocks");
      expect_same(find_nearest_uncovered(g, q, 1.0, pos, d_max, centroid, NearestUncoveredMethod::kEuclidean, &blocks),
                  reference::nearest_uncovered_euclidean(g, q, 1.0, pos, d_max, centroid), "euclidean with blocks");
    }
  }
}

TEST(CoverageGrid, DiamondFarRingsKeepTheScanOrderAndSkipTheOwnCell) {
  // Past the direct rings the search works on blocks: among uncovered cells on one ring it must still pick
  // the first in Algorithm 1's order, and an uncovered own cell (ring 0, never scanned) must not count.
  const GridGeometry g = make_grid({0.0, 0.0}, 0.1, 200, 200);
  const int x = 100;
  const int y = 100;
  const int d = 30;
  // One cell on each of the four edges of ring d, in pairs the scan visits one after the other, listed in
  // scan order (SPEC [R9]), then one on ring d + 1.
  const std::vector<Eigen::Vector2i> offsets{{-d + 5, -5}, {d - 5, 5}, {-4, d - 4}, {d - 4, -4}, {0, d + 1}};
  for (size_t first = 0; first < offsets.size(); ++first) {
    GridValues q = GridValues::Constant(g.nx, g.ny, 2.0);
    q(x, y) = 0.0;  // the robot's own cell
    for (size_t k = first; k < offsets.size(); ++k) q(x + offsets[k].x(), y + offsets[k].y()) = 0.0;
    const UncoveredBlocks blocks(g, q, 1.0);
    const NearestUncovered got =
        find_nearest_uncovered(g, q, 1.0, g.point(x, y), 40.0, {0.0, 0.0}, NearestUncoveredMethod::kDiamond, &blocks);
    SCOPED_TRACE(::testing::Message() << "cells from " << first);
    ASSERT_TRUE(got.found);
    EXPECT_EQ(got.cell, Eigen::Vector2i(x + offsets[first].x(), y + offsets[first].y()));
    expect_same(got, reference::nearest_uncovered_diamond(g, q, 1.0, g.point(x, y), 40.0, {0.0, 0.0}),
                "against the ring scan");
  }
}

TEST(CoverageGrid, DiamondFromAnEarlierAnswerSkipsItAsTheOwnCell) {
  // The far search remembers its recent answers as bounds. A robot standing on the cell it was sent to (still
  // uncovered: ring 0, never an answer) must get the next uncovered cell, not "none".
  const GridGeometry g = make_grid({0.0, 0.0}, 0.1, 60, 60);
  GridValues q = GridValues::Constant(60, 60, 1.5);
  q(40, 30) = 0.0;
  q(52, 30) = 0.0;
  const UncoveredBlocks blocks(g, q, 1.0);
  const Vector2d centroid(3.0, 3.0);
  const auto diamond = NearestUncoveredMethod::kDiamond;
  const NearestUncovered first = find_nearest_uncovered(g, q, 1.0, g.point(20, 30), 5.0, centroid, diamond, &blocks);
  ASSERT_TRUE(first.found);
  EXPECT_EQ(first.cell, Eigen::Vector2i(40, 30));
  const NearestUncovered next = find_nearest_uncovered(g, q, 1.0, g.point(40, 30), 5.0, centroid, diamond, &blocks);
  ASSERT_TRUE(next.found);
  EXPECT_EQ(next.cell, Eigen::Vector2i(52, 30));
}

TEST(CoverageGrid, EuclideanTieTakesLowestCellIndex) {
  const GridGeometry g = make_grid({0.0, 0.0}, 0.5, 9, 9);
  GridValues q = GridValues::Constant(9, 9, 1.0);
  // Four cells at distance 0.5 around (2, 2) = cell (4, 4); the lowest index is (4, 3) = 4 + 3·9.
  q(3, 4) = q(5, 4) = q(4, 3) = q(4, 5) = 0.0;
  const UncoveredBlocks blocks(g, q, 1.0);
  for (const UncoveredBlocks* b : {static_cast<const UncoveredBlocks*>(nullptr), &blocks}) {
    const NearestUncovered got =
        find_nearest_uncovered(g, q, 1.0, {2.0, 2.0}, 10.0, {2.0, 2.0}, NearestUncoveredMethod::kEuclidean, b);
    EXPECT_TRUE(got.found);
    EXPECT_EQ(got.cell, Eigen::Vector2i(4, 3));
  }
}

TEST(CoverageGrid, CoverageMapTracksErrorAndUncoveredCells) {
  std::mt19937 rng(14);
  for (int trial = 0; trial < 20; ++trial) {
    const GridGeometry g =
        make_grid({0.0, 0.0}, uniform(rng, 0.02, 0.2), uniform_int(rng, 5, 70), uniform_int(rng, 5, 70));
    const double c_star = uniform(rng, 0.5, 2.0);
    CoverageMap dut(g, c_star);
    GridValues mirror = GridValues::Zero(g.nx, g.ny);
    const int updates = uniform_int(rng, 1, 5 * g.cells());
    for (int u = 0; u < updates; ++u) {
      const int cell = uniform_int(rng, 0, g.cells() - 1);
      double value = 0.0;
      switch (uniform_int(rng, 0, 4)) {
        case 0:
          value = c_star;
          break;  // exactly covered
        case 1:
          value = std::nextafter(c_star, 0.0);
          break;  // just uncovered
        case 2:
          value = mirror.data()[cell] + uniform(rng, 0.0, 0.3);
          break;  // coverage grows
        case 3:
          value = uniform(rng, 0.0, c_star);
          break;  // anything, also decreasing
        default:
          value = uniform(rng, c_star, 2.0 * c_star);
          break;
      }
      if (uniform_int(rng, 0, 2) == 0) value = mirror.data()[cell];  // no change
      dut.set(cell, value);
      mirror.data()[cell] = value;
      if (u % 97 == 0 || u == updates - 1) {
        const double want = coverage_error(g, mirror, c_star);
        const double scale = initial_coverage_error(g, c_star);
        ASSERT_NEAR(dut.error(), want, 1e-9 * want + 1e-15 * scale) << "trial " << trial << " update " << u;
        int uncovered = 0;
        for (int c = 0; c < g.cells(); ++c) uncovered += mirror.data()[c] < c_star;
        ASSERT_EQ(dut.uncovered_cells(), uncovered) << "trial " << trial << " update " << u;
        ASSERT_EQ(dut.blocks().total(), uncovered);
      }
    }
    EXPECT_EQ(dut.values(), mirror);
    // Cover everything: the error is exactly zero.
    for (int c = 0; c < g.cells(); ++c) dut.set(c, c_star + uniform(rng, 0.0, 1.0));
    EXPECT_EQ(dut.error(), 0.0);
    EXPECT_EQ(dut.uncovered_cells(), 0);
  }
}

// A CoverageMap's kernels read its uncovered-cell bits; after any mix of sensing runs, single-cell writes (also
// lowering a value) and diverging copies they must give exactly what the same values give as a plain grid.
TEST(CoverageGrid, CoverageMapKernelsAgreeWithItsValuesAfterRunsSetsAndCopies) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 30; ++trial) {
    const GridGeometry g = make_grid({uniform(rng, -2, 2), uniform(rng, -2, 2)}, uniform(rng, 0.05, 0.2),
                                     uniform_int(rng, 5, 90), uniform_int(rng, 5, 90));
    const double c_star = uniform(rng, 0.5, 2.0);
    const CoverageArithmetic arithmetic(c_star);
    const SensorModel sensor{uniform(rng, 0.5, 3.0), uniform(rng, 0.1, 1.5)};
    const Vector2d lo = g.origin;
    const Vector2d hi = g.point(g.nx - 1, g.ny - 1);
    auto somewhere = [&] {
      return Vector2d(uniform(rng, lo.x() - 1, hi.x() + 1), uniform(rng, lo.y() - 1, hi.y() + 1));
    };
    std::vector<CoverageMap> maps{CoverageMap(g, c_star)};
    for (int u = 0; u < 300; ++u) {
      CoverageMap& map = maps[static_cast<size_t>(uniform_int(rng, 0, static_cast<int>(maps.size()) - 1))];
      const int kind = uniform_int(rng, 0, 9);
      if (kind < 6) {
        arithmetic.for_each_increment_run(g, somewhere(), sensor, uniform(rng, 0.05, 0.5),
                                          [&](int i0, int j, int count, const double* increments) {
                                            map.add_run(i0, j, count, increments, arithmetic.cap());
                                          });
      } else if (kind < 8) {
        const int cell = uniform_int(rng, 0, g.cells() - 1);
        map.set(cell, arithmetic.quantize(uniform(rng, 0.0, 1.5 * c_star)));  // also lowers a value
      } else if (maps.size() < 4) {
        maps.push_back(map);  // shares its tiles until one of them writes
      }
    }
    for (const CoverageMap& map : maps) {
      const GridValues q = map.values();
      const UncoveredBlocks blocks(g, q, c_star);
      int uncovered = 0;
      for (int c = 0; c < g.cells(); ++c) uncovered += q.data()[c] < c_star;
      ASSERT_EQ(map.uncovered_cells(), uncovered) << "trial " << trial;
      for (int s = 0; s < 20; ++s) {
        const Vector2d pos = somewhere();
        SCOPED_TRACE(::testing::Message() << "trial " << trial << " pos " << pos.transpose());
        EXPECT_EQ(coverage_direction(map, pos, sensor.peak, sensor.radius_m),
                  coverage_direction(g, q, c_star, pos, sensor.peak, sensor.radius_m));
        const double d_max = (uniform_int(rng, 1, 80) + 0.5) * g.spacing;
        const Vector2d centroid = 0.5 * (lo + hi);
        for (auto method : {NearestUncoveredMethod::kDiamond, NearestUncoveredMethod::kEuclidean}) {
          expect_same(find_nearest_uncovered(map, pos, d_max, centroid, method),
                      find_nearest_uncovered(g, q, c_star, pos, d_max, centroid, method), "map");
        }
      }
    }
  }
}

}  // namespace
}  // namespace copulacov
