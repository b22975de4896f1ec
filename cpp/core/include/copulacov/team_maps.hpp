#pragma once
/// @file
/// Per-robot coverage maps and their fusion over the communication graph (SPEC §4 [R11]).

#include <cstdint>
#include <vector>

#include "copulacov/coverage_grid.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

/// Sensing model of one robot (27).
struct SensorModel {
  double peak = 1.0;      ///< M_i
  double radius_m = 1.0;  ///< R̃_i
};

/// Groups of robots that merge maps this step, from the link adjacency and the `map_sharing` option.
/// Only groups of two or more robots are returned.
std::vector<std::vector<int>> sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option);

/// Connected components of an undirected graph given as neighbour lists (every component, singletons too).
std::vector<std::vector<int>> connected_components(const std::vector<std::vector<int>>& neighbours);

/// Robot i's maps: a copy L[i,k] of every robot k's own cumulative sensing, L[i,i] exact, and
/// Q_i = Σ_k L[i,k] summed in the order k = 0..N−1 (so Q_i is the same function of the layers wherever it
/// is computed: in the simulator and in a robot node). Each layer carries a version: the number of robot k's
/// sensing steps it includes.
class RobotMaps {
 public:
  RobotMaps(const GridGeometry& grid, double c_star, int robots, int self);
  RobotMaps(const RobotMaps& other);
  RobotMaps& operator=(const RobotMaps& other);

  int self() const { return self_; }
  int robots() const { return static_cast<int>(layers_.size()); }
  /// Adds dt·S (27) at `position` to the own layer (28) and bumps its version.
  void add_own_sensing(const Vector2d& position, const SensorModel& sensor, double dt_s);
  /// Sets L[i,k] at one cell (values of a fresher copy), keeping Q_i, its error and index current.
  void set_layer_cell(int k, int cell, double value) {
    double& slot = layer_data_[static_cast<size_t>(k)][cell];
    if (slot == value) return;
    slot = value;
    refresh_cell(cell);
  }
  /// Replaces L[i,k] entirely (a long gap since the last merge).
  void set_layer(int k, const GridValues& values);
  void set_version(int k, std::int64_t version) { versions_[static_cast<size_t>(k)] = version; }

  const GridValues& layer(int k) const { return layers_[static_cast<size_t>(k)]; }
  std::int64_t version(int k) const { return versions_[static_cast<size_t>(k)]; }
  /// Q_i with its coverage error and uncovered index.
  const CoverageMap& map() const { return map_; }

 private:
  void refresh_cell(int cell) {
    double q = 0.0;
    for (const double* layer : layer_data_) q += layer[cell];
    map_.set(cell, q);
  }
  void rebind();

  int self_;
  std::vector<GridValues> layers_;
  std::vector<double*> layer_data_;
  std::vector<std::int64_t> versions_;
  CoverageMap map_;
};

/// The team's maps for the in-process simulator. Merging a group sets every layer to the element-wise
/// maximum of the group's copies. Own layers only grow, so that maximum is the freshest copy: each copy is
/// robot k's own layer at some earlier step, i.e. a version. Merging is therefore commutative, associative
/// and idempotent, and nothing is counted twice. Only the cells robot k sensed between two versions are
/// copied, so a merge costs about one sensing disk per layer per step.
class TeamMaps {
 public:
  TeamMaps(const GridGeometry& grid, double c_star, std::vector<SensorModel> sensors);

  int robots() const { return static_cast<int>(sensors_.size()); }
  const GridGeometry& grid() const { return grid_; }
  /// Every robot adds dt·S (27) at its position to its own layer (28), positions at the start of the step.
  void sense(const std::vector<Vector2d>& positions, double dt_s);
  /// Merges the layers within each group (SPEC §4).
  void share(const std::vector<std::vector<int>>& groups);

  /// Q_i, robot i's view of the coverage.
  const CoverageMap& robot_map(int i) const { return robots_[static_cast<size_t>(i)].map(); }
  const RobotMaps& robot(int i) const { return robots_[static_cast<size_t>(i)]; }
  /// The true union coverage Σ_k own_k (SPEC §5), summed in robot order.
  const GridValues& union_values() const { return union_; }
  int union_uncovered_cells() const { return union_uncovered_; }
  /// L[i,k].
  const GridValues& layer(int i, int k) const { return robots_[static_cast<size_t>(i)].layer(k); }
  /// Robot k's sensing steps included in L[i,k].
  std::int64_t version(int i, int k) const { return robots_[static_cast<size_t>(i)].version(k); }
  std::int64_t steps() const { return steps_; }

 private:
  // Makes L[i,k] equal to L[source,k] (version `target`), copying only what changed since its version.
  void advance_layer(int i, int k, int source, std::int64_t target);

  GridGeometry grid_;
  double c_star_;
  std::vector<SensorModel> sensors_;
  std::vector<RobotMaps> robots_;
  GridValues union_;
  int union_uncovered_ = 0;
  std::vector<std::vector<Vector2d>> sensed_at_;  // sensed_at_[k][s]: robot k's position at its step s
  std::int64_t steps_ = 0;
};

}  // namespace copulacov
