#include "copulacov/controller.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "copulacov/errors.hpp"
#include "copulacov/objectives.hpp"

namespace copulacov {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

double sign(double x) { return (x > 0.0) - (x < 0.0); }

AttributeVector to_attributes(const std::vector<double>& values) {
  AttributeVector out(static_cast<Eigen::Index>(values.size()));
  for (size_t i = 0; i < values.size(); ++i) out[static_cast<Eigen::Index>(i)] = values[i];
  return out;
}

UtilityCopula make_copula(const RobotConfig& robot) {
  if (robot.objectives.size() != robot.indifference.size()) {
    throw InputError("robot '" + robot.name + "': " + std::to_string(robot.objectives.size()) +
                     " objectives but " + std::to_string(robot.indifference.size()) +
                     " indifference probabilities");
  }
  if (robot.objectives.empty()) throw InputError("robot '" + robot.name + "': no objectives");
  const int n = static_cast<int>(robot.objectives.size());
  return UtilityCopula(to_attributes(robot.indifference),
                       make_generator(robot.copula_family, robot.copula_parameter, n));
}

// Radius beyond which ‖d‖²_P ≥ R²: ‖d‖²_P ≥ λ_min(P)·‖d‖². Infinite when P is not positive definite.
double detection_query_radius(double R, const Matrix2d& P) {
  const double half_trace = 0.5 * (P(0, 0) + P(1, 1));
  const double half_diff = 0.5 * (P(0, 0) - P(1, 1));
  const double off = 0.5 * (P(0, 1) + P(1, 0));
  const double lambda_min = half_trace - std::sqrt(half_diff * half_diff + off * off);
  if (!(lambda_min > 0.0)) return std::numeric_limits<double>::infinity();
  return R / std::sqrt(lambda_min) * (1.0 + 1e-9);
}

}  // namespace

namespace {

double team_bucket_m(const Scenario& scenario) {
  double bucket = 1.0;
  for (const RobotConfig& r : scenario.robots) bucket = std::max(bucket, 0.5 * r.communication_radius_m);
  return bucket;
}

}  // namespace

TeamState make_team_state(const Scenario& scenario, std::vector<Vector2d> positions) {
  const bool moments = scenario.controller.proximity_from_moments(static_cast<int>(positions.size()));
  return TeamState(std::move(positions), moments, team_bucket_m(scenario));
}

void make_team_state(const Scenario& scenario, const std::vector<Vector2d>& positions, TeamState& team) {
  team.rebuild(positions, scenario.controller.proximity_from_moments(static_cast<int>(positions.size())),
               team_bucket_m(scenario));
}

double wrap_to_two_pi(double angle) {
  double wrapped = std::fmod(angle, kTwoPi);
  if (wrapped < 0.0) wrapped += kTwoPi;
  return wrapped >= kTwoPi ? 0.0 : wrapped;
}

double heading_reference(const Vector2d& g) {
  // (49): φ = π/2 − arctan(ρ_x1 / ρ_x2); for ρ_x2 = 0, φ = π/2 − sign(ρ_x1)·π/2.
  if (g.y() == 0.0) return kPi / 2.0 - sign(g.x()) * kPi / 2.0;
  return kPi / 2.0 - std::atan(g.x() / g.y());
}

double heading_error(double heading, double reference, HeadingError option) {
  const double e = heading - reference;
  switch (option) {
    case HeadingError::kLiteral:
      return e;
    case HeadingError::kHalfTurn: {
      // Modulo π to (−π/2, π/2].
      double m = std::fmod(e, kPi);
      if (m <= -kPi / 2.0) m += kPi;
      if (m > kPi / 2.0) m -= kPi;
      return m;
    }
    case HeadingError::kWrap:
    default: {
      double m = std::fmod(e, kTwoPi);
      if (m <= -kPi) m += kTwoPi;
      if (m > kPi) m -= kTwoPi;
      return m;
    }
  }
}

Vector2d heading_vector(double heading_rad) {
  struct Entry {
    std::uint64_t bits;
    Vector2d g;
  };
  // Empty entries hold a NaN's bits, whose g is a NaN too, as cos and sin of that NaN would be.
  auto bits_of = [](double x) {
    std::uint64_t b;
    std::memcpy(&b, &x, sizeof b);
    return b;
  };
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  thread_local std::array<Entry, 64> memo = [&] {
    std::array<Entry, 64> m{};
    for (Entry& e : m) e = {bits_of(kNaN), Vector2d(kNaN, kNaN)};
    return m;
  }();
  const std::uint64_t bits = bits_of(heading_rad);
  Entry& e = memo[(bits * 0x9E3779B97F4A7C15ull) >> 58];
  if (e.bits != bits) e = {bits, Vector2d(std::cos(heading_rad), std::sin(heading_rad))};
  return e.g;
}

Pose unicycle_step(const Pose& pose, double u1, double u2, double dt) {
  Pose next;
  next.position_m = pose.position_m + u1 * dt * heading_vector(pose.heading_rad);
  next.heading_rad = wrap_to_two_pi(pose.heading_rad + u2 * dt);
  return next;
}

RobotController::RobotController(const RobotConfig& robot, const DomainConfig& domain,
                                 const ControllerOptions& options)
    : robot_(robot),
      domain_(domain),
      options_(options),
      copula_(make_copula(robot)),
      initial_error_(initial_coverage_error(domain.grid, domain.c_star)),
      avoidance_query_m_(detection_query_radius(robot.detection_radius_m, robot.weight_matrix)) {}

ControlOutput RobotController::compute(int self, const Pose& pose, const std::vector<Vector2d>& positions,
                                       const std::vector<ObstacleConfig>& obstacles,
                                       const CoverageMap& own_map) const {
  double bucket = std::max(1.0, 0.5 * robot_.communication_radius_m);
  return compute(self, pose, TeamState(positions, options_.proximity_from_moments(static_cast<int>(positions.size())), bucket),
                 obstacles, own_map);
}

