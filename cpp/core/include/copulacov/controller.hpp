#pragma once
/// @file
/// One robot's controller: objective values, the goal gradient (46) and the unicycle law (47)–(49).

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "copulacov/copula.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/neighbours.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

class CoverageMap;  // one robot's map (internal to the library)

/// A unicycle pose (17): position in metres, heading in [0, 2π).
struct Pose {
  Vector2d position_m{0.0, 0.0};
  double heading_rad = 0.0;
};

/// Wraps an angle to [0, 2π).
double wrap_to_two_pi(double angle);

/// Heading reference φ of (49): the direction of the gradient line, in [0, π].
double heading_reference(const Vector2d& goal_gradient);

/// Heading error E for (48) under the chosen option (SPEC §3).
double heading_error(double heading_rad, double reference_rad, HeadingError option);

/// g = (cos θ, sin θ), the heading's unit vector of (17) and (47).
Vector2d heading_vector(double heading_rad);

/// heading_vector of recent headings, remembered: a robot's heading is needed three times a step (the
/// controller, the safety layer and the Euler step), so the values of the last ones (64 entries keyed by the
/// heading's bits) are kept by the caller that passes this along. The same numbers as heading_vector.
class HeadingVectors {
 public:
  HeadingVectors();
  Vector2d of(double heading_rad);

 private:
  struct Entry {
    std::uint64_t bits = 0;
    Vector2d g;
  };
  std::array<Entry, 64> memo_;
};

/// Explicit Euler step of the unicycle (17); the heading stays in [0, 2π).
Pose unicycle_step(const Pose& pose, double u1_mps, double u2_radps, double dt_s);
/// The same, g from `headings`.
Pose unicycle_step(const Pose& pose, double u1_mps, double u2_radps, double dt_s, HeadingVectors& headings);

/// Everything the controller computed at one instant (recorded by the simulator, published by nodes).
struct ControlOutput {
  double u1_mps = 0.0;    ///< translational input (47)
  double u2_radps = 0.0;  ///< angular input (48)
  /// Objective values in the paper's order (avoidance, proximity, coverage, global); NaN if unused.
  std::array<double, kNumObjectiveKinds> values{};
  double goal = 0.0;                       ///< ρ_i (43)
  Vector2d goal_gradient{0.0, 0.0};        ///< ∂ρ_i/∂x_i (46)
  AttributeVector weights;                 ///< c_k = ∂ρ/∂v_k, in the robot's objective order
  NearestUncovered nearest;                ///< x̃*_i (Algorithm 1)
  double coverage_error = 0.0;             ///< e_i(t) of (29), raw
  double coverage_error_normalized = 0.0;  ///< e_i(t)/e_i(0)
  /// The safety layer (safety.hpp) shortened u1 of (47) for this step and turned the robot along the
  /// constraint; u1_mps and u2_radps are the command it let through.
  bool safety_intervened = false;
  /// The progress extension (controller.progress = "reach", docs/progress.md) made (u1, u2) differ from what the
  /// paper's law (47)–(48) commands at the same state and maps (before the safety layer).
  bool progress_changed = false;
  /// C1(w) = e^{−ρ_i}, computed on demand (the simulator never needs it; a robot node publishes it).
  double copula_value() const { return std::isfinite(goal) ? std::exp(-goal) : 0.0; }
};

/// The storage one robot's control step reuses from call to call: the nearest-uncovered search's, the progress
/// extension's grid search's, neighbour queries' and the heading vectors. Its owner (a simulator, a robot agent)
/// keeps one per thread that computes controls and passes it explicitly; a control's result never depends on it,
/// only the cost of computing it.
struct ControlWorkspace {
  NearestSearch nearest;
  std::vector<int> near;            ///< the robots a neighbour query returned, ascending
  std::vector<std::uint64_t> seen;  ///< NeighbourIndex::within's ordering bitset
  HeadingVectors headings;
  /// The progress extension's breadth-first search over grid cells (RobotController::progress_target).
  struct GridSearch {
    std::vector<std::uint32_t> seen;  ///< seen[c] == generation: visited in this search
    std::vector<int> parent;
    std::vector<std::int16_t>
        depth;  ///< −1: free; −2: blocked, leaving from the start; k ≥ 1: k steps into an obstacle
    std::vector<int> queue;
    std::vector<int> path;
    std::uint32_t generation = 0;
  } grid_search;
};

