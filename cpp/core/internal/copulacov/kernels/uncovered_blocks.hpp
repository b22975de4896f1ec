#pragma once
/// @file
/// Internal: the uncovered-cell index of a map, which lets searches and sums skip covered regions. Not installed.

#include <vector>

#include "copulacov/grid.hpp"

namespace copulacov {

/// Counts of uncovered cells (Q < C*) per 8×8 block and per 64×64 super-block, so a search skips covered
/// regions at two scales (a large, mostly covered grid costs a few super-blocks, not every block). Purely an
/// accelerator: searches return the same cell with or without it.
class UncoveredBlocks {
 public:
  static constexpr int kShift = 3;       // 8×8 cells per block
  static constexpr int kSuperShift = 3;  // 8×8 blocks per super-block
  UncoveredBlocks() = default;
  UncoveredBlocks(const GridGeometry& grid, const GridValues& values, double c_star);
  /// The index of a map whose every cell is uncovered (or, with `uncovered` false, covered), without a map to
  /// scan: the same counts as from such a map.
  static UncoveredBlocks uniform(const GridGeometry& grid, bool uncovered);
  void add(int cell, int delta) {
    const int i = cell % nx_;
    const int j = cell / nx_;
    counts_[(i >> kShift) + (j >> kShift) * bx_] += delta;
    super_counts_[(i >> (kShift + kSuperShift)) + (j >> (kShift + kSuperShift)) * sx_] += delta;
    total_ += delta;
  }
  int total() const { return total_; }
  int blocks_x() const { return bx_; }
  int blocks_y() const { return by_; }
  int count(int bx, int by) const { return counts_[bx + by * bx_]; }
  int supers_x() const { return sx_; }
  int supers_y() const { return sy_; }
  int super_count(int sx, int sy) const { return super_counts_[sx + sy * sx_]; }
  /// Whether any cell (i, j) with i_lo ≤ i ≤ i_hi, j_lo ≤ j ≤ j_hi (clipped to the grid) may be uncovered.
  bool any_uncovered(int i_lo, int i_hi, int j_lo, int j_hi) const;

 private:
  explicit UncoveredBlocks(const GridGeometry& grid);  // sized for the grid, every count zero
  int nx_ = 0;
  int bx_ = 0;
  int by_ = 0;
  int sx_ = 0;
  int sy_ = 0;
  int total_ = 0;
  std::vector<int> counts_;
  std::vector<int> super_counts_;
};

}  // namespace copulacov
