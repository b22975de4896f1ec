#include "copulacov/controller.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/coverage_map.hpp"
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
    throw InputError("robot '" + robot.name + "': " + std::to_string(robot.objectives.size()) + " objectives but " +
                     std::to_string(robot.indifference.size()) + " indifference probabilities");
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

// The progress extension's free space (docs/progress.md): a point is free when its P-distance to every obstacle k
// is at least r_k + clearance.
double obstacle_distance_sq(const Vector2d& p, const ObstacleConfig& o) {
  return weighted_norm_sq(p - o.position_m, o.weight_matrix);
}

bool is_free(const Vector2d& p, const std::vector<ObstacleConfig>& obstacles, double clearance_m) {
  for (const ObstacleConfig& o : obstacles) {
    const double limit = o.avoidance_radius_m + clearance_m;
    if (obstacle_distance_sq(p, o) < limit * limit) return false;
  }
  return true;
}

// The straight way from a to b is free: along it the P-distance to every obstacle k stays at least
// min(r_k + clearance, its value at a) (from a point inside the clearance, moving outwards is free). The squared
// P-distance along a segment is a convex quadratic in the segment parameter, so its minimum is exact.
bool segment_free(const Vector2d& a, const Vector2d& b, const std::vector<ObstacleConfig>& obstacles,
                  double clearance_m) {
  const Vector2d u = b - a;
  for (const ObstacleConfig& o : obstacles) {
    const Vector2d d0 = a - o.position_m;
    const Matrix2d& P = o.weight_matrix;
    const double c0 = d0.dot(P * d0);
    const double c1 = d0.dot(P * u) + u.dot(P * d0);
    const double c2 = u.dot(P * u);
    double s = c2 > 0.0 ? -0.5 * c1 / c2 : 0.0;
    s = std::clamp(s, 0.0, 1.0);
    const double least = c0 + s * (c1 + s * c2);
    const double limit = o.avoidance_radius_m + clearance_m;
    if (least < std::min(limit * limit, c0) * (1.0 - 1e-12)) return false;
  }
  return true;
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

Vector2d heading_vector(double heading_rad) { return {std::cos(heading_rad), std::sin(heading_rad)}; }

namespace {

std::uint64_t bits_of(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

}  // namespace

HeadingVectors::HeadingVectors() {
  // Empty entries hold a NaN's bits, whose g is a NaN too, as cos and sin of that NaN would be.
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  memo_.fill({bits_of(kNaN), Vector2d(kNaN, kNaN)});
}

Vector2d HeadingVectors::of(double heading_rad) {
  const std::uint64_t bits = bits_of(heading_rad);
  Entry& e = memo_[(bits * 0x9E3779B97F4A7C15ull) >> 58];
  if (e.bits != bits) e = {bits, heading_vector(heading_rad)};
  return e.g;
}

namespace {

Pose step_along(const Pose& pose, double u1, double u2, double dt, const Vector2d& g) {
  Pose next;
  next.position_m = pose.position_m + u1 * dt * g;
  next.heading_rad = wrap_to_two_pi(pose.heading_rad + u2 * dt);
  return next;
}

}  // namespace

Pose unicycle_step(const Pose& pose, double u1, double u2, double dt) {
  return step_along(pose, u1, u2, dt, heading_vector(pose.heading_rad));
}

Pose unicycle_step(const Pose& pose, double u1, double u2, double dt, HeadingVectors& headings) {
  return step_along(pose, u1, u2, dt, headings.of(pose.heading_rad));
}

RobotController::RobotController(const RobotConfig& robot, const DomainConfig& domain, const ControllerOptions& options)
    : robot_(robot),
      domain_(domain),
      options_(options),
      copula_(make_copula(robot)),
      initial_error_(initial_coverage_error(domain.grid, domain.c_star)),
      avoidance_query_m_(detection_query_radius(robot.detection_radius_m, robot.weight_matrix)) {}

ControlOutput RobotController::compute(int self, const Pose& pose, const std::vector<Vector2d>& positions,
                                       const std::vector<ObstacleConfig>& obstacles, const CoverageMap& own_map) const {
  double bucket = std::max(1.0, 0.5 * robot_.communication_radius_m);
  return compute(self, pose,
                 TeamState(positions, options_.proximity_from_moments(static_cast<int>(positions.size())), bucket),
                 obstacles, own_map);
}

RobotController::ProgressTarget RobotController::progress_target(const Vector2d& x, const NearestUncovered& nearest,
                                                                 const std::vector<ObstacleConfig>& obstacles,
                                                                 const CoverageMap& own_map,
                                                                 ControlWorkspace::GridSearch& search) const {
  ProgressTarget t;
  if (own_map.uncovered_cells() == 0) return t;
  const double clearance = options_.progress_clearance_m;
  // Algorithm 1's x̃*_i, when the straight way there is free.
  if (nearest.found && segment_free(x, nearest.point, obstacles, clearance)) {
    t.found = true;
    t.target = t.waypoint = nearest.point;
    t.distance_m = (x - nearest.point).norm();
    return t;
  }
  // Otherwise the nearest uncovered grid point by a breadth-first search over 4-neighbour grid steps in free
  // space. From a start inside the clearance the search may leave through blocked points; from free space it may
  // step into blocked points (which a robot senses from outside) for at most the reach radius, never out again.
  const GridGeometry& grid = own_map.grid();
  const int cells = grid.cells();
  std::vector<std::uint32_t>& seen = search.seen;
  std::vector<int>& parent = search.parent;
  std::vector<std::int16_t>& depth = search.depth;
  std::vector<int>& queue = search.queue;
  std::uint32_t& generation = search.generation;
  if (static_cast<int>(seen.size()) != cells) {
    seen.assign(static_cast<size_t>(cells), 0);
    parent.assign(static_cast<size_t>(cells), -1);
    depth.assign(static_cast<size_t>(cells), -1);
    generation = 0;
  }
  if (++generation == 0) {
    std::fill(seen.begin(), seen.end(), 0);
    generation = 1;
  }
  const int max_depth =
      static_cast<int>(std::floor(options_.progress_reach_fraction * robot_.sensing_radius_m / grid.spacing));
  const Eigen::Vector2i c0 = grid.nearest_cell(x);
  const int i0 = std::clamp(c0.x(), 0, grid.nx - 1);
  const int j0 = std::clamp(c0.y(), 0, grid.ny - 1);
  const int start = grid.index(i0, j0);
  const double c_star = own_map.c_star();
  queue.clear();
  seen[static_cast<size_t>(start)] = generation;
  parent[static_cast<size_t>(start)] = -1;
  depth[static_cast<size_t>(start)] = is_free(grid.point(i0, j0), obstacles, clearance) ? -1 : -2;
  int found = own_map.value(start) < c_star ? start : -1;
  if (found < 0) queue.push_back(start);
  constexpr int kDi[4] = {-1, 1, 0, 0};
  constexpr int kDj[4] = {0, 0, -1, 1};
  for (size_t head = 0; head < queue.size() && found < 0; ++head) {
    const int cur = queue[head];
    const int ci = cur % grid.nx;
    const int cj = cur / grid.nx;
    const int cur_depth = depth[static_cast<size_t>(cur)];
    for (int n = 0; n < 4 && found < 0; ++n) {
      const int ni = ci + kDi[n];
      const int nj = cj + kDj[n];
      if (!grid.contains(ni, nj)) continue;
      const int nb = grid.index(ni, nj);
      if (seen[static_cast<size_t>(nb)] == generation) continue;
      const bool free = is_free(grid.point(ni, nj), obstacles, clearance);
      int nb_depth;
      if (free) {
        if (cur_depth >= 1) continue;  // never out of an obstacle again
        nb_depth = -1;
      } else if (cur_depth == -2) {
        nb_depth = -2;
      } else {
        nb_depth = cur_depth == -1 ? 1 : cur_depth + 1;
        if (nb_depth > max_depth) continue;
      }
      seen[static_cast<size_t>(nb)] = generation;
      parent[static_cast<size_t>(nb)] = cur;
      depth[static_cast<size_t>(nb)] = static_cast<std::int16_t>(std::min(nb_depth, 32000));
      if (own_map.value(nb) < c_star) {
        found = nb;
      } else {
        queue.push_back(nb);
      }
    }
  }
  if (found < 0) return t;
  // The path, target first; the waypoint is its farthest point (from the robot) in straight free line of sight.
  std::vector<int>& path = search.path;
  path.clear();
  for (int c = found; c >= 0; c = parent[static_cast<size_t>(c)]) path.push_back(c);
  auto point_of = [&](int c) { return grid.point(c % grid.nx, c / grid.nx); };
  size_t way = path.size() - 1;  // the start cell when nothing farther is in sight
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    if (segment_free(x, point_of(path[k]), obstacles, clearance)) {
      way = k;
      break;
    }
  }
  if (way == path.size() - 1 && path.size() > 1) way = path.size() - 2;  // at least one grid step along the path
  t.found = true;
  t.target = point_of(found);
  t.waypoint = point_of(path[way]);
  t.distance_m = (x - t.waypoint).norm() + static_cast<double>(way) * grid.spacing;
  return t;
}

ControlOutput RobotController::compute(int self, const Pose& pose, const TeamState& team,
                                       const std::vector<ObstacleConfig>& obstacles, const CoverageMap& own_map,
                                       const GridGeometry::Disk* sensing_disk, ControlWorkspace& workspace) const {
  const std::vector<Vector2d>& positions = team.positions();
  COPULACOV_DEMAND(self >= 0 && static_cast<size_t>(self) < positions.size(),
                   "robot " + std::to_string(self) + " of a team of " + std::to_string(positions.size()));
  std::vector<int>& near = workspace.near;
  ControlOutput out;
  out.values.fill(std::numeric_limits<double>::quiet_NaN());
  const Vector2d& x = pose.position_m;
  const int n = static_cast<int>(robot_.objectives.size());
  AttributeVector v(n);
  std::array<Vector2d, kNumObjectiveKinds> b;  // b_k of (46), per objective kind
  out.coverage_error = own_map.error();
  out.coverage_error_normalized = initial_error_ > 0.0 ? out.coverage_error / initial_error_ : 0.0;
  const bool reach = options_.progress == Progress::kReach;
  const double reach_m = options_.progress_reach_fraction * robot_.sensing_radius_m;  // αR̃_i
  ProgressTarget target;
  int global_slot = -1;  // index of the global coverage objective in v
  double paper_value = 0.0;
  Vector2d paper_gradient = Vector2d::Zero();

  for (int k = 0; k < n; ++k) {
    const Objective objective = robot_.objectives[static_cast<size_t>(k)];
    double value = 0.0;
    Vector2d gradient = Vector2d::Zero();
    switch (objective) {
      case Objective::kAvoidance:  // (18)–(22), summed over robots and obstacles
        // Robots outside the detection region add exactly zero: skipping them changes no bit.
        team.index().within(x, avoidance_query_m_, near, workspace.seen);
        for (int j : near) {
          if (j == self) continue;
          const Vector2d& x_j = positions[static_cast<size_t>(j)];
          value += avoidance_value(x, x_j, robot_.avoidance_radius_m, robot_.detection_radius_m, robot_.weight_matrix);
          gradient +=
              avoidance_gradient(x, x_j, robot_.avoidance_radius_m, robot_.detection_radius_m, robot_.weight_matrix);
        }
        for (const ObstacleConfig& o : obstacles) {
          value += avoidance_value(x, o.position_m, o.avoidance_radius_m, o.detection_radius_m, o.weight_matrix);
          gradient += avoidance_gradient(x, o.position_m, o.avoidance_radius_m, o.detection_radius_m, o.weight_matrix);
        }
        break;
      case Objective::kProximity:  // (23)–(26), every other robot (SPEC [R4])
        if (team.use_moments()) {
          // Σ over every robot from the moments, minus the robots within R̂ (whose terms are zero in (23)).
          const double R_hat = robot_.communication_radius_m;
          team.within(self, x, R_hat, near, workspace.seen);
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
        out.nearest = find_nearest_uncovered(own_map, x, domain_.d_max_m, domain_.centroid_m,
                                             options_.nearest_uncovered, workspace.nearest);
        value = global_coverage_value(x, out.nearest.point, robot_.sensing_radius_m, domain_.d_max_m);
        gradient = global_coverage_gradient(x, out.nearest.point, robot_.sensing_radius_m, domain_.d_max_m);
        if (reach) {
          // The paper's (37)–(38), kept to tell whether the extension changes the command.
          global_slot = k;
          paper_value = value;
          paper_gradient = gradient;
          target = progress_target(x, out.nearest, obstacles, own_map, workspace.grid_search);
          if (target.found) {
            // (37)–(38) with the way's length D in place of ‖x_i − x̃*_i‖ and the reach radius αR̃_i in place of
            // R̃_i: v = max{0, D² − (αR̃_i)²}²/d_max², gradient (4/d_max²)·max{…}·D·∂D/∂x_i, where
            // ∂D/∂x_i = (x_i − waypoint)/‖x_i − waypoint‖.
            const double D = target.distance_m;
            const double m = D * D - reach_m * reach_m;
            const Vector2d away = x - target.waypoint;
            const double away_norm = away.norm();
            value = m > 0.0 ? m * m / (domain_.d_max_m * domain_.d_max_m) : 0.0;
            gradient = m > 0.0 && away_norm > 0.0
                           ? Vector2d((4.0 / (domain_.d_max_m * domain_.d_max_m)) * m * D / away_norm * away)
                           : Vector2d::Zero();
          }
        }
        break;
    }
    v[k] = value;
    b[static_cast<size_t>(objective)] = gradient;
    out.values[static_cast<size_t>(objective)] = value;
  }
  if (std::find(robot_.objectives.begin(), robot_.objectives.end(), Objective::kGlobalCoverage) ==
      robot_.objectives.end()) {
    // Still report the robot's nearest uncovered point for viewers and logs.
    out.nearest = find_nearest_uncovered(own_map, x, domain_.d_max_m, domain_.centroid_m, options_.nearest_uncovered,
                                         workspace.nearest);
    // No (37) to extend: such a robot gets no target and no cone, only the heading reference below.
  }

  // (46): ∂ρ/∂x_i = Σ_k c_k b_k.
  out.goal = copula_.goal_and_weights(v, &out.weights);
  Vector2d grad = Vector2d::Zero();
  for (int k = 0; k < n; ++k)
    grad += out.weights[k] * b[static_cast<size_t>(robot_.objectives[static_cast<size_t>(k)])];

  // (47): u1 = −k·sign(∇ρ·g), g = (cos θ, sin θ); (48)–(49): u2 = −k_θ·sign(E).
  const Vector2d g = workspace.headings.of(pose.heading_rad);
  // `descent_reference`: the extension's reference for (48), the angle of the descent direction −∂ρ/∂x_i itself.
  // (49) gives φ ∈ [0, π], the gradient line, which jumps between 0 and π as the line passes the horizontal; under
  // `wrap` the errors to 0 and to π then have opposite signs at θ = π/2, so a robot facing up while it should move
  // sideways turns back and forth there for ever. The descent direction's angle is continuous wherever ∇ρ ≠ 0, and
  // modulo π it is φ, so under `half_turn` both references give the same input.
  auto command = [&](const Vector2d& gradient, bool descent_reference, double* u1, double* u2) {
    *u1 = -robot_.speed_gain_mps * sign(gradient.dot(g));
    *u2 = 0.0;
    if (gradient.x() != 0.0 || gradient.y() != 0.0) {
      const double reference =
          descent_reference ? wrap_to_two_pi(std::atan2(-gradient.y(), -gradient.x())) : heading_reference(gradient);
      const double e = heading_error(pose.heading_rad, reference, options_.heading_error);
      *u2 = -robot_.turn_gain_radps * sign(e);
    }
  };
  if (!reach) {
    out.goal_gradient = grad;
    command(grad, false, &out.u1_mps, &out.u2_radps);
    return out;
  }

  // The progress extension (docs/progress.md). While the target is out of reach (D > αR̃_i), the descent
  // direction −∂ρ/∂x_i of (46) must make a cosine of at least κ with the direction t to the waypoint: if it does
  // not, its component along t is raised until it does (its component across t, e.g. sliding along an obstacle's
  // avoidance term (22), is kept); a zero or non-finite gradient (a total balance, or every weight underflowed)
  // becomes −t. Only the direction enters (47)–(49), so the inputs stay ±k and ±k_θ.
  if (target.found && target.distance_m > reach_m) {
    Vector2d to_way = target.waypoint - x;
    if (!(to_way.norm() > 0.0)) to_way = target.target - x;
    const double to_way_norm = to_way.norm();
    if (to_way_norm > 0.0) {
      const Vector2d t = to_way / to_way_norm;
      const double kappa = options_.progress_min_cosine;
      const double norm = grad.norm();
      if (!std::isfinite(norm) || !(norm > 0.0)) {
        grad = -t;
      } else {
        const double along = -grad.dot(t);  // descent component towards the waypoint
        if (along < kappa * norm) {
          const Vector2d across = grad + along * t;
          const double across_norm = across.norm();
          if (kappa >= 1.0 || !(across_norm > 0.0)) {
            grad = -norm * t;
          } else {
            grad = across - (kappa / std::sqrt(1.0 - kappa * kappa)) * across_norm * t;
          }
        }
      }
    }
  }
  out.goal_gradient = grad;
  command(grad, true, &out.u1_mps, &out.u2_radps);

  // The paper's command at the same state, to report whether the extension changed it.
  Vector2d paper_grad;
  if (global_slot >= 0 && v[global_slot] != paper_value) {
    AttributeVector v_paper = v;
    v_paper[global_slot] = paper_value;
    AttributeVector w_paper;
    copula_.goal_and_weights(v_paper, &w_paper);
    b[static_cast<size_t>(Objective::kGlobalCoverage)] = paper_gradient;
    paper_grad = Vector2d::Zero();
    for (int k = 0; k < n; ++k)
      paper_grad += w_paper[k] * b[static_cast<size_t>(robot_.objectives[static_cast<size_t>(k)])];
  } else {
    if (global_slot >= 0) b[static_cast<size_t>(Objective::kGlobalCoverage)] = paper_gradient;
    paper_grad = Vector2d::Zero();
    for (int k = 0; k < n; ++k)
      paper_grad += out.weights[k] * b[static_cast<size_t>(robot_.objectives[static_cast<size_t>(k)])];
  }
  double paper_u1 = 0.0;
  double paper_u2 = 0.0;
  command(paper_grad, false, &paper_u1, &paper_u2);
  out.progress_changed = paper_u1 != out.u1_mps || paper_u2 != out.u2_radps;
  return out;
}

}  // namespace copulacov
