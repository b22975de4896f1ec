#pragma once
/// @file
/// Per-robot coverage maps and their fusion over the communication graph (SPEC §4 [R11]).

#include <cstdint>
#include <memory>
#include <vector>

#include "copulacov/coverage_grid.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

/// Sensing model of one robot (27).
struct SensorModel {
  double peak = 1.0;      ///< M_i
  double radius_m = 1.0;  ///< R̃_i
};

/// The sensing model (27) of every robot of a scenario.
std::vector<SensorModel> sensor_models(const Scenario& scenario);

/// The communication graph: robots i and j are linked when ‖x_i − x_j‖ ≤ R̂_ij (SPEC §4), as neighbour lists.
std::vector<std::vector<int>> link_graph(const Scenario& scenario, const std::vector<Vector2d>& positions);

/// Groups of robots that merge maps this step, from the link adjacency and the `map_sharing` option.
/// Only groups of two or more robots are returned.
std::vector<std::vector<int>> sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option);

/// Connected components of an undirected graph given as neighbour lists (every component, singletons too).
std::vector<std::vector<int>> connected_components(const std::vector<std::vector<int>>& neighbours);

/// One robot's view of the team's coverage: a copy L[k] of every robot k's own cumulative sensing and
/// Q = Σ_k L[k], summed in the order k = 0..N−1, so Q is the same function of the layers wherever it is
/// computed (in the simulator and in a robot node). Each layer carries a version: the number of robot k's
/// sensing steps it includes. The robot's own layer is exact; the others are the freshest copies received.
class RobotMaps {
 public:
  RobotMaps(const GridGeometry& grid, double c_star, int robots);
  RobotMaps(const RobotMaps& other);
  RobotMaps& operator=(const RobotMaps& other);

  int robots() const { return static_cast<int>(layers_.size()); }
  /// Adds dt·S (27) of robot k at `position` to layer k (28) and bumps its version.
  void add_sensing(int k, const Vector2d& position, const SensorModel& sensor, double dt_s);
  /// Sets L[k] at one cell (from a fresher copy), keeping Q, its error and index current.
  void set_layer_cell(int k, int cell, double value) {
    double& slot = layer_data_[static_cast<size_t>(k)][cell];
    if (slot == value) return;
    slot = value;
    refresh_cell(cell);
  }
  /// Replaces L[k] entirely (a long gap since the last merge).
  void set_layer(int k, const GridValues& values);
  void set_version(int k, std::int64_t version) { versions_[static_cast<size_t>(k)] = version; }

  const GridValues& layer(int k) const { return layers_[static_cast<size_t>(k)]; }
  std::int64_t version(int k) const { return versions_[static_cast<size_t>(k)]; }
  /// Q with its coverage error and uncovered index.
  const CoverageMap& map() const { return map_; }

 private:
  void refresh_cell(int cell) {
    double q = 0.0;
    for (const double* layer : layer_data_) q += layer[cell];
    map_.set(cell, q);
  }
  void rebind();

  std::vector<GridValues> layers_;
  std::vector<double*> layer_data_;
  std::vector<std::int64_t> versions_;
  CoverageMap map_;
};

/// The team's maps in the in-process simulator (SPEC §4 [R11]). Merging a group sets every layer to the
/// element-wise maximum of the group's copies. Own layers only grow, so that maximum is the freshest copy:
/// each copy is robot k's own layer at some earlier step, i.e. a version. Merging is therefore commutative,
/// associative and idempotent, and nothing is counted twice. Only the cells robot k sensed between two
/// versions are copied, so a merge costs about one sensing disk per layer per step.
///
/// Robots that merged hold identical views, so they share one RobotMaps until their group splits: a group
/// that stays together costs one sensing disk per member per step instead of one per member pair, and
/// memory grows with the number of groups, not with robots². The Q_i it gives are exactly those of one
/// view per robot.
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
  /// Every robot adds dt·S (27) at its position to its own layer (28), positions at the start of the step.
  /// Takes effect with the following share() (call it even with no groups).
  void sense(const std::vector<Vector2d>& positions, double dt_s);
  /// Applies the sensing of the last sense() and merges the views within each group (SPEC §4).
  void share(const std::vector<std::vector<int>>& groups);

  /// Q_i, robot i's view of the coverage.
  const CoverageMap& robot_map(int i) const { return view(i).map(); }
  const RobotMaps& view(int i) const { return *views_[static_cast<size_t>(i)]; }
  /// Robots i and j currently share one view (they merged and have not separated since).
  bool same_view(int i, int j) const { return views_[static_cast<size_t>(i)] == views_[static_cast<size_t>(j)]; }
  /// The true union coverage Σ_k own_k (SPEC §5), summed in robot order (computed on each call).
  GridValues union_values() const;
  int union_uncovered_cells() const { return union_uncovered_; }
  /// L[i,k].
  const GridValues& layer(int i, int k) const { return view(i).layer(k); }
  /// Robot k's sensing steps included in L[i,k].
  std::int64_t version(int i, int k) const { return view(i).version(k); }
  std::int64_t steps() const { return steps_; }

 private:
  // Brings layer k of `destination` up to `source`'s version, copying only what changed in between.
  void advance_layer(RobotMaps& destination, const RobotMaps& source, int k);
  void update_union();

  GridGeometry grid_;
  double c_star_;
  std::vector<SensorModel> sensors_;
  std::vector<std::shared_ptr<RobotMaps>> views_;  // robot → its view (shared within a merged group)
  GridValues union_;  // Σ_k own_k, kept exact only while a cell is below C* (enough to count covered cells)
  int union_uncovered_ = 0;
  std::vector<std::vector<Vector2d>> sensed_at_;  // sensed_at_[k][s]: robot k's position at its step s
  std::vector<Vector2d> pending_;                 // positions of the sense() not yet applied
  double pending_dt_s_ = 0.0;
  std::int64_t steps_ = 0;
};

}  // namespace copulacov