class RobotController {
 public:
  /// Throws InputError for an unsolvable copula (16) or an objective list that does not match U.
  RobotController(const RobotConfig& robot, const DomainConfig& domain, const ControllerOptions& options);

  /// The controller of robot `self` at pose `pose`, given every robot's position (SPEC [R4]), the
  /// obstacles and the robot's own map Q_i. `sensing_disk`, if given, is the enumeration of the robot's
  /// sensing disk at this pose for the coverage direction (else it is computed; the same result).
  /// `workspace` is the caller's storage (ControlWorkspace).
  ControlOutput compute(int self, const Pose& pose, const TeamState& team, const std::vector<ObstacleConfig>& obstacles,
                        const CoverageMap& own_map, const GridGeometry::Disk* sensing_disk,
                        ControlWorkspace& workspace) const;
  /// The same with a workspace of its own.
  ControlOutput compute(int self, const Pose& pose, const TeamState& team, const std::vector<ObstacleConfig>& obstacles,
                        const CoverageMap& own_map, const GridGeometry::Disk* sensing_disk = nullptr) const {
    ControlWorkspace workspace;
    return compute(self, pose, team, obstacles, own_map, sensing_disk, workspace);
  }
  /// The same from plain positions (builds the TeamState of make_team_state).
  ControlOutput compute(int self, const Pose& pose, const std::vector<Vector2d>& robot_positions,
                        const std::vector<ObstacleConfig>& obstacles, const CoverageMap& own_map) const;

  /// Where the progress extension steers robot i (docs/progress.md).
  struct ProgressTarget {
    bool found = false;           ///< an uncovered grid point reachable in free space exists
    Vector2d target{0.0, 0.0};    ///< that point: x̃*_i of Algorithm 1 when the straight way to it is free
    Vector2d waypoint{0.0, 0.0};  ///< the next point of the way there in straight line of sight
    double distance_m = 0.0;      ///< length of the way: ‖x_i − waypoint‖ plus the rest of the grid path
  };
  /// The progress extension's target from robot position `x` with its map and Algorithm 1's answer `nearest`.
  ProgressTarget progress_target(const Vector2d& x, const NearestUncovered& nearest,
                                 const std::vector<ObstacleConfig>& obstacles, const CoverageMap& own_map,
                                 ControlWorkspace::GridSearch& search) const;
  /// The same with a search of its own.
  ProgressTarget progress_target(const Vector2d& x, const NearestUncovered& nearest,
                                 const std::vector<ObstacleConfig>& obstacles, const CoverageMap& own_map) const {
    ControlWorkspace::GridSearch search;
    return progress_target(x, nearest, obstacles, own_map, search);
  }

  const UtilityCopula& copula() const { return copula_; }
  const RobotConfig& config() const { return robot_; }

 private:
  RobotConfig robot_;
  DomainConfig domain_;
  ControllerOptions options_;
  UtilityCopula copula_;
  double initial_error_;      // e_i(0), the normalised scale of (29)
  double avoidance_query_m_;  // Euclidean radius beyond which a robot is outside our detection region
};

/// The TeamState every controller of `scenario` expects for these positions (the simulator and the robot
/// nodes build it the same way, so their controls agree to the bit).
TeamState make_team_state(const Scenario& scenario, std::vector<Vector2d> positions);
/// The same into `team`, reusing its storage (for a caller that rebuilds it every step).
void make_team_state(const Scenario& scenario, const std::vector<Vector2d>& positions, TeamState& team);

}  // namespace copulacov
