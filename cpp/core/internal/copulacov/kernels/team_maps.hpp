#pragma once
/// @file
/// Internal: per-robot coverage maps and their fusion over the communication graph (SPEC §4 [R11]): a robot
/// node's layers (RobotMaps) and the simulator's versioned views of the whole team (TeamMaps). Not installed.

#include <cstdint>
#include <memory>
#include <vector>

#include "copulacov/communication.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_arithmetic.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/tiles.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

/// One robot's view of the team's coverage, as a robot node holds it: a copy L[k] of every robot k's own
/// cumulative sensing and Q = min(Σ_k L[k], cap) in the exact arithmetic of CoverageArithmetic, so Q is the
/// same number wherever and in whatever order it is computed (in the simulator and in a robot node). Each
/// layer carries a version: the number of robot k's sensing steps it includes. The robot's own layer is
/// exact; the others are the freshest copies received.
class RobotMaps {
 public:
  RobotMaps(const GridGeometry& grid, double c_star, int robots);

  int robots() const { return static_cast<int>(layers_.size()); }
  const CoverageArithmetic& arithmetic() const { return arithmetic_; }
  /// Adds dt·S (27) of robot k at `position` to layer k (28) and bumps its version. Calls
  /// on_cell(cell) for every cell of the sensing disk.
  template <class F>
  void add_sensing(int k, const Vector2d& position, const SensorModel& sensor, double dt_s, F&& on_cell) {
    double* own = layers_[static_cast<size_t>(k)].data();
    arithmetic_.for_each_increment(map_.grid(), position, sensor, dt_s, [&](int cell, double increment) {
      set_layer_cell(k, cell, arithmetic_.add(own[cell], increment));
      on_cell(cell);
    });
    versions_[static_cast<size_t>(k)] += 1;
  }
  void add_sensing(int k, const Vector2d& position, const SensorModel& sensor, double dt_s) {
    add_sensing(k, position, sensor, dt_s, [](int) {});
  }
  /// Sets L[k] at one cell (from a fresher copy; the value is first quantized), keeping Q, its error and
  /// index current. O(1): the sum of the layers changes by exactly the difference.
  void set_layer_cell(int k, int cell, double value) {
    double& slot = layers_[static_cast<size_t>(k)].data()[cell];
    value = arithmetic_.quantize(value);
    if (slot == value) return;
    double& total = sum_.data()[cell];
    total += value - slot;
    slot = value;
    map_.set(cell, std::min(total, arithmetic_.cap()));
  }
  void set_version(int k, std::int64_t version) { versions_[static_cast<size_t>(k)] = version; }
  /// Merges a received copy of layer k's cells by element-wise maximum, the freshest copy (SPEC [R11]): each
  /// value is quantized, and a cell whose copy is larger is set and reported to on_changed(cell). Returns the
  /// number of cells changed.
  template <class F>
  int merge_layer_cells(int k, const std::vector<int>& cells, const std::vector<double>& values, F&& on_changed) {
    const double* own = layers_[static_cast<size_t>(k)].data();
    int changed = 0;
    for (size_t i = 0; i < cells.size(); ++i) {
      const double value = arithmetic_.quantize(values[i]);
      if (value > own[cells[i]]) {
        set_layer_cell(k, cells[i], value);
        on_changed(cells[i]);
        ++changed;
      }
    }
    return changed;
  }

  const GridValues& layer(int k) const { return layers_[static_cast<size_t>(k)]; }
  std::int64_t version(int k) const { return versions_[static_cast<size_t>(k)]; }
  /// Q with its coverage error and uncovered index.
  const CoverageMap& map() const { return map_; }

 private:
  CoverageArithmetic arithmetic_;
  std::vector<GridValues> layers_;
  std::vector<std::int64_t> versions_;
  GridValues sum_;  // Σ_k L[k], exact
  CoverageMap map_;
};

/// The team's maps in the in-process simulator (SPEC §4 [R11]), compactly: a view holds Q_i and, per robot k,
/// the version of k's layer it includes, but not the layers themselves. Own layers only grow, so the
/// element-wise maximum of two copies of layer k is the fresher one, and merging a group means adding to a
/// view the increments of robot k's steps it lacks, recomputed from k's recorded positions (the same numbers
/// robot k added, by CoverageArithmetic) and summed per cell along stretches of k's path, so a cell that
/// stayed under k's disk for many steps is written once. Merging is therefore commutative, associative and idempotent,
/// and nothing is counted twice; Q_i equals min(Σ_k L[i,k], cap) of a node's RobotMaps exactly.
///
/// Robots that merged hold identical views, so they share one until their group splits: a group that stays
/// together costs one sensing disk per member per step. A split copies the view's tile pointers only
/// (copy-on-write, ChunkedValues), so memory is the tiles some view wrote since it separated from the
/// others: it grows with the area the robots sensed apart, never with robots² grids, and at worst one grid
/// per robot.
class TeamMaps {
 public:
  TeamMaps(const GridGeometry& grid, double c_star, std::vector<SensorModel> sensors);
  /// Copies are independent of the original (the shared views are duplicated, their sharing kept).
  TeamMaps(const TeamMaps& other);
  TeamMaps& operator=(const TeamMaps& other);
  TeamMaps(TeamMaps&&) = default;
  TeamMaps& operator=(TeamMaps&&) = default;

