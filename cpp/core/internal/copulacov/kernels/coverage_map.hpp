#pragma once
/// @file
/// Internal: one robot's map Q_i on tiles, with its coverage error (29) kept exact and its uncovered-cell index, and
/// the coverage direction (35) and nearest-uncovered search (Algorithm 1) on it. Not installed.

#include <cstdint>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/tiles.hpp"
#include "copulacov/kernels/uncovered_blocks.hpp"

namespace copulacov {

/// One robot's map Q_i with its coverage error and uncovered-cell index kept up to date cell by cell.
/// Copies share storage until written (ChunkedValues).
class CoverageMap {
 public:
  CoverageMap() = default;
  CoverageMap(const GridGeometry& grid, double c_star);

  const GridGeometry& grid() const { return grid_; }
  double c_star() const { return c_star_; }
  /// Q as a grid (a copy).
  GridValues values() const;
  const ChunkedValues& chunks() const { return values_; }
  double value(int cell) const { return values_[cell]; }
  /// Sets one cell, updating the error and the uncovered index.
  void set(int cell, double value) {
    const int i = cell % grid_.nx;
    const int j = cell / grid_.nx;
    const double old = values_(i, j);
    if (old == value) return;
    const ChunkedValues::Run run = values_.writable_run(i, j);
    run.values[0] = value;
    // Covered before and after (the common case: coverage only grows): error and index are unchanged.
    if (old >= c_star_ && value >= c_star_) return;
    const bool was_uncovered = old < c_star_;
    const bool is_uncovered = value < c_star_;
    run.set_below(0, is_uncovered);
    if (was_uncovered != is_uncovered) blocks_.add(cell, is_uncovered ? 1 : -1);
    penalty_sum_ += penalty_fixed(value) - penalty_fixed(old);
  }
  /// Adds increments[c] to cell (i_lo + c, j) for 0 ≤ c < count, saturating at `cap` (the least multiple of the
  /// quantum not below C*); covered cells (Q ≥ C*, hence Q ≥ cap when quantized) stay as they are. For
  /// quantized values the same as set(cell, min(value + increment, cap)) cell by cell.
  void add_run(int i_lo, int j, int count, const double* increments, double cap);
  /// add_run for a run of for_each_run (within one tile).
  void add_tile_run(int i_lo, int j, int count, const double* increments, double cap) {
    const std::uint32_t uncovered = values_.below_bits(i_lo, j, count);
    if (uncovered != 0) add_to_uncovered(i_lo, j, uncovered, increments, cap);  // covered cells stay as they are
  }
  /// Coverage error (29) of this map.
  double error() const;
  int uncovered_cells() const { return blocks_.total(); }
  const UncoveredBlocks& blocks() const { return blocks_; }

 private:
  GridGeometry grid_;
  double c_star_ = 1.0;
  ChunkedValues values_;
  UncoveredBlocks blocks_;
  // add_tile_run for its cells with bits set in `uncovered`.
  void add_to_uncovered(int i_lo, int j, std::uint32_t uncovered, const double* increments, double cap);
  // h(C* − Q)/C*³ of one cell in fixed point (units of 2⁻⁶²). Integer sums are exact and associative, so
  // the running error is a pure function of the map's values, whatever order the cells were updated in
  // (the simulator and a robot node that receives the same cells agree to the last bit).
  std::int64_t penalty_fixed(double value) const {
    const double r = (c_star_ - value) * inverse_c_star_;
    return r > 0.0 ? static_cast<std::int64_t>(r * r * r * 0x1p62) : 0;
  }
  double inverse_c_star_ = 1.0;
  __extension__ using Int128 = __int128;
  Int128 penalty_sum_ = 0;
};

/// The same on a robot's map, with its uncovered-cell index, reusing `search`.
NearestUncovered find_nearest_uncovered(const CoverageMap& map, const Vector2d& position, double d_max,
                                        const Vector2d& centroid, NearestUncoveredMethod method, NearestSearch& search);
/// The same with a search of its own.
NearestUncovered find_nearest_uncovered(const CoverageMap& map, const Vector2d& position, double d_max,
                                        const Vector2d& centroid, NearestUncoveredMethod method);
/// The same on a robot's map, with its uncovered-cell index. `disk`, if given and the enumeration of this sensing
/// disk (GridGeometry::Disk::is), saves enumerating it again.
Vector2d coverage_direction(const CoverageMap& map, const Vector2d& position, double peak, double sensing_radius,
                            const GridGeometry::Disk* disk = nullptr);

}  // namespace copulacov
