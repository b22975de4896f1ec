#include "copulacov/safety.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "copulacov/objectives.hpp"

namespace copulacov {

SafetyFilter::SafetyFilter(const Scenario& scenario)
    : config_(scenario.safety), dt_s_(scenario.simulation.dt_s), obstacles_(scenario.obstacles) {
  for (const RobotConfig& robot : scenario.robots) {
    robot_radius_m_.push_back(robot.avoidance_radius_m);
    largest_radius_m_ = std::max(largest_radius_m_, robot.avoidance_radius_m);
    turn_gain_radps_.push_back(robot.turn_gain_radps);
  }
}

SafeStep SafetyFilter::safe_step(int self, const Pose& pose, double u1, const std::vector<Vector2d>& positions,
                                 const NeighbourIndex* index, double allowance_m, ControlWorkspace* workspace) const {
  SafeStep out;
  if (u1 == 0.0) return out;  // turning in place cannot move the robot
  const Vector2d& x = pose.position_m;
  // The whole Euler step of (17): a straight segment x + τ·delta, τ ∈ [0, 1], exactly as unicycle_step moves.
  const Vector2d delta =
      u1 * dt_s_ * (workspace != nullptr ? workspace->headings.of(pose.heading_rad) : heading_vector(pose.heading_rad));
  const double margin = config_.margin_m + allowance_m;
  auto limit = [&](double scale, int limiting, bool obstacle, const Vector2d& normal) {
    if (scale < out.scale) out = {std::max(0.0, scale), limiting, obstacle, normal};
  };

  // Robot pairs: each robot stays on its own side of the pair's bisector, at least r_ij/2 + margin from it
  // (a buffered half-plane; linear in τ, so checking the end of the segment checks all of it).
  const double r_self = robot_radius_m_[static_cast<size_t>(self)];
  // A pair limits the step only if 0.5·(d − r) − margin < |delta|, i.e. d < r + 2(|delta| + margin).
  std::vector<int> own_near;
  std::vector<std::uint64_t> own_seen;
  std::vector<int>& near = workspace != nullptr ? workspace->near : own_near;
  near.clear();
  if (index != nullptr) {
    index->within(x, (largest_radius_m_ + 2.0 * (delta.norm() + margin)) * (1.0 + 1e-9), near,
                  workspace != nullptr ? workspace->seen : own_seen);
  } else {
    for (int j = 0; j < static_cast<int>(positions.size()); ++j) near.push_back(j);
  }
  for (int j_index : near) {
    const auto j = static_cast<size_t>(j_index);
    if (j_index == self) continue;
    const Vector2d away = x - positions[j];  // from j to i
    const double d = away.norm();
    const double r = std::max(r_self, robot_radius_m_[j]);
    const double clearance = 0.5 * (d - r) - margin;  // of i's half-plane at τ = 0
    if (!(d > 0.0)) {
      limit(0.0, static_cast<int>(j), false, away);  // coincident: no side to keep
      continue;
    }
    const double approach = -delta.dot(away) / d;  // how far the full step moves i towards the bisector
    if (approach <= 0.0) continue;                 // moving away or along: never limited
    limit(clearance <= 0.0 ? 0.0 : clearance / approach, static_cast<int>(j), false, away);
  }

  // Obstacles: q(τ) = ‖x + τ·delta − x_k‖²_P = Aτ² + 2Bτ + C + ρ² with ρ = r_k + margin, convex in τ.
  for (size_t k = 0; k < obstacles_.size(); ++k) {
    const ObstacleConfig& o = obstacles_[k];
    const Vector2d d0 = x - o.position_m;
    const Vector2d Pdelta = o.weight_matrix * delta;
    const Vector2d normal = o.weight_matrix * d0;  // ∇ of ‖x − x_k‖²_P / 2
    const double B = normal.dot(delta);
    if (B >= 0.0) continue;  // q′(0) ≥ 0: q never decreases along the step
    const double rho = o.avoidance_radius_m + margin;
    const double C = weighted_norm_sq(d0, o.weight_matrix) - rho * rho;
    if (C <= 0.0) {
      limit(0.0, static_cast<int>(k), true, normal);  // at (or inside) the buffer and heading in
      continue;
    }
    const double A = delta.dot(Pdelta);
    const double D = B * B - A * C;
    if (D <= 0.0) continue;                                             // the line misses the buffered ellipse
    limit(C / (-B + std::sqrt(D)), static_cast<int>(k), true, normal);  // the first root, in its stable form
  }
  return out;
}

void SafetyFilter::apply(int self, const Pose& pose, const std::vector<Vector2d>& positions, ControlOutput* out,
                         const NeighbourIndex* index, double allowance_m, ControlWorkspace* workspace) const {
  if (!config_.enabled || out->u1_mps == 0.0) return;
  const SafeStep step = safe_step(self, pose, out->u1_mps, positions, index, allowance_m, workspace);
  if (step.scale >= 1.0) return;
  out->u1_mps = step.scale > 0.0 ? step.scale * out->u1_mps : 0.0;
  out->safety_intervened = true;
  // Turn towards the nearer tangent of the limiting constraint (heading error modulo π, as (48) with
  // half_turn): the controller alone keeps pointing into an obstacle it is pressed against (SPEC §7), and the
  // robot would stall there; along the tangent the next steps are free, so it slides around instead.
  const Vector2d& n = step.normal;
  const double tangent_rad = std::atan2(n.x(), -n.y());  // direction of (−n_y, n_x)
  const double e = heading_error(pose.heading_rad, tangent_rad, HeadingError::kHalfTurn);
  const double k_theta = turn_gain_radps_[static_cast<size_t>(self)];
  out->u2_radps = e > 0.0 ? -k_theta : (e < 0.0 ? k_theta : 0.0);
}

}  // namespace copulacov
