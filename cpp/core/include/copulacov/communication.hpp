#pragma once
/// @file
/// The team's communication (SPEC §4 [R11]): the link graph ‖x_i − x_j‖ ≤ R̂_ij, the groups of robots that merge
/// their maps, and the sensor models (27) of a scenario's robots. The maps themselves and their fusion (RobotMaps,
/// TeamMaps) are internal to the library (cpp/core/internal/copulacov/kernels/team_maps.hpp), not installed.

#include <cstdint>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/neighbours.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

/// The sensing model (27) of every robot of a scenario.
std::vector<SensorModel> sensor_models(const Scenario& scenario);

/// The sensing a robot credits itself with where it measured its position (docs/uncertainty.md, "Sensing
/// credit"): (27) with the disk shrunk by δ = 3√2·σ, the measured position's 3-standard-deviation radius, and
/// the same factor M/R̃⁴. For a measurement within δ of the true position this is nowhere more than what the
/// robot truly sensed: at distance d ≤ R̃ − δ from the measurement the true distance d′ is at most d + δ, and
/// R̃² − d′² ≥ R̃² − (d + δ)² ≥ (R̃ − δ)² − d² ≥ 0. So a robot's map never runs ahead of the truth, and a cell
/// the robots call covered is truly covered. Equals sensor_models(scenario) without position noise or with
/// uncertainty.sensing_credit = "measured".
std::vector<SensorModel> credited_sensor_models(const Scenario& scenario);
/// δ of credited_sensor_models: 3√2·σ of the measured position; 0 when the scenario's uncertainty is inactive
/// or uncertainty.sensing_credit is "measured".
double sensing_credit_allowance_m(const Scenario& scenario);

/// The storage the link graph's functions below reuse from call to call; its owner (a simulator) passes it
/// explicitly. Results never depend on it.
struct GraphWorkspace {
  NeighbourIndex index;
  std::vector<int> near;
  std::vector<std::uint64_t> seen;  ///< NeighbourIndex::within's ordering bitset
  std::vector<int> label;           ///< connected_components: each robot's component
  std::vector<int> stack;
  std::vector<std::vector<int>> components;  ///< sharing_groups: the components of the graph
};

/// The communication graph: robots i and j are linked when ‖x_i − x_j‖ ≤ R̂_ij (SPEC §4), as neighbour lists.
std::vector<std::vector<int>> link_graph(const Scenario& scenario, const std::vector<Vector2d>& positions);
/// The same into `neighbours`, reusing its storage and `workspace` (for a caller that rebuilds the graph every step).
void link_graph(const Scenario& scenario, const std::vector<Vector2d>& positions,
                std::vector<std::vector<int>>& neighbours, GraphWorkspace& workspace);

/// Groups of robots that merge maps this step, from the link adjacency and the `map_sharing` option.
/// Only groups of two or more robots are returned.
std::vector<std::vector<int>> sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option);
/// The same into `groups`, reusing its storage and `workspace`.
void sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option,
                    std::vector<std::vector<int>>& groups, GraphWorkspace& workspace);

/// Connected components of an undirected graph given as neighbour lists (every component, singletons too).
std::vector<std::vector<int>> connected_components(const std::vector<std::vector<int>>& neighbours);
/// The same into `components`, reusing its storage and `workspace`'s label and stack.
void connected_components(const std::vector<std::vector<int>>& neighbours, std::vector<std::vector<int>>& components,
                          GraphWorkspace& workspace);

}  // namespace copulacov
