#pragma once
/// @file
/// The safety layer (SPEC §7, docs/safety.md): a filter between the control law (47)–(48) and the unicycle
/// step (17) that keeps every robot out of every avoidance region during every step, the straight Euler
/// segment between two states included. Decentralised: robot i decides from the poses it has, with a rule
/// every robot applies alike, so simultaneous moves are safe. It shortens the translational step
/// (u1 → s·u1, s ∈ [0, 1]) and, when it does, turns the robot towards the tangent of the constraint that
/// limits it, so a robot the controller drives into an obstacle slides around it instead of stalling. Turning
/// is always safe: the Euler step moves along the heading at the start of the step.

#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/neighbours.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

/// How much of robot i's commanded step is safe, and why.
struct SafeStep {
  double scale = 1.0;  ///< s ∈ [0, 1]: the step s·u1·dt along the heading is safe
  int limiting = -1;   ///< index of the robot (or obstacle, when `by_obstacle`) that limits s; −1 if none
  bool by_obstacle = false;
  /// Outward normal of the limiting constraint at the robot (P(x − x_k), or x − x_j); zero if none.
  Vector2d normal{0.0, 0.0};
};

class SafetyFilter {
 public:
  /// Takes the robots' avoidance radii, the obstacles, dt and the `[safety]` options of `scenario`.
  explicit SafetyFilter(const Scenario& scenario);

  bool enabled() const { return config_.enabled; }

  /// The largest s ∈ [0, 1] such that robot `self`, moving from `pose` by s·u1·dt along its heading (the
  /// Euler step of (17)), keeps
  ///  - for every obstacle k: ‖x − x_k‖_P ≥ r_k + margin along the whole segment (exact: the squared
  ///    P-distance along a segment is a convex quadratic in the segment parameter);
  ///  - for every other robot j: (x − m_ij)·n_ij ≥ r_ij/2 + margin along the whole segment, where m_ij is
  ///    the midpoint of the pair, n_ij the unit vector from j to i and r_ij = max(r_i, r_j). Robot j applies
  ///    the same rule with n_ji = −n_ij, so whatever both do, (x_i − x_j)·n_ij ≥ r_ij + 2·margin, hence
  ///    ‖x_i − x_j‖ > r_ij, at every instant of the step.
  /// From a state already inside a buffer (e.g. with `margin` larger than the start clearance) only motion
  /// that does not decrease that clearance is allowed. `positions` are every robot's positions (SPEC [R4]).
  /// Moving away from, or along, a constraint is never limited; s = 1 whenever the whole step is clear, so
  /// the command is then untouched. Ignores `enabled()`.
  /// `index`, if given, indexes `positions`: only robots near enough to limit the step are examined (the
  /// result is the same).
  /// `allowance_m` widens the margin for this robot: how far its true position may be from `pose` during the
  /// step (the testbed's uncertainty, uncertainty_allowance_m; 0 without it). `workspace`, if given, is the
  /// caller's storage for the neighbour query and the heading vector (the same result, computed with less work).
  SafeStep safe_step(int self, const Pose& pose, double u1_mps, const std::vector<Vector2d>& positions,
                     const NeighbourIndex* index = nullptr, double allowance_m = 0.0,
                     ControlWorkspace* workspace = nullptr) const;

  /// Applies the layer to a controller output when enabled. When s < 1: u1 ← s·u1, u2 ← ±k_θ turning
  /// towards the nearer direction tangent to the limiting constraint (0 when already tangent), and
  /// `safety_intervened`. Otherwise leaves `out` exactly as it is, bit for bit.
  void apply(int self, const Pose& pose, const std::vector<Vector2d>& positions, ControlOutput* out,
             const NeighbourIndex* index = nullptr, double allowance_m = 0.0,
             ControlWorkspace* workspace = nullptr) const;

 private:
  SafetyConfig config_;
  double dt_s_;
  std::vector<double> robot_radius_m_;  // r_i
  double largest_radius_m_ = 0.0;
  std::vector<double> turn_gain_radps_;  // k_θ of (48)
  std::vector<ObstacleConfig> obstacles_;
};

}  // namespace copulacov