  int robots() const { return static_cast<int>(sensors_.size()); }
  const GridGeometry& grid() const { return grid_; }
  const CoverageArithmetic& arithmetic() const { return arithmetic_; }
  /// Every robot adds dt·S (27) at its position to its own layer (28), positions at the start of the step.
  /// Takes effect with the following share() (call it even with no groups). `disks`, if given, holds robot
  /// k's sensing disk at disks[k] (GridGeometry::make_disk, used where Disk::is this disk) and must stay
  /// unchanged until then. `sensing`, if given, marks the robots that sense this step; the others sense for
  /// 0 s (a robot that motion capture did not track in a frame credits nothing, docs/uncertainty.md).
  void sense(const std::vector<Vector2d>& positions, double dt_s,
             const std::vector<GridGeometry::Disk>* disks = nullptr,
             const std::vector<std::uint8_t>* sensing = nullptr);
  /// Applies the sensing of the last sense() and merges the views within each group (SPEC §4).
  void share(const std::vector<std::vector<int>>& groups);

  /// Q_i, robot i's view of the coverage.
  const CoverageMap& robot_map(int i) const { return view(i).map; }
  /// Robots i and j currently share one view (they merged and have not separated since).
  bool same_view(int i, int j) const { return views_[static_cast<size_t>(i)] == views_[static_cast<size_t>(j)]; }
  /// Distinct views held now.
  int distinct_views() const;
  /// Bytes of coverage values held, every tile counted once however many views share it.
  std::size_t map_bytes() const;
  /// The true union coverage Σ_k own_k (SPEC §5), unsaturated, accumulated step by step in robot order.
  GridValues union_values() const;
  int union_uncovered_cells() const { return union_uncovered_; }
  /// The share of grid points the union covers (Σ_k own_k ≥ C*), as the record's covered_fraction (SPEC §5).
  double union_covered_fraction() const {
    return 1.0 - static_cast<double>(union_uncovered_) / static_cast<double>(grid().cells());
  }
  /// Robot k's sensing steps included in L[i,k].
  std::int64_t version(int i, int k) const { return view(i).versions[static_cast<size_t>(k)]; }
  std::int64_t steps() const { return steps_; }

 private:
  struct View {
    CoverageMap map;
    std::vector<std::int64_t> versions;
  };
  const View& view(int i) const { return *views_[static_cast<size_t>(i)]; }
  // Adds robot k's increments of its steps [from, to) to `destination`.
  void replay(View& destination, int k, std::int64_t from, std::int64_t to);

  GridGeometry grid_;
  CoverageArithmetic arithmetic_;
  std::vector<SensorModel> sensors_;
  std::vector<std::shared_ptr<View>> views_;  // robot → its view (shared within a merged group)
  TiledValues union_;  // tiled like the views: a sensing disk's rows are a few short runs in a few pages
  int union_uncovered_ = 0;
  struct Sensed {
    Vector2d position;
    double dt_s;
  };
  std::vector<std::vector<Sensed>> sensed_;  // sensed_[k][s]: robot k's position and dt at its step s
  std::vector<Vector2d> pending_;            // positions of the sense() not yet applied
  const std::vector<GridGeometry::Disk>* pending_disks_ = nullptr;  // and their disks, if given
  std::vector<double> pending_dt_s_;                                // per robot
  std::int64_t steps_ = 0;
  // share()'s scratch, reused from step to step (not copied).
  std::vector<int> group_of_;
  std::vector<std::shared_ptr<View>> next_;
  std::vector<std::shared_ptr<View>> distinct_;
  std::vector<std::int64_t> freshest_;
  // replay()'s: a window of per-cell sums (zero outside a stretch being summed), and per window row the columns
  // written (lo > hi: none).
  std::vector<double> replay_sums_;
  std::vector<int> replay_row_lo_;
  std::vector<int> replay_row_hi_;
};

}  // namespace copulacov
