#pragma once
/// @file
/// One robot of the distributed system, without transport: its controller, its maps and the map
/// synchronisation protocol (SPEC §4). The LCM node turns messages into these structs and back.

#include <cstdint>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/safety.hpp"
#include "copulacov/scenario.hpp"
#include "copulacov/team_maps.hpp"

namespace copulacov {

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
    std::vector<int> cells;
    std::vector<double> values;
  };
  std::vector<Layer> layers;
};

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

  int self() const { return self_; }
  const Scenario& scenario() const { return scenario_; }
  /// The controller's output from the current maps for these poses of every robot (SPEC [R4]), after the
  /// safety layer (docs/safety.md): the command to apply.
  ControlOutput control(const std::vector<Pose>& poses) const;
  /// Adds the robot's own sensing dt·S at `position` (28) and bumps its own layer's version.
  void sense(const Vector2d& position, double dt_s);

  /// Groups, direct neighbours and relay rounds from the robots' positions and the `map_sharing` option.
  SharingView sharing(const std::vector<Vector2d>& positions) const;
  /// A message with our digest and, for every layer some neighbour lacks by its last digest, the cells
  /// changed after the oldest of those versions. A neighbour not heard from yet gets nothing but the digest.
  MapSync make_sync(const std::vector<int>& neighbours, std::int64_t step, int round) const;
  /// Validates and merges a message (the caller decides whether the sender is in range). Returns the
  /// number of cells that changed. Throws InputError for a malformed message, leaving the maps untouched.
  int merge(const MapSync& message);

  const RobotMaps& maps() const { return maps_; }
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
  RobotMaps maps_;
  std::vector<SensorModel> sensors_;
  std::vector<std::vector<std::int64_t>> cell_versions_;  // per layer and cell: the version that set the value
  std::vector<std::vector<std::int64_t>> peer_versions_;  // last digest of every robot
};

}  // namespace copulacov
