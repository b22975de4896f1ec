#include "copulacov/grid.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/coverage_arithmetic.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/uncovered_blocks.hpp"
#include "copulacov/objectives.hpp"

namespace copulacov {
namespace {

int ring_count(double d_max, double spacing) {
  // ⌊d_max/h⌋, tolerant of d_max given as a multiple of h in decimal.
  return static_cast<int>(std::floor(d_max / spacing * (1.0 + 1e-12)));
}

}  // namespace

UncoveredBlocks::UncoveredBlocks(const GridGeometry& grid)
    : nx_(grid.nx),
      bx_(((grid.nx - 1) >> kShift) + 1),
      by_(((grid.ny - 1) >> kShift) + 1),
      sx_(((bx_ - 1) >> kSuperShift) + 1),
      sy_(((by_ - 1) >> kSuperShift) + 1),
      counts_(static_cast<size_t>(bx_) * by_, 0),
      super_counts_(static_cast<size_t>(sx_) * sy_, 0) {}

UncoveredBlocks::UncoveredBlocks(const GridGeometry& grid, const GridValues& values, double c_star)
    : UncoveredBlocks(grid) {
  for (int j = 0; j < grid.ny; ++j) {
    const double* row = values.data() + static_cast<std::ptrdiff_t>(j) * grid.nx;
    int* counts = counts_.data() + static_cast<std::ptrdiff_t>(j >> kShift) * bx_;
    int* supers = super_counts_.data() + static_cast<std::ptrdiff_t>(j >> (kShift + kSuperShift)) * sx_;
    for (int i = 0; i < grid.nx; ++i) {
      const int uncovered = row[i] < c_star;
      counts[i >> kShift] += uncovered;
      supers[i >> (kShift + kSuperShift)] += uncovered;
      total_ += uncovered;
    }
  }
}

UncoveredBlocks UncoveredBlocks::uniform(const GridGeometry& grid, bool uncovered) {
  UncoveredBlocks b(grid);  // every count zero
  if (!uncovered) return b;
  const int block = 1 << kShift;
  for (int by = 0; by < b.by_; ++by) {
    const int height = std::min(block, grid.ny - by * block);
    for (int bx = 0; bx < b.bx_; ++bx) {
      const int cells = std::min(block, grid.nx - bx * block) * height;
      b.counts_[static_cast<size_t>(bx + by * b.bx_)] = cells;
      b.super_counts_[static_cast<size_t>((bx >> kSuperShift) + (by >> kSuperShift) * b.sx_)] += cells;
    }
  }
  b.total_ = grid.cells();
  return b;
}

bool UncoveredBlocks::any_uncovered(int i_lo, int i_hi, int j_lo, int j_hi) const {
  if (total_ == 0) return false;
  const int bx_lo = std::max(0, i_lo) >> kShift;
  const int bx_hi = std::min(bx_ - 1, std::max(0, i_hi) >> kShift);
  const int by_lo = std::max(0, j_lo) >> kShift;
  const int by_hi = std::min(by_ - 1, std::max(0, j_hi) >> kShift);
  for (int by = by_lo; by <= by_hi; ++by)
    for (int bx = bx_lo; bx <= bx_hi; ++bx)
      if (count(bx, by) > 0) return true;
  return false;
}

namespace {

// Diamond search (Algorithm 1, SPEC [R9]). Rings that cannot hold an uncovered cell (by the block
// index) are skipped; the ring order itself is the paper's.
// Read access to a flat array of Q values by cell index (the other accessor is ChunkedValues).
struct FlatValues {
  const double* data;
  int nx;
  double c_star;
  double operator()(int i, int j) const { return data[i + j * nx]; }
  // Like ChunkedValues::for_each_run, in pieces of up to 32 cells, with the bits computed here.
  template <class F>
  void for_each_run(int i_lo, int j, int count, F&& f) const {
    for (int i = i_lo; i < i_lo + count; i += ChunkedValues::kTile) {
      const int n = std::min(ChunkedValues::kTile, i_lo + count - i);
      const double* values = data + i + j * nx;
      std::uint32_t below = 0;
      for (int c = 0; c < n; ++c) below |= static_cast<std::uint32_t>(values[c] < c_star) << c;
      f(i, n, values, below);
    }
  }
  // Like ChunkedValues::window_bits (count ≤ 32).
  std::uint32_t window_bits(int i_lo, int j, int count) const {
    std::uint32_t below = 0;
    for_each_run(i_lo, j, count, [&](int i0, int, const double*, std::uint32_t bits) { below |= bits << (i0 - i_lo); });
    return below;
  }
};

// Calls f(c) for every set bit c of `bits`, in increasing order. Bits 0..k−1 (a run wholly uncovered, common
// while a region is new) are a plain loop.
template <class F>
inline void for_each_bit(std::uint32_t bits, F&& f) {
  if ((bits & (bits + 1)) == 0) {
    const int k = bits == ~std::uint32_t{0} ? 32 : __builtin_ctz(~bits);
    for (int c = 0; c < k; ++c) f(c);
    return;
  }
  for (; bits != 0; bits &= bits - 1) f(__builtin_ctz(bits));
}

template <class Values>
NearestUncovered diamond_search(const GridGeometry& grid, const Values& q, double c_star, const Vector2d& position,
                                double d_max, const Vector2d& centroid, const UncoveredBlocks* blocks,
                                NearestSearch& search) {
  NearestUncovered result;
  result.point = centroid;
  const Eigen::Vector2i start = grid.nearest_cell(position);
  const int x = start.x();
  const int y = start.y();
  const int max_ring = ring_count(d_max, grid.spacing);
  // Ring d in the paper's order: the first cell for which uncovered(i, j) holds becomes the result.
  auto scan_ring = [&](int d, auto&& uncovered) {
    auto hit = [&](int i, int j) {
      if (!uncovered(i, j)) return false;
      result.point = grid.point(i, j);
      result.found = true;
      result.cell = {i, j};
      return true;
    };
    for (int idx = 0; idx <= d; ++idx) {
      if (hit(x - d + idx, y - idx)) return true;
      if (hit(x + d - idx, y + idx)) return true;
    }
    for (int idx = 1; idx <= d - 1; ++idx) {
      if (hit(x - idx, y + d - idx)) return true;
      if (hit(x + d - idx, y - idx)) return true;
    }
    return false;
  };
  if (!blocks) {
    auto uncovered = [&](int i, int j) { return grid.contains(i, j) && q(i, j) < c_star; };
    for (int d = 1; d <= max_ring; ++d) {
      if (scan_ring(d, uncovered)) return result;
    }
    return result;
  }
  if (blocks->total() == 0) return result;
  // The first rings directly when the block index says an uncovered cell may lie within them: near an
  // uncovered region that is cheaper than bounding blocks. They are read from a box of the cells' uncovered
  // bits around the robot's cell (bit di + 12 of box[dj + 12] for cell (x + di, y + dj); cells off the grid are
  // covered), by scan_ring.
  constexpr int kDirectRings = 12;
  static_assert(2 * kDirectRings + 1 <= 32, "a row of the box is one 32-bit word");
  const int direct = std::min(kDirectRings, max_ring);
  if (blocks->any_uncovered(x - direct, x + direct, y - direct, y + direct)) {
    // Rows are read outwards, dj = 0, ±1, ±2, …; each gives the least ring of its uncovered cells from its least
    // |di| (the robot's column, else the nearest bits on either side; the own cell is never an answer). Once the
    // rows |dj| ≤ d are read, a ring ≤ d found is the first ring holding an uncovered cell (a farther row holds
    // only rings > d), and only that ring is scanned.
    std::uint32_t box[2 * kDirectRings + 1];
    const int i_first = std::max(0, x - kDirectRings);
    const int i_last = std::min(grid.nx - 1, x + kDirectRings);
    int first_ring = direct + 1;  // the least ring of an uncovered cell in the rows read, if ≤ direct
    auto read_row = [&](int dj) {
      std::uint32_t& bits = box[dj + kDirectRings];
      bits = 0;
      const int j = y + dj;
      if (j < 0 || j >= grid.ny || i_first > i_last) return;
      bits = q.window_bits(i_first, j, i_last - i_first + 1) << (i_first - (x - kDirectRings));
      const std::uint32_t right = bits >> (kDirectRings + 1);                       // di = 1, 2, …
      const std::uint32_t left = bits & ((std::uint32_t{1} << kDirectRings) - 1u);  // di = −1 at bit 11, …
      const int dy = std::abs(dj);
      if (dj != 0 && ((bits >> kDirectRings) & 1u) != 0) first_ring = std::min(first_ring, dy);  // di = 0
      if (right != 0) first_ring = std::min(first_ring, dy + __builtin_ctz(right) + 1);
      if (left != 0) first_ring = std::min(first_ring, dy + kDirectRings - (31 - __builtin_clz(left)));
    };
    auto uncovered_in_box = [&](int i, int j) {
      return ((box[j - y + kDirectRings] >> (i - x + kDirectRings)) & 1u) != 0;
    };
    for (int d = 0; d <= direct; ++d) {
      read_row(d);
      if (d > 0) read_row(-d);
      if (first_ring <= d) {
        scan_ring(first_ring, uncovered_in_box);  // finds it: the ring holds an uncovered cell
        return result;
      }
    }
  }
  // Farther out, the answer is the uncovered cell of least (ring, place in the ring's scan order) beyond
  // the direct rings. Only blocks holding uncovered cells can contain it, so visit those, nearest (least L1
  // bound) first, and stop when a block's bound exceeds the best ring found. Same cell as the ring scan.
  const int size = 1 << UncoveredBlocks::kShift;
  const int per_super = 1 << UncoveredBlocks::kSuperShift;
  const int super_size = size * per_super;
  auto l1_gap = [&](int lo_i, int hi_i, int lo_j, int hi_j) {
    return std::max({0, lo_i - x, x - hi_i}) + std::max({0, lo_j - y, y - hi_j});
  };
  // Place of offset (di, dj), |di| + |dj| = d ≥ 1, in scan_ring(d): the first loop alternates the edges
  // (−d + k, −k) and (d − k, k) for k = 0..d, the second (−k, d − k) and (d − k, −k) for k = 1..d − 1.
  auto place = [](int di, int dj, int d) -> std::int64_t {
    if (di <= 0 && dj <= 0) return 2 * static_cast<std::int64_t>(-dj);
    if (di >= 0 && dj >= 0) return 2 * static_cast<std::int64_t>(dj) + 1;
    if (dj > 0) return 2 * static_cast<std::int64_t>(d + 1) + 2 * static_cast<std::int64_t>(-di - 1);
    return 2 * static_cast<std::int64_t>(d + 1) + 2 * static_cast<std::int64_t>(-dj - 1) + 1;
  };
  const int min_ring = direct + 1;  // no uncovered cell lies in rings 1..direct
  // Any uncovered cell in a scanned ring bounds the answer's ring. The last answers of searches with this
  // NearestSearch (of any robot and map) are kept, and those still uncovered here usually bound it tightly, so
  // fewer blocks are collected. They are checked here, so only the search's speed depends on them, never its
  // answer.
  int ring_bound = max_ring;
  for (const Eigen::Vector2i& cell : search.recent) {
    const int i = cell.x();
    const int j = cell.y();
    if (!grid.contains(i, j) || !(q(i, j) < c_star)) continue;
    const int d = std::abs(i - x) + std::abs(j - y);
    if (d >= min_ring) ring_bound = std::min(ring_bound, d);  // the own cell (ring 0) is never an answer
  }
  int best_ring = ring_bound;
  std::int64_t best_place = 0;
  int best_i = -1;
  int best_j = -1;
  auto scan_block = [&](int bx, int by) {
    const int i_first = bx * size;
    const int i_last = std::min(grid.nx, i_first + size) - 1;
    for (int j = by * size; j < std::min(grid.ny, by * size + size); ++j) {
      const int dj = j - y;
      const int reach = best_ring - std::abs(dj);  // |di| ≤ reach keeps the ring ≤ best_ring
      if (reach < 0) continue;
      const int lo = std::max(i_first, x - reach);
      const int hi = std::min(i_last, x + reach);
      if (lo > hi) continue;
      q.for_each_run(lo, j, hi - lo + 1, [&](int i0, int, const double*, std::uint32_t below) {
        for_each_bit(below, [&](int c) {  // the uncovered cells
          const int di = i0 + c - x;
          const int d = std::abs(di) + std::abs(dj);
          if (d < min_ring || d > best_ring) return;
          const std::int64_t p = place(di, dj, d);
          if (best_i < 0 || d < best_ring || p < best_place) {
            best_ring = d;
            best_place = p;
            best_i = i0 + c;
            best_j = j;
          }
        });
      });
    }
  };
  // Super-blocks in Chebyshev rings around the robot's own: a super-block r rings out is at least
  // (r − 1)·64 cells away in L1, so the rings stop once that exceeds the best ring found.
  const int sx0 = std::clamp(x, 0, grid.nx - 1) / super_size;
  const int sy0 = std::clamp(y, 0, grid.ny - 1) / super_size;
  const int rings = std::max({sx0, blocks->supers_x() - 1 - sx0, sy0, blocks->supers_y() - 1 - sy0});
  std::vector<std::pair<int, int>>& candidates = search.candidates;  // (L1 bound, block index)
  candidates.clear();
  auto visit = [&](int sx, int sy) {
    if (sx < 0 || sy < 0 || sx >= blocks->supers_x() || sy >= blocks->supers_y()) return;
    if (blocks->super_count(sx, sy) == 0) return;
    const int bound = l1_gap(sx * super_size, std::min(grid.nx - 1, (sx + 1) * super_size - 1), sy * super_size,
                             std::min(grid.ny - 1, (sy + 1) * super_size - 1));
    if (bound > best_ring) return;
    for (int by = sy * per_super; by < std::min(blocks->blocks_y(), (sy + 1) * per_super); ++by) {
      // Only the block columns within best_ring of the robot in L1 can hold the answer.
      const int row_gap = std::max({0, by * size - y, y - std::min(grid.ny - 1, by * size + size - 1)});
      if (row_gap > best_ring) continue;
      const int budget = best_ring - row_gap;
      const int bx_lo = std::max(sx * per_super, std::max(0, x - budget) >> UncoveredBlocks::kShift);
      const int bx_hi = std::min({blocks->blocks_x(), (sx + 1) * per_super,
                                  (std::max(0, std::min(grid.nx - 1, x + budget)) >> UncoveredBlocks::kShift) + 1});
      for (int bx = bx_lo; bx < bx_hi; ++bx) {
        if (blocks->count(bx, by) == 0) continue;
        const int gap = l1_gap(bx * size, std::min(grid.nx - 1, bx * size + size - 1), by * size,
                               std::min(grid.ny - 1, by * size + size - 1));
        if (gap > best_ring) continue;
        // A block holding an uncovered cell has one within gap + 2·(size − 1), in a ring ≥ min_ring unless
        // it is the robot's own cell (ring 0, never scanned; only in the block with gap 0): a bound.
        if (gap > 0) best_ring = std::min(best_ring, gap + 2 * (size - 1));
        candidates.emplace_back(gap, bx + by * blocks->blocks_x());
      }
    }
  };
  for (int r = 0; r <= rings; ++r) {
    // Every block of ring r is at least (r − 1)·64 + 1 cells away.
    if (static_cast<long long>(std::max(0, r - 1)) * super_size >= best_ring) break;
    if (r == 0) {
      visit(sx0, sy0);
      continue;
    }
    for (int sx = sx0 - r; sx <= sx0 + r; ++sx) {
      visit(sx, sy0 - r);
      visit(sx, sy0 + r);
    }
    for (int sy = sy0 - r + 1; sy <= sy0 + r - 1; ++sy) {
      visit(sx0 - r, sy);
      visit(sx0 + r, sy);
    }
  }
  // best_ring was an upper bound on the answer's ring; scanning the candidate blocks gives the answer.
  best_ring = ring_bound;
  std::sort(candidates.begin(), candidates.end());
  for (const auto& [gap, block] : candidates) {
    if (gap > best_ring) break;
    scan_block(block % blocks->blocks_x(), block / blocks->blocks_x());
  }
  if (best_i >= 0) {
    result.point = grid.point(best_i, best_j);
    result.found = true;
    result.cell = {best_i, best_j};
    search.recent[static_cast<size_t>(search.recent_next)] = {best_i, best_j};
    search.recent_next = (search.recent_next + 1) % NearestSearch::kRecent;
  }
  return result;
}

// Exact Euclidean-nearest uncovered point: visit blocks in order of their least possible distance and
// stop once no unvisited block can hold a nearer (or equally near, lower-index) point.
template <class Values>
NearestUncovered euclidean_search(const GridGeometry& grid, const Values& q, double c_star, const Vector2d& position,
                                  double d_max, const Vector2d& centroid, const UncoveredBlocks* blocks,
                                  NearestSearch& search) {
  NearestUncovered result;
  result.point = centroid;
  const double limit_sq = d_max * d_max;
  double best_sq = std::numeric_limits<double>::infinity();
  int best_cell = -1;
  auto consider = [&](int i, int j) {
    const int cell = grid.index(i, j);
    if (!(q(i, j) < c_star)) return;
    const double d2 = (grid.point(i, j) - position).squaredNorm();
    if (d2 > limit_sq) return;
    if (d2 < best_sq || (d2 == best_sq && cell < best_cell)) {
      best_sq = d2;
      best_cell = cell;
    }
  };
  if (!blocks) {
    for (int j = 0; j < grid.ny; ++j)
      for (int i = 0; i < grid.nx; ++i) consider(i, j);
  } else {
    const int size = 1 << UncoveredBlocks::kShift;
    const int per_super = 1 << UncoveredBlocks::kSuperShift;
    const int super_size = size * per_super;
    // Least squared distance from the robot to the points of cells [i0, i1] × [j0, j1].
    auto gap_sq = [&](int i0, int i1, int j0, int j1) {
      const Vector2d lo = grid.point(i0, j0);
      const Vector2d hi = grid.point(std::min(grid.nx - 1, i1), std::min(grid.ny - 1, j1));
      return (lo - position).cwiseMax(position - hi).cwiseMax(Vector2d::Zero()).squaredNorm();
    };
    // A slack of a few ulps keeps ties between a bound and a point's distance safe.
    auto beyond = [&](double lower_sq) { return lower_sq > best_sq * (1.0 + 1e-12); };
    std::vector<std::pair<double, int>>& supers = search.supers;
    std::vector<std::pair<double, int>>& order = search.order;
    supers.clear();
    for (int sy = 0; sy < blocks->supers_y(); ++sy) {
      for (int sx = 0; sx < blocks->supers_x(); ++sx) {
        if (blocks->super_count(sx, sy) == 0) continue;
        const double lower_sq =
            gap_sq(sx * super_size, (sx + 1) * super_size - 1, sy * super_size, (sy + 1) * super_size - 1);
        if (lower_sq <= limit_sq) supers.emplace_back(lower_sq, sx + sy * blocks->supers_x());
      }
    }
    std::make_heap(supers.begin(), supers.end(), std::greater<>());
    while (!supers.empty()) {
      std::pop_heap(supers.begin(), supers.end(), std::greater<>());
      const auto [super_sq, super_index] = supers.back();
      supers.pop_back();
      if (beyond(super_sq)) break;
      const int sx = super_index % blocks->supers_x();
      const int sy = super_index / blocks->supers_x();
      order.clear();
      for (int by = sy * per_super; by < std::min(blocks->blocks_y(), (sy + 1) * per_super); ++by) {
        for (int bx = sx * per_super; bx < std::min(blocks->blocks_x(), (sx + 1) * per_super); ++bx) {
          if (blocks->count(bx, by) == 0) continue;
          const double lower_sq = gap_sq(bx * size, bx * size + size - 1, by * size, by * size + size - 1);
          if (lower_sq <= limit_sq) order.emplace_back(lower_sq, bx + by * blocks->blocks_x());
        }
      }
      std::sort(order.begin(), order.end());
      for (const auto& [lower_sq, block] : order) {
        if (beyond(lower_sq)) break;
        const int bx = block % blocks->blocks_x();
        const int by = block / blocks->blocks_x();
        for (int j = by * size; j < std::min(grid.ny, by * size + size); ++j)
          for (int i = bx * size; i < std::min(grid.nx, bx * size + size); ++i) consider(i, j);
      }
    }
  }
  if (best_cell >= 0) {
    result.found = true;
    result.cell = {best_cell % grid.nx, best_cell / grid.nx};
    result.point = grid.point(result.cell.x(), result.cell.y());
  }
  return result;
}

template <class Values>
Vector2d direction(const GridGeometry& grid, const Values& q, double c_star, const Vector2d& position, double peak,
                   double sensing_radius, const UncoveredBlocks* blocks, const GridGeometry::Disk* disk = nullptr) {
  if (blocks) {
    // h′(C* − Q) = 0 on covered cells: a disk without uncovered cells contributes nothing.
    const Eigen::Vector2i lo = grid.nearest_cell(position - Vector2d::Constant(sensing_radius));
    const Eigen::Vector2i hi = grid.nearest_cell(position + Vector2d::Constant(sensing_radius));
    if (!blocks->any_uncovered(lo.x() - 1, hi.x() + 1, lo.y() - 1, hi.y() + 1)) return Vector2d::Zero();
  }
  const double r2 = sensing_radius * sensing_radius;
  const double slope = -2.0 * peak / (r2 * r2);  // dS/dp = slope·(R̃² − p) inside the disk (sensing_derivative)
  double sum_x = 0.0;
  double sum_y = 0.0;
  grid.for_each_row_in_disk(disk, position, sensing_radius, [&](const GridGeometry::DiskRow& r) {
    // h′(C* − Q) = 0 on covered cells, so only the uncovered ones are visited (in order: the same sum).
    q.for_each_run(r.i_lo, r.j, r.i_hi - r.i_lo + 1, [&](int i0, int, const double* values, std::uint32_t below) {
      for_each_bit(below, [&](int c) {
        const double z = c_star - values[c];
        const double dx = r.dx(i0 + c);
        const double m = r2 - (r.dx2(i0 + c) + r.dy2);
        // (x_i − p̃) = −(dx, dy); h′(z) = 3z², coverage_penalty_derivative
        const double scale = 3.0 * z * z * (slope * m);
        sum_x -= scale * dx;
        sum_y -= scale * r.dy;
      });
    });
  });
  return 2.0 * grid.cell_area() * Vector2d(sum_x, sum_y);
}

template <class Values>
NearestUncovered nearest(const GridGeometry& grid, const Values& q, double c_star, const Vector2d& position,
                         double d_max, const Vector2d& centroid, NearestUncoveredMethod method,
                         const UncoveredBlocks* blocks, NearestSearch& search) {
  if (method == NearestUncoveredMethod::kEuclidean) {
    return euclidean_search(grid, q, c_star, position, d_max, centroid, blocks, search);
  }
  return diamond_search(grid, q, c_star, position, d_max, centroid, blocks, search);
}

// The values are the grid's: nx × ny.
void demand_grid_values(const GridGeometry& grid, const GridValues& values) {
  COPULACOV_DEMAND(values.rows() == grid.nx && values.cols() == grid.ny,
                   "values of " + std::to_string(values.rows()) + " x " + std::to_string(values.cols()) +
                       " points for a grid of " + std::to_string(grid.nx) + " x " + std::to_string(grid.ny));
}

}  // namespace

void add_sensing(const GridGeometry& grid, GridValues& values, const Vector2d& position, double peak,
                 double sensing_radius, double dt) {
  demand_grid_values(grid, values);
  double* q = values.data();
  grid.for_each_in_disk(position, sensing_radius, [&](int cell, double d2, double, double) {
    q[cell] += dt * sensing(d2, peak, sensing_radius);
  });
}

double coverage_error(const GridGeometry& grid, const GridValues& values, double c_star) {
  demand_grid_values(grid, values);
  double sum = 0.0;
  for (int cell = 0; cell < grid.cells(); ++cell) sum += coverage_penalty(c_star - values.data()[cell]);
  return sum * grid.cell_area();
}

double initial_coverage_error(const GridGeometry& grid, double c_star) {
  return grid.cells() * coverage_penalty(c_star) * grid.cell_area();
}

Vector2d coverage_direction(const GridGeometry& grid, const GridValues& values, double c_star, const Vector2d& position,
                            double peak, double sensing_radius, const UncoveredBlocks* blocks) {
  demand_grid_values(grid, values);
  return direction(grid, FlatValues{values.data(), grid.nx, c_star}, c_star, position, peak, sensing_radius, blocks);
}

Vector2d coverage_direction(const CoverageMap& map, const Vector2d& position, double peak, double sensing_radius,
                            const GridGeometry::Disk* disk) {
  return direction(map.grid(), map.chunks(), map.c_star(), position, peak, sensing_radius, &map.blocks(), disk);
}

NearestUncovered find_nearest_uncovered(const GridGeometry& grid, const GridValues& values, double c_star,
                                        const Vector2d& position, double d_max, const Vector2d& centroid,
                                        NearestUncoveredMethod method, const UncoveredBlocks* blocks) {
  demand_grid_values(grid, values);
  NearestSearch search;
  return nearest(grid, FlatValues{values.data(), grid.nx, c_star}, c_star, position, d_max, centroid, method, blocks,
                 search);
}

NearestUncovered find_nearest_uncovered(const CoverageMap& map, const Vector2d& position, double d_max,
                                        const Vector2d& centroid, NearestUncoveredMethod method,
                                        NearestSearch& search) {
  return nearest(map.grid(), map.chunks(), map.c_star(), position, d_max, centroid, method, &map.blocks(), search);
}

NearestUncovered find_nearest_uncovered(const CoverageMap& map, const Vector2d& position, double d_max,
                                        const Vector2d& centroid, NearestUncoveredMethod method) {
  NearestSearch search;
  return find_nearest_uncovered(map, position, d_max, centroid, method, search);
}

CoverageArithmetic::CoverageArithmetic(double c_star) : c_star_(c_star) {
  if (!(c_star > 0.0) || !std::isfinite(c_star)) throw InputError("C* must be a finite number > 0");
  int exponent = 0;
  std::frexp(c_star, &exponent);  // c_star < 2^exponent
  quantum_ = std::ldexp(1.0, exponent - 40);
  cap_ = std::ceil(c_star / quantum_) * quantum_;  // c_star/q < 2^40: exact
  magic_ = 1.5 * std::ldexp(quantum_, 52);
}

void CoverageArithmetic::add_increments(const GridGeometry::DiskRow& r, int i0, int n, double r2, double scale,
                                        double* sums) const {
  add_row<false, false, true>(r, i0, n, r2, scale, nullptr, sums);
}

ChunkedValues::ChunkedValues(int nx, int ny, double fill, double threshold)
    : nx_(nx), tiles_x_(static_cast<std::size_t>((nx + kTile - 1) >> kTileShift)) {
  const auto t = std::make_shared<Tile>();
  std::fill(std::begin(t->values), std::end(t->values), fill);
  std::fill(std::begin(t->below), std::end(t->below), fill < threshold ? ~std::uint32_t{0} : 0u);
  tiles_.assign(tiles_x_ * static_cast<std::size_t>((ny + kTile - 1) >> kTileShift), t);  // one shared tile to start
}

CoverageMap::CoverageMap(const GridGeometry& grid, double c_star)
    : grid_(grid),
      c_star_(c_star),
      values_(grid.nx, grid.ny, 0.0, c_star),
      blocks_(UncoveredBlocks::uniform(grid, 0.0 < c_star)) {
  inverse_c_star_ = 1.0 / c_star;
  penalty_sum_ = static_cast<Int128>(penalty_fixed(0.0)) * grid.cells();
}

GridValues CoverageMap::values() const {
  GridValues out(grid_.nx, grid_.ny);
  for (int j = 0; j < grid_.ny; ++j) {
    values_.for_each_run(0, j, grid_.nx, [&](int i0, int count, const double* q, std::uint32_t) {
      std::copy(q, q + count, out.data() + grid_.index(i0, j));
    });
  }
  return out;
}

void CoverageMap::add_run(int i_lo, int j, int count, const double* increments, double cap) {
  values_.for_each_run(i_lo, j, count, [&](int i0, int n, const double*, std::uint32_t) {
    add_tile_run(i0, j, n, increments + (i0 - i_lo), cap);
  });
}

void CoverageMap::add_to_uncovered(int i_lo, int j, std::uint32_t uncovered, const double* inc, double cap) {
  // Nothing to write (zero increments): a tile shared with other maps stays shared.
  const ChunkedValues::Run out = values_.writable_run_unless(i_lo, j, [&](const double*) {
    for (std::uint32_t b = uncovered; b != 0; b &= b - 1) {
      if (inc[__builtin_ctz(b)] > 0.0) return false;
    }
    return true;
  });
  if (out.values == nullptr) return;
  // Σ penalty_fixed(old) − penalty_fixed(new): each term is ≥ 0 (a value only grows here, and penalty_fixed
  // is monotone in it, rounding included), so the sum is unsigned and needs no sign extension.
  __extension__ using Unsigned128 = unsigned __int128;
  Unsigned128 removed = 0;
  // penalty_fixed of the old and the new value side by side (the same operations on two lanes).
  using Pair = double __attribute__((vector_size(16)));
  const Pair c_star = {c_star_, c_star_};
  const Pair inverse = {inverse_c_star_, inverse_c_star_};
  const Pair unit = {0x1p62, 0x1p62};
  const Pair zero = {0.0, 0.0};
  for_each_bit(uncovered, [&](int c) {
    const double old = out.values[c];
    const double value = std::min(old + inc[c], cap);
    out.values[c] = value;
    const Pair both = {old, value};
    Pair r = (c_star - both) * inverse;
    r = zero < r ? r : zero;
    const Pair fixed = r * r * r * unit;
    removed += static_cast<std::uint64_t>(static_cast<std::int64_t>(fixed[0]) - static_cast<std::int64_t>(fixed[1]));
    if (!(value < c_star_)) {
      out.set_below(c, false);
      blocks_.add(grid_.index(i_lo + c, j), -1);
    }
  });
  penalty_sum_ -= static_cast<Int128>(removed);
}

double CoverageMap::error() const {
  if (blocks_.total() == 0) return 0.0;  // every h(C* − Q) term is exactly zero
  return static_cast<double>(penalty_sum_) * 0x1p-62 * coverage_penalty(c_star_) * grid_.cell_area();
}

}  // namespace copulacov
