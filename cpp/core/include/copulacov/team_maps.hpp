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

/// Robot i holds a copy L[i,k] of every robot k's own cumulative sensing; L[i,i] is exact and
/// Q_i = Σ_k L[i,k] (summed in the order k = 0..N−1). Merging a group sets every layer to the element-wise
/// maximum of the group's copies. Own layers only grow, so that maximum is the freshest copy: each copy is
/// robot k's own layer at some earlier step, tracked here as a version (a step count). Merging is therefore
/// commutative, associative and idempotent, and nothing is counted twice. Only the cells robot k sensed
/// between two versions are copied, so a merge costs about one sensing disk per layer per step.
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
  const CoverageMap& robot_map(int i) const { return maps_[static_cast<size_t>(i)]; }
  /// The true union coverage Σ_k own_k (SPEC §5).
  const CoverageMap& union_map() const { return union_; }
  /// L[i,k].
  const GridValues& layer(int i, int k) const { return layers_[slot(i, k)]; }
  /// Robot k's sensing steps included in L[i,k].
  std::int64_t version(int i, int k) const { return versions_[slot(i, k)]; }
  std::int64_t steps() const { return steps_; }

 private:
  size_t slot(int i, int k) const { return static_cast<size_t>(i) * sensors_.size() + static_cast<size_t>(k); }
  void refresh_cell(int i, int cell);
  // Makes L[i,k] equal to L[source,k] (version `target`), copying only what changed since its version.
  void advance_layer(int i, int k, int source, std::int64_t target);

  GridGeometry grid_;
  double c_star_;
  std::vector<SensorModel> sensors_;
  std::vector<GridValues> layers_;       // N × N layers, slot(i, k)
  std::vector<std::int64_t> versions_;   // N × N
  std::vector<CoverageMap> maps_;        // Q_i
  CoverageMap union_;
  std::vector<std::vector<Vector2d>> sensed_at_;  // sensed_at_[k][s]: robot k's position at its step s
  std::int64_t steps_ = 0;
};

}  // namespace copulacov