ControlOutput RobotController::compute(int self, const Pose& pose, const TeamState& team,
                                       const std::vector<ObstacleConfig>& obstacles, const CoverageMap& own_map,
                                       const GridGeometry::Disk* sensing_disk) const {
  const std::vector<Vector2d>& positions = team.positions();
  thread_local std::vector<int> near;  // robots returned by a neighbour query, ascending (reused)
  ControlOutput out;
  out.values.fill(std::numeric_limits<double>::quiet_NaN());
  const Vector2d& x = pose.position_m;
  const int n = static_cast<int>(robot_.objectives.size());
  AttributeVector v(n);
  std::array<Vector2d, kNumObjectiveKinds> b;  // b_k of (46), per objective kind
  out.coverage_error = own_map.error();
  out.coverage_error_normalized = initial_error_ > 0.0 ? out.coverage_error / initial_error_ : 0.0;

  for (int k = 0; k < n; ++k) {
    const Objective objective = robot_.objectives[static_cast<size_t>(k)];
    double value = 0.0;
    Vector2d gradient = Vector2d::Zero();
    switch (objective) {
      case Objective::kAvoidance:  // (18)–(22), summed over robots and obstacles
        // Robots outside the detection region add exactly zero: skipping them changes no bit.
        team.index().within(x, avoidance_query_m_, near);
        for (int j : near) {
          if (j == self) continue;
          const Vector2d& x_j = positions[static_cast<size_t>(j)];
          value += avoidance_value(x, x_j, robot_.avoidance_radius_m, robot_.detection_radius_m, robot_.weight_matrix);
          gradient += avoidance_gradient(x, x_j, robot_.avoidance_radius_m, robot_.detection_radius_m,
                                         robot_.weight_matrix);
        }
        for (const ObstacleConfig& o : obstacles) {
          value += avoidance_value(x, o.position_m, o.avoidance_radius_m, o.detection_radius_m, o.weight_matrix);
          gradient +=
              avoidance_gradient(x, o.position_m, o.avoidance_radius_m, o.detection_radius_m, o.weight_matrix);
        }
        break;
      case Objective::kProximity:  // (23)–(26), every other robot (SPEC [R4])
        if (team.use_moments()) {
          // Σ over every robot from the moments, minus the robots within R̂ (whose terms are zero in (23)).
          const double R_hat = robot_.communication_radius_m;
          team.within(self, x, R_hat, near);
          if (static_cast<int>(near.size()) < team.size()) {
            value = team.moments().sum_over_all(x, R_hat, &gradient);
            for (int j : near) {
              const Vector2d d = x - positions[static_cast<size_t>(j)];
              const double m = d.squaredNorm() - R_hat * R_hat;
              value -= m * m;
              gradient -= 4.0 * m * d;
            }
            value = std::max(0.0, value);
          }
        } else {
          for (size_t j = 0; j < positions.size(); ++j) {
            if (static_cast<int>(j) == self) continue;
            value += proximity_value(x, positions[j], robot_.communication_radius_m);
            gradient += proximity_gradient(x, positions[j], robot_.communication_radius_m);
          }
        }
        break;
      case Objective::kCoverage: {  // (29), (35)–(36): b_3 = −a_i
        const Vector2d a = coverage_direction(own_map, x, robot_.sensing_peak, robot_.sensing_radius_m, sensing_disk);
        if (options_.coverage_scaling == CoverageScaling::kNormalized) {
          value = out.coverage_error_normalized;
          gradient = -a / initial_error_;
        } else {
          value = out.coverage_error;
          gradient = -a;
        }
        break;
      }
      case Objective::kGlobalCoverage:  // Algorithm 1, (37)–(38)
        out.nearest = find_nearest_uncovered(own_map, x, domain_.d_max_m, domain_.centroid_m, options_.nearest_uncovered);
        value = global_coverage_value(x, out.nearest.point, robot_.sensing_radius_m, domain_.d_max_m);
        gradient = global_coverage_gradient(x, out.nearest.point, robot_.sensing_radius_m, domain_.d_max_m);
        break;
    }
    v[k] = value;
    b[static_cast<size_t>(objective)] = gradient;
    out.values[static_cast<size_t>(objective)] = value;
  }
  if (std::find(robot_.objectives.begin(), robot_.objectives.end(), Objective::kGlobalCoverage) ==
      robot_.objectives.end()) {
    // Still report the robot's nearest uncovered point for viewers and logs.
    out.nearest = find_nearest_uncovered(own_map, x, domain_.d_max_m, domain_.centroid_m, options_.nearest_uncovered);
  }

  // (46): ∂ρ/∂x_i = Σ_k c_k b_k.
  out.goal = copula_.goal_and_weights(v, &out.weights);
  Vector2d grad = Vector2d::Zero();
  for (int k = 0; k < n; ++k) grad += out.weights[k] * b[static_cast<size_t>(robot_.objectives[static_cast<size_t>(k)])];
  out.goal_gradient = grad;

  // (47): u1 = −k·sign(∇ρ·g), g = (cos θ, sin θ); (48)–(49): u2 = −k_θ·sign(E).
  const Vector2d g = heading_vector(pose.heading_rad);
  out.u1_mps = -robot_.speed_gain_mps * sign(grad.dot(g));
  if (grad.x() != 0.0 || grad.y() != 0.0) {
    const double e = heading_error(pose.heading_rad, heading_reference(grad), options_.heading_error);
    out.u2_radps = -robot_.turn_gain_radps * sign(e);
  }
  return out;
}

}  // namespace copulacov
