#pragma once
/// @file
/// Internal: Q values stored in 32 × 32-cell tiles, copy-on-write with one uncovered bit per cell (ChunkedValues),
/// or in one array (TiledValues). Not installed.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "copulacov/grid.hpp"

namespace copulacov {

/// Q values of an nx × ny grid in copy-on-write square tiles of 32 × 32 cells: copying a map copies tile
/// pointers, and a tile is duplicated only when one of its sharers first writes to it. Robots whose views
/// separate (the simulator's TeamMaps) therefore share every tile neither has sensed since, and a split costs
/// a pointer table, not a grid. A sensing disk lies in a few tiles (one to four for a disk up to 32 cells
/// across), so a write after a split duplicates little, and each of its rows is one or two runs of
/// consecutive values.
///
/// Each tile also keeps one bit per cell, set while the cell's value is below the map's threshold (C*: the
/// cell is uncovered), so the kernels visit only uncovered cells of a mostly covered disk. Writes go through
/// a Run, whose writer keeps the bits (CoverageMap does).
class ChunkedValues {
 public:
  static constexpr int kTileShift = 5;
  static constexpr int kTile = 1 << kTileShift;  ///< cells along a tile's side
  static constexpr int kTileCells = kTile * kTile;
  static constexpr std::size_t kChunkBytes = kTileCells * sizeof(double);
  static_assert(kTile <= 32, "a tile row's bits are one 32-bit word");
  /// Bits 0..n−1 set (n ≤ kTile).
  static std::uint32_t low_bits(int n) { return n >= 32 ? ~std::uint32_t{0} : (std::uint32_t{1} << n) - 1u; }

  ChunkedValues() = default;
  /// Every cell `fill`; the bits say fill < threshold.
  ChunkedValues(int nx, int ny, double fill, double threshold);

  /// Q at grid point (i, j).
  double operator()(int i, int j) const { return tile(i, j)->values[tile_offset(i, j)]; }
  /// Q at cell index i + j·nx.
  double operator[](int cell) const { return (*this)(cell % nx_, cell / nx_); }
  /// Calls f(i0, n, values, below) over the cells (i, j), i_lo ≤ i < i_lo + count, of row j, once per tile they
  /// lie in (so n ≤ kTile), with values[c] the value of cell (i0 + c, j) and bit c of `below` its bit.
  template <class F>
  void for_each_run(int i_lo, int j, int count, F&& f) const {
    split_at_tiles(i_lo, count, [&](int i, int n) {
      const Tile* t = tile(i, j);
      f(i, n, static_cast<const double*>(t->values + tile_offset(i, j)), bits_of(t, i, j, n));
    });
  }
  /// The bits of cells (i, j), i_lo ≤ i < i_lo + count (any count), are all clear.
  bool none_below(int i_lo, int j, int count) const {
    bool none = true;
    split_at_tiles(i_lo, count, [&](int i, int n) { none = none && below_bits(i, j, n) == 0; });
    return none;
  }
  /// The bits of cells (i, j) .. (i + n − 1, j), within one tile row, as bits 0..n−1.
  std::uint32_t below_bits(int i, int j, int n) const { return bits_of(tile(i, j), i, j, n); }
  /// The same for any n ≤ kTile cells of the grid's row j, which may lie in two tiles: both tiles' words at once.
  std::uint32_t window_bits(int i, int j, int n) const {
    const int offset = i & (kTile - 1);
    std::uint64_t word = tile(i, j)->below[j & (kTile - 1)];
    if (offset + n > kTile) word |= std::uint64_t{tile(i + kTile, j)->below[j & (kTile - 1)]} << kTile;
    return static_cast<std::uint32_t>(word >> offset) & low_bits(n);
  }
  /// Where cell (i, j) lies within its tile.
  static int tile_offset(int i, int j) { return (i & (kTile - 1)) + ((j & (kTile - 1)) << kTileShift); }
  /// Calls f(i0, n) for the pieces of columns [i_lo, i_lo + count) that lie in one tile column each.
  template <class F>
  static void split_at_tiles(int i_lo, int count, F&& f) {
    int i = i_lo;
    while (count > 0) {
      const int n = std::min(count, kTile - (i & (kTile - 1)));
      f(i, n);
      i += n;
      count -= n;
    }
  }
  /// Writable cells (i, j), (i + 1, j), … of one tile row: values[c] is cell (i + c, j), and its bit is bit
  /// `shift` + c of *below, which the writer keeps.
  struct Run {
    double* values;
    std::uint32_t* below;
    int shift;
    void set_below(int c, bool is_below) const {
      const std::uint32_t bit = std::uint32_t{1} << (shift + c);
      *below = is_below ? (*below | bit) : (*below & ~bit);
    }
  };
  /// The run at cell (i, j), first duplicating its tile if another map shares it.
  Run writable_run(int i, int j) { return run_in(writable_tile(i, j), i, j); }
  /// The same, except that a shared tile stays shared (and a Run with null `values` is returned) when
  /// unchanged(values) says the caller would not change the run.
  template <class P>
  Run writable_run_unless(int i, int j, P&& unchanged) {
    std::shared_ptr<Tile>& t = tiles_[tile_index(i, j)];
    if (t.use_count() != 1) {
      if (unchanged(static_cast<const double*>(t->values + tile_offset(i, j)))) return {nullptr, nullptr, 0};
      t = std::make_shared<Tile>(*t);
    }
    return run_in(t.get(), i, j);
  }
  /// Adds the addresses of this map's tiles to `chunks` (to count storage shared between maps once).
  template <class Set>
  void collect(Set& chunks) const {
    for (const auto& t : tiles_) chunks.insert(t.get());
  }

