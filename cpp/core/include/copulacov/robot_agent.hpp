#pragma once
/// @file
/// One robot of the distributed system, without transport: its controller, its maps and the map
/// synchronisation protocol (SPEC §4). The LCM node turns messages into these structs and back.

#include <cstdint>
#include <vector>

#include "copulacov/communication.hpp"
#include "copulacov/controller.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/indirect.hpp"
#include "copulacov/safety.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

class CoverageMap;
class RobotMaps;

/// A map synchronisation message: the sender's digest (its version of every layer) and cells of some
/// layers. Receivers max-merge the cells (idempotent, commutative: safe over lossy, duplicating and
/// reordering networks).
struct MapSync {
  int sender = -1;
  std::int64_t step = -1;  ///< lockstep: the control step; -1 in real time
  int round = -1;          ///< lockstep: the relay round
  int grid_nx = 0;
  int grid_ny = 0;
  std::vector<std::int64_t> versions;  ///< sender's version of every layer
  struct Layer {
    int id = -1;
    std::int64_t version = 0;
    /// The cells are every cell that changed after this version: a receiver holding at least `base_version`
    /// is brought up to `version`; one holding less merges the cells but keeps its version, so its digest
    /// still asks for the rest.
    std::int64_t base_version = 0;
    std::vector<int> cells;
    std::vector<double> values;
  };
  std::vector<Layer> layers;
};

/// Throws InputError naming the problem when `message` does not fit a team of `robots` on `grid`: unknown
/// sender or layer ids, another grid, digest or cell counts that disagree, cells outside the grid, coverage
/// values that are not finite numbers >= 0.
void check_map_sync(const MapSync& message, int robots, const GridGeometry& grid);

/// Who a robot exchanges maps with at one instant, from everybody's positions.
struct SharingView {
  std::vector<int> group;       ///< the robots whose maps merge with ours (SPEC §4 option), ourselves included
  std::vector<int> neighbours;  ///< members of the group we hear directly (within communication range)
  int rounds = 0;               ///< relay rounds until the whole group agrees (its diameter in hops)
};

class RobotAgent {
 public:
  /// Throws InputError for an invalid robot index or an unsolvable copula.
  RobotAgent(const Scenario& scenario, int self);
  RobotAgent(const RobotAgent& other);
  RobotAgent& operator=(const RobotAgent& other);
  RobotAgent(RobotAgent&&) noexcept;
  RobotAgent& operator=(RobotAgent&&) noexcept;
  ~RobotAgent();

  int self() const { return self_; }
  const Scenario& scenario() const { return scenario_; }
  /// The controller's output from the current maps for these poses of every robot (SPEC [R4]), after the
  /// safety layer (docs/safety.md): the command to apply.
  /// `allowance_m` widens the safety layer's margin (uncertainty_allowance_m of this robot's estimate).
  ControlOutput control(const std::vector<Pose>& poses, double allowance_m = 0.0);
  /// Adds the robot's own sensing dt·S at `position` (28), with the credited model (credited_sensor_models),
  /// and bumps its own layer's version.
  void sense(const Vector2d& position, double dt_s);

  /// Groups, direct neighbours and relay rounds from the robots' positions and the `map_sharing` option.
  SharingView sharing(const std::vector<Vector2d>& positions) const;
  /// A message with our digest and, for every layer some neighbour lacks by its last digest, the cells
  /// changed after the oldest of those versions (all cells for a neighbour not heard from yet).
  MapSync make_sync(const std::vector<int>& neighbours, std::int64_t step, int round) const;
  /// Validates and merges a message (the caller decides whether the sender is in range). Returns the
  /// number of cells that changed. Throws InputError for a malformed message, leaving the maps untouched.
  int merge(const MapSync& message);

  /// The robot's layers and fused map Q (RobotMaps is internal to the library, not installed).
  const RobotMaps& maps() const { return *maps_; }
  /// The robot's fused map Q as a grid (a copy).
  GridValues map_values() const;
  const RobotController& controller() const { return controller_; }
  /// Our version of every layer.
  std::vector<std::int64_t> versions() const;
  /// The last digest heard from each robot (all 0 until heard: a lower bound is all the protocol needs).
  const std::vector<std::vector<std::int64_t>>& peer_versions() const { return peer_versions_; }

 private:
  Scenario scenario_;
  int self_;
  RobotController controller_;
  SafetyFilter safety_;
  ControlWorkspace workspace_;  // control()'s storage, reused from step to step
  Indirect<RobotMaps> maps_;    // null only in a moved-from agent
  std::vector<SensorModel> sensors_;
  std::vector<std::vector<std::int64_t>> cell_versions_;  // per layer and cell: the version that set the value
  std::vector<std::vector<std::int64_t>> peer_versions_;  // last digest of every robot
};

/// The team's union coverage Σ_k own_k (SPEC §4, §5) as an observer outside the team rebuilds it from what
/// the robots broadcast (the ROS bridge's fused map). Every robot reports each of its sensing steps: robot k
/// sensed at `position` with `steps_before` of its steps already in its own layer. Received in order, these
/// rebuild robot k's own layer exactly, with the robot's own sums (28), so Q is the robots' fused map to the
/// last bit. A missed step (a lost datagram) makes that layer inexact: from then on it is the element-wise
/// maximum of the map-sync cells heard for it (SPEC [R11]), a lower bound of robot k's own layer that catches
/// up as the robots synchronise. Nothing is ever counted twice.
class UnionObserver {
 public:
  explicit UnionObserver(const Scenario& scenario);
  UnionObserver(const UnionObserver& other);
  UnionObserver& operator=(const UnionObserver& other);
  UnionObserver(UnionObserver&&) noexcept;
  UnionObserver& operator=(UnionObserver&&) noexcept;
  ~UnionObserver();

  enum class Step {
    kApplied,   ///< the next step of an exact layer: added
    kRepeated,  ///< a step the layer already holds (a repeated or old report): ignored
    kMissed,    ///< one or more steps were missed: the layer now follows map-sync cells
    kInexact,   ///< the layer already follows map-sync cells: ignored
  };
  /// Throws InputError for an unknown robot, a negative step count or a non-finite position.
  Step observe_sensing(int k, std::int64_t steps_before, const Vector2d& position, double dt_s);
  /// Max-merges the cells of the inexact layers of a map-sync message; returns the cells that changed.
  /// Throws InputError for a malformed message, leaving the map untouched.
  int observe_sync(const MapSync& message);

  int robots() const;
  bool exact(int k) const { return exact_[static_cast<size_t>(k)]; }
  /// Q = Σ_k L[k] with its coverage error and uncovered index (CoverageMap is internal to the library).
  const CoverageMap& map() const;
  /// Q as a grid (a copy).
  GridValues values() const;
  /// Share of grid points with Q >= C* (as robot_status_t's covered_fraction).
  double covered_fraction() const;

 private:
  GridGeometry grid_;
  std::vector<SensorModel> sensors_;
  Indirect<RobotMaps> maps_;  // null only in a moved-from observer
  std::vector<bool> exact_;
};

}  // namespace copulacov