 private:
  struct Tile {
    double values[kTileCells];
    std::uint32_t below[kTile];  // bit i of below[j]: cell (i, j) of the tile is below the threshold
  };
  static std::uint32_t bits_of(const Tile* t, int i, int j, int n) {
    return (t->below[j & (kTile - 1)] >> (i & (kTile - 1))) & low_bits(n);
  }
  static Run run_in(Tile* t, int i, int j) {
    return {t->values + tile_offset(i, j), t->below + (j & (kTile - 1)), i & (kTile - 1)};
  }
  std::size_t tile_index(int i, int j) const {
    return static_cast<std::size_t>(i >> kTileShift) + static_cast<std::size_t>(j >> kTileShift) * tiles_x_;
  }
  const Tile* tile(int i, int j) const { return tiles_[tile_index(i, j)].get(); }
  Tile* writable_tile(int i, int j) {
    std::shared_ptr<Tile>& t = tiles_[tile_index(i, j)];
    if (t.use_count() != 1) t = std::make_shared<Tile>(*t);
    return t.get();
  }
  int nx_ = 0;
  std::size_t tiles_x_ = 0;
  std::vector<std::shared_ptr<Tile>> tiles_;
};

/// Values of an nx × ny grid stored tile by tile like ChunkedValues (32 × 32 cells a tile), in one array and
/// without sharing: a sensing disk's rows are short runs in a few pages, as in the views.
class TiledValues {
 public:
  TiledValues() = default;
  TiledValues(int nx, int ny, double fill)
      : nx_(nx),
        ny_(ny),
        tiles_x_((nx + ChunkedValues::kTile - 1) >> ChunkedValues::kTileShift),
        values_(static_cast<std::size_t>(tiles_x_) *
                    static_cast<std::size_t>((ny + ChunkedValues::kTile - 1) >> ChunkedValues::kTileShift) *
                    ChunkedValues::kTileCells,
                fill) {}
  /// Calls f(i0, n, values) like ChunkedValues::for_each_run, with writable values.
  template <class F>
  void for_each_run(int i_lo, int j, int count, F&& f) {
    ChunkedValues::split_at_tiles(i_lo, count, [&](int i, int n) { f(i, n, values_.data() + index(i, j)); });
  }
  /// The grid as a GridValues (a copy).
  GridValues values() const {
    GridValues out(nx_, ny_);
    for (int j = 0; j < ny_; ++j)
      for (int i = 0; i < nx_; ++i) out(i, j) = values_[index(i, j)];
    return out;
  }

 private:
  std::size_t index(int i, int j) const {
    const int tile = (i >> ChunkedValues::kTileShift) + (j >> ChunkedValues::kTileShift) * tiles_x_;
    return static_cast<std::size_t>(tile) * ChunkedValues::kTileCells +
           static_cast<std::size_t>(ChunkedValues::tile_offset(i, j));
  }
  int nx_ = 0;
  int ny_ = 0;
  int tiles_x_ = 0;
  std::vector<double> values_;
};

}  // namespace copulacov
