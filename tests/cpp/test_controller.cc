// Controller (SPEC §3, eqs. 17, 45–49): heading reference, heading error options, the unicycle step, and
// RobotController::compute against a goal function assembled here from the objectives.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <thread>
#include <tuple>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/objectives.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::kPi;
using testing::uniform;
using testing::uniform_int;

double sign(double x) { return (x > 0.0) - (x < 0.0); }

// Distance of x to the nearest multiple of `period`, in units of the period.
double off_multiple(double x, double period) {
  const double q = x / period;
  return std::abs(q - std::round(q));
}

TEST(Controller, HeadingReferenceFollowsEquation49) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 1000; ++trial) {
    const Vector2d g(uniform(rng, -5, 5), uniform(rng, -5, 5));
    const double phi = heading_reference(g);
    EXPECT_NEAR(phi, kPi / 2.0 - std::atan(g.x() / g.y()), 1e-15);
    EXPECT_GE(phi, 0.0);
    EXPECT_LE(phi, kPi);
    // The direction of the gradient line: (cos φ, sin φ) is parallel to g.
    EXPECT_NEAR(g.x() * std::sin(phi) - g.y() * std::cos(phi), 0.0, 1e-12 * g.norm());
  }
  // ∂ρ/∂x2 = 0: φ = π/2 − sign(∂ρ/∂x1)·π/2.
  EXPECT_DOUBLE_EQ(heading_reference({2.0, 0.0}), 0.0);
  EXPECT_DOUBLE_EQ(heading_reference({-2.0, 0.0}), kPi);
  EXPECT_DOUBLE_EQ(heading_reference({0.0, 0.0}), kPi / 2.0);
  EXPECT_DOUBLE_EQ(heading_reference({-3.0, -0.0}), kPi);
  EXPECT_DOUBLE_EQ(heading_reference({0.0, 1.0}), kPi / 2.0);
  EXPECT_DOUBLE_EQ(heading_reference({0.0, -1.0}), kPi / 2.0);
  EXPECT_NEAR(heading_reference({1.0, 1.0}), kPi / 4.0, 1e-15);
  EXPECT_NEAR(heading_reference({-1.0, -1.0}), kPi / 4.0, 1e-15);
  EXPECT_NEAR(heading_reference({-1.0, 1.0}), 3.0 * kPi / 4.0, 1e-15);
}

TEST(Controller, HeadingErrorOptions) {
  std::mt19937 rng(22);
  for (int trial = 0; trial < 2000; ++trial) {
    const bool wide = trial % 2 == 1;
    const double theta = wide ? uniform(rng, -20, 20) : uniform(rng, 0.0, 2.0 * kPi);
    const double phi = wide ? uniform(rng, -20, 20) : uniform(rng, 0.0, kPi);
    const double e = theta - phi;
    const double wrap = heading_error(theta, phi, HeadingError::kWrap);
    EXPECT_GT(wrap, -kPi);
    EXPECT_LE(wrap, kPi);
    EXPECT_LT(off_multiple(e - wrap, 2.0 * kPi), 1e-12);
    const double half = heading_error(theta, phi, HeadingError::kHalfTurn);
    EXPECT_GT(half, -kPi / 2.0);
    EXPECT_LE(half, kPi / 2.0);
    EXPECT_LT(off_multiple(e - half, kPi), 1e-12);
    EXPECT_EQ(heading_error(theta, phi, HeadingError::kLiteral), e);
  }
  // The ends of the intervals.
  EXPECT_DOUBLE_EQ(heading_error(kPi, 0.0, HeadingError::kWrap), kPi);
  EXPECT_DOUBLE_EQ(heading_error(0.0, kPi, HeadingError::kWrap), kPi);  // −π ↦ π
  EXPECT_DOUBLE_EQ(heading_error(kPi / 2.0, 0.0, HeadingError::kHalfTurn), kPi / 2.0);
  EXPECT_DOUBLE_EQ(heading_error(0.0, kPi / 2.0, HeadingError::kHalfTurn), kPi / 2.0);  // −π/2 ↦ π/2
  EXPECT_NEAR(heading_error(kPi, 0.0, HeadingError::kHalfTurn), 0.0, 1e-15);            // φ + π is as good as φ
  EXPECT_NEAR(heading_error(1.5 * kPi, 0.25 * kPi, HeadingError::kHalfTurn), 0.25 * kPi, 1e-15);
  EXPECT_NEAR(heading_error(1.5 * kPi, 0.25 * kPi, HeadingError::kWrap), -0.75 * kPi, 1e-15);
  EXPECT_DOUBLE_EQ(heading_error(1.5 * kPi, 0.25 * kPi, HeadingError::kLiteral), 1.25 * kPi);
}

TEST(Controller, HeadingVectorIsCosAndSinWhateverWasAskedBefore) {
  // The remembered values must never be another heading's: many headings (more than the 64 entries, so
  // entries are overwritten), each asked for again at random later times, in several threads at once.
  auto check = [](unsigned seed, int* failures) {
    std::mt19937 rng(seed);
    std::vector<double> headings;
    for (int k = 0; k < 300; ++k) {
      // Each with neighbours one ulp and a few bits away, which some entries must hold in turn.
      const double h = uniform(rng, -10.0, 10.0);
      headings.push_back(h);
      headings.push_back(std::nextafter(h, 20.0));
      std::uint64_t bits;
      std::memcpy(&bits, &h, sizeof bits);
      for (std::uint64_t flip : {0x1ull, 0xffull, 0x10000ull}) {
        const std::uint64_t b = bits ^ flip;
        double other;
        std::memcpy(&other, &b, sizeof other);
        headings.push_back(other);
      }
    }
    headings.push_back(0.0);
    headings.push_back(-0.0);
    headings.push_back(std::nextafter(1.0, 2.0));
    headings.push_back(1.0);
    for (int t = 0; t < 20000; ++t) {
      const double h = headings[static_cast<size_t>(uniform_int(rng, 0, static_cast<int>(headings.size()) - 1))];
      const Vector2d g = heading_vector(h);
      *failures += !(g.x() == std::cos(h) && g.y() == std::sin(h) && std::signbit(g.y()) == std::signbit(std::sin(h)));
    }
    *failures += !heading_vector(std::numeric_limits<double>::quiet_NaN()).array().isNaN().all();
    *failures += !heading_vector(std::numeric_limits<double>::infinity()).array().isNaN().all();
  };
  std::vector<int> failures(4, 0);
  std::vector<std::thread> threads;
  for (unsigned t = 0; t < 4; ++t) threads.emplace_back(check, 100 + t, &failures[t]);
  for (auto& t : threads) t.join();
  for (int f : failures) EXPECT_EQ(f, 0);
}

TEST(Controller, UnicycleStepIsExplicitEuler) {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 2000; ++trial) {
    Pose pose;
    pose.position_m = Vector2d(uniform(rng, -10, 10), uniform(rng, -10, 10));
    pose.heading_rad = uniform(rng, 0.0, 2.0 * kPi);
    const double u1 = uniform(rng, -1.5, 1.5);
    const double u2 = uniform(rng, -3.0, 3.0);
    const double dt = uniform(rng, 0.001, 0.5);
    const Pose next = unicycle_step(pose, u1, u2, dt);
    // (17): ẋ1 = u1 cos θ, ẋ2 = u1 sin θ, θ̇ = u2, positions from the heading at the start of the step.
    EXPECT_NEAR(next.position_m.x(), pose.position_m.x() + u1 * dt * std::cos(pose.heading_rad), 1e-14);
    EXPECT_NEAR(next.position_m.y(), pose.position_m.y() + u1 * dt * std::sin(pose.heading_rad), 1e-14);
    EXPECT_GE(next.heading_rad, 0.0);
    EXPECT_LT(next.heading_rad, 2.0 * kPi);
    EXPECT_LT(off_multiple(next.heading_rad - (pose.heading_rad + u2 * dt), 2.0 * kPi), 1e-12);
  }
  // Wrapping across 0 and 2π.
  Pose p0;
  p0.heading_rad = 0.05;
  EXPECT_NEAR(unicycle_step(p0, 0.0, -1.0, 0.1).heading_rad, 2.0 * kPi - 0.05, 1e-14);
  p0.heading_rad = 2.0 * kPi - 0.05;
  EXPECT_NEAR(unicycle_step(p0, 0.0, 1.0, 0.1).heading_rad, 0.05, 1e-14);
  p0.heading_rad = 0.0;
  const double tiny = unicycle_step(p0, 0.0, -1e-20, 1.0).heading_rad;  // θ + u2·dt rounds to 2π
  EXPECT_GE(tiny, 0.0);
  EXPECT_LT(tiny, 2.0 * kPi);
  for (double a : {-1e-18, 2.0 * kPi, 4.0 * kPi, -2.0 * kPi, 7.0, -7.0}) {
    const double w = wrap_to_two_pi(a);
    EXPECT_GE(w, 0.0) << a;
    EXPECT_LT(w, 2.0 * kPi) << a;
    EXPECT_LT(off_multiple(w - a, 2.0 * kPi), 1e-12) << a;
  }
}

// ---- RobotController::compute. ----

DomainConfig small_domain() {
  DomainConfig d;
  d.min_m = {0.0, 0.0};
  d.max_m = {4.0, 4.0};
  d.grid.origin = d.min_m;
  d.grid.spacing = 0.1;
  d.grid.nx = 41;
  d.grid.ny = 41;
  d.c_star = 1.0;
  d.d_max_m = 4.0 * std::sqrt(2.0);
  d.centroid_m = {2.0, 2.0};
  return d;
}

RobotConfig test_robot() {
  RobotConfig r;
  r.name = "dut";
  r.speed_gain_mps = 0.8;
  r.turn_gain_radps = 1.3;
  r.sensing_radius_m = 0.5;
  r.sensing_peak = 1.0;
  r.avoidance_radius_m = 0.1;
  r.detection_radius_m = 0.6;
  r.communication_radius_m = 1.5;
  return r;
}

Vector2d random_direction(std::mt19937& rng) {
  const double a = uniform(rng, 0.0, 2.0 * kPi);
  return {std::cos(a), std::sin(a)};
}

struct World {
  std::vector<Vector2d> robots;
  std::vector<ObstacleConfig> obstacles;
  CoverageMap map;
};

// Robot 0 near the centre; robot 1 inside its detection band, robot 2 beyond R̂ (proximity active);
// an obstacle with a random P inside its detection band. The map is either covered around robot 0
// (global coverage active) or random (dynamic coverage active).
World random_world(std::mt19937& rng, const DomainConfig& domain, bool covered_near_robot) {
  World w;
  const Vector2d x(uniform(rng, 1.6, 2.4), uniform(rng, 1.6, 2.4));
  w.robots = {x, x + uniform(rng, 0.2, 0.55) * random_direction(rng),
              x + uniform(rng, 1.6, 2.2) * random_direction(rng)};
  ObstacleConfig o;
  o.weight_matrix = testing::random_spd(rng);
  const Vector2d u = random_direction(rng);
  o.position_m = x + uniform(rng, 0.15, 0.55) / std::sqrt(u.dot(o.weight_matrix * u)) * u;
  o.avoidance_radius_m = 0.1;
  o.detection_radius_m = 0.6;
  w.obstacles = {o};
  w.map = CoverageMap(domain.grid, domain.c_star);
  for (int j = 0; j < domain.grid.ny; ++j) {
    for (int i = 0; i < domain.grid.nx; ++i) {
      const double d = (domain.grid.point(i, j) - x).norm();
      const double q =
          covered_near_robot ? (d < 0.8 ? uniform(rng, 1.0, 1.5) : uniform(rng, 0.0, 1.2)) : uniform(rng, 0.0, 1.3);
      w.map.set(domain.grid.index(i, j), q);
    }
  }
  return w;
}

// The objective values of robot 0 at x, from the objective functions (map and target held fixed).
AttributeVector objective_values(const RobotConfig& r, const DomainConfig& domain, const World& w, const Vector2d& x,
                                 const Vector2d& target, double coverage_value) {
  AttributeVector v(static_cast<Eigen::Index>(r.objectives.size()));
  for (size_t k = 0; k < r.objectives.size(); ++k) {
    double value = 0.0;
    switch (r.objectives[k]) {
      case Objective::kAvoidance:
        for (size_t j = 1; j < w.robots.size(); ++j)
          value += avoidance_value(x, w.robots[j], r.avoidance_radius_m, r.detection_radius_m, r.weight_matrix);
        for (const auto& o : w.obstacles)
          value += avoidance_value(x, o.position_m, o.avoidance_radius_m, o.detection_radius_m, o.weight_matrix);
        break;
      case Objective::kProximity:
        for (size_t j = 1; j < w.robots.size(); ++j) value += proximity_value(x, w.robots[j], r.communication_radius_m);
        break;
      case Objective::kCoverage:
        value = coverage_value;
        break;
      case Objective::kGlobalCoverage:
        value = global_coverage_value(x, target, r.sensing_radius_m, domain.d_max_m);
        break;
    }
    v[static_cast<Eigen::Index>(k)] = value;
  }
  return v;
}

struct ObjectiveSet {
  std::vector<Objective> objectives;
  std::vector<double> indifference;
};

TEST(Controller, ComputeMatchesGoalBuiltFromObjectives) {
  const DomainConfig domain = small_domain();
  const std::vector<ObjectiveSet> sets{
      {{Objective::kAvoidance, Objective::kProximity, Objective::kCoverage, Objective::kGlobalCoverage},
       {0.3, 0.65, 0.01, 0.01}},
      {{Objective::kGlobalCoverage, Objective::kAvoidance, Objective::kProximity}, {0.01, 0.3, 0.65}},
      {{Objective::kCoverage, Objective::kAvoidance}, {0.05, 0.4}},
  };
  std::mt19937 rng(24);
  int active_global = 0;
  int active_coverage = 0;
  int unsolvable = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const ObjectiveSet& set = sets[static_cast<size_t>(trial % 3)];
    RobotConfig robot = test_robot();
    robot.objectives = set.objectives;
    robot.indifference = set.indifference;
    // Every generator family; (16) may have no solution for a family (Gumbel), then the controller refuses.
    robot.copula_family = generator_families()[static_cast<size_t>((trial / 3) % 4)];
    robot.copula_parameter = robot.copula_family == "gumbel" ? uniform(rng, 1.0, 3.0)
                             : robot.copula_family == "amh"  ? uniform(rng, 0.0, 0.9)
                                                             : uniform(rng, 0.5, 3.0);
    ControllerOptions options;
    options.progress = Progress::kPaper;  // the goal assembled here is the paper's (45)–(49)
    options.heading_error =
        std::vector<HeadingError>{HeadingError::kWrap, HeadingError::kHalfTurn,
                                  HeadingError::kLiteral}[static_cast<size_t>(uniform_int(rng, 0, 2))];
    options.coverage_scaling = uniform_int(rng, 0, 1) ? CoverageScaling::kRaw : CoverageScaling::kNormalized;
    const World world = random_world(rng, domain, trial % 2 == 0);
    Pose pose;
    pose.position_m = world.robots[0];
    pose.heading_rad = uniform(rng, 0.0, 2.0 * kPi);
    std::unique_ptr<RobotController> built;
    try {
      built = std::make_unique<RobotController>(robot, domain, options);
    } catch (const InputError&) {
      ++unsolvable;
      continue;
    }
    const RobotController& dut = *built;
    const ControlOutput out = dut.compute(0, pose, world.robots, world.obstacles, world.map);
    SCOPED_TRACE(::testing::Message() << "trial " << trial);

    // Coverage error (29), raw and normalised by e(0) = n·C*³·h² (SPEC [R7]).
    const double e = coverage_error(domain.grid, world.map.values(), domain.c_star);
    const double e0 = domain.grid.cells() * 0.01;
    EXPECT_NEAR(out.coverage_error, e, 1e-9 * e0);
    EXPECT_NEAR(out.coverage_error_normalized, e / e0, 1e-9);
    const bool normalized = options.coverage_scaling == CoverageScaling::kNormalized;
    const double coverage_value = normalized ? e / e0 : e;

    // Nearest uncovered point: Algorithm 1 on the robot's own map.
    const NearestUncovered nearest =
        find_nearest_uncovered(domain.grid, world.map.values(), domain.c_star, pose.position_m, domain.d_max_m,
                               domain.centroid_m, NearestUncoveredMethod::kDiamond);
    EXPECT_EQ(out.nearest.found, nearest.found);
    EXPECT_NEAR((out.nearest.point - nearest.point).norm(), 0.0, 1e-12);

    // Values, goal (43) and weights against an independently built copula.
    const UtilityCopula copula(
        Eigen::Map<const Eigen::VectorXd>(set.indifference.data(), static_cast<Eigen::Index>(set.indifference.size())),
        make_generator(robot.copula_family, robot.copula_parameter, static_cast<int>(set.indifference.size())));
    auto goal_at = [&](const Vector2d& x) {
      return copula.goal(objective_values(robot, domain, world, x, nearest.point, coverage_value));
    };
    const AttributeVector v = objective_values(robot, domain, world, pose.position_m, nearest.point, coverage_value);
    for (int kind = 0; kind < kNumObjectiveKinds; ++kind) {
      const auto it = std::find(set.objectives.begin(), set.objectives.end(), static_cast<Objective>(kind));
      if (it == set.objectives.end()) {
        EXPECT_TRUE(std::isnan(out.values[static_cast<size_t>(kind)])) << "unused objective " << kind;
      } else {
        const double want = v[it - set.objectives.begin()];
        EXPECT_NEAR(out.values[static_cast<size_t>(kind)], want, 1e-9 * (1.0 + std::abs(want))) << "objective " << kind;
      }
    }
    EXPECT_NEAR(out.goal, copula.goal(v), 1e-12 * (1.0 + out.goal));
    EXPECT_NEAR(out.copula_value(), std::exp(-copula.goal(v)), 1e-12);
    const AttributeVector c = copula.goal_weights(v);
    ASSERT_EQ(out.weights.size(), c.size());
    for (Eigen::Index k = 0; k < c.size(); ++k) EXPECT_NEAR(out.weights[k], c[k], 1e-12 * (1.0 + c[k]));

    // (46): ∂ρ/∂x = Σ c_k b_k. The finite difference (map and x̃* fixed) covers every term but the coverage
    // one, whose b_3 = −a_i (÷ e(0) when normalised) by definition (SPEC [R6]).
    Vector2d coverage_term = Vector2d::Zero();
    const auto cov = std::find(set.objectives.begin(), set.objectives.end(), Objective::kCoverage);
    if (cov != set.objectives.end()) {
      const Vector2d a = coverage_direction(domain.grid, world.map.values(), domain.c_star, pose.position_m,
                                            robot.sensing_peak, robot.sensing_radius_m);
      coverage_term = c[cov - set.objectives.begin()] * (-a / (normalized ? e0 : 1.0));
    }
    const Vector2d fd = testing::central_gradient(goal_at, pose.position_m, 1e-7);
    const Vector2d expected = fd + coverage_term;
    if (coverage_term.norm() > 1e-3 * (1.0 + expected.norm())) ++active_coverage;
    EXPECT_NEAR((out.goal_gradient - expected).norm(), 0.0, 1e-5 * (1.0 + expected.norm()))
        << "got " << out.goal_gradient.transpose() << " want " << expected.transpose();
    const auto glob = std::find(set.objectives.begin(), set.objectives.end(), Objective::kGlobalCoverage);
    if (glob != set.objectives.end() && v[glob - set.objectives.begin()] > 0.0 &&
        c[glob - set.objectives.begin()] > 1e-3) {
      ++active_global;
    }

    // (47)–(48): bang-bang inputs from the gradient.
    const Vector2d g(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
    const Vector2d grad = out.goal_gradient;
    EXPECT_EQ(out.u1_mps, -robot.speed_gain_mps * sign(grad.dot(g)));
    const double phi =
        grad.y() == 0.0 ? kPi / 2.0 - sign(grad.x()) * kPi / 2.0 : kPi / 2.0 - std::atan(grad.x() / grad.y());
    const double E = heading_error(pose.heading_rad, phi, options.heading_error);
    EXPECT_EQ(out.u2_radps, -robot.turn_gain_radps * sign(E));
    EXPECT_EQ(std::abs(out.u2_radps), robot.turn_gain_radps);
    EXPECT_EQ(std::abs(out.u1_mps), robot.speed_gain_mps);
  }
  EXPECT_GT(active_global, 20);    // the global-coverage term was exercised
  EXPECT_GT(active_coverage, 20);  // and so was a non-negligible dynamic-coverage one
  EXPECT_LT(unsolvable, 20);
}

TEST(Controller, HeadingErrorOptionDecidesTurnDirection) {
  // One robot pulled by proximity towards +x; heading π/2 + 0.3 (pointing up-left).
  const DomainConfig domain = small_domain();
  RobotConfig robot = test_robot();
  robot.objectives = {Objective::kProximity};
  robot.indifference = {0.0};
  const std::vector<Vector2d> positions{{1.0, 2.0}, {3.0, 2.0}};  // 2 m apart, R̂ = 1.5
  const CoverageMap map(domain.grid, domain.c_star);
  Pose pose{{1.0, 2.0}, kPi / 2.0 + 0.3};
  // ∇ρ ∝ x_0 − x_1 = (−2, 0): φ = π. wrap: E = θ − π = −(π/2 − 0.3) < 0 → u2 = +k_θ;
  // half_turn: E ≡ θ − π mod π = π/2 + 0.3 − π ↦ (−π/2, π/2]: −π/2 + 0.3 < 0 → u2 = +k_θ as well;
  // literal: same sign here. With θ = π/2 − 0.3, wrap gives E = −π/2 − 0.3 → +k_θ, half_turn E = π/2 − 0.3 → −k_θ.
  ControllerOptions options;
  options.progress = Progress::kPaper;  // (48)–(49) as printed
  for (auto [heading, option, want] :
       std::vector<std::tuple<double, HeadingError, double>>{{kPi / 2.0 + 0.3, HeadingError::kWrap, 1.0},
                                                             {kPi / 2.0 + 0.3, HeadingError::kHalfTurn, 1.0},
                                                             {kPi / 2.0 - 0.3, HeadingError::kWrap, 1.0},
                                                             {kPi / 2.0 - 0.3, HeadingError::kHalfTurn, -1.0},
                                                             {kPi / 2.0 - 0.3, HeadingError::kLiteral, 1.0},
                                                             {2.0 * kPi - 0.1, HeadingError::kWrap, -1.0},
                                                             {2.0 * kPi - 0.1, HeadingError::kLiteral, -1.0}}) {
    options.heading_error = option;
    pose.heading_rad = heading;
    const RobotController dut(robot, domain, options);
    const ControlOutput out = dut.compute(0, pose, positions, {}, map);
    EXPECT_EQ(out.u2_radps, want * robot.turn_gain_radps)
        << "heading " << heading << " option " << static_cast<int>(option);
    // Moving along g = (cos θ, sin θ) with cos θ > 0 approaches robot 1: forward; cos θ < 0: reverse.
    EXPECT_EQ(out.u1_mps, std::cos(heading) > 0.0 ? robot.speed_gain_mps : -robot.speed_gain_mps);
    EXPECT_TRUE(std::isnan(out.values[0]));
    EXPECT_TRUE(std::isnan(out.values[2]));
    EXPECT_TRUE(std::isnan(out.values[3]));
    EXPECT_NEAR(out.values[1], std::pow(4.0 - 2.25, 2), 1e-12);
  }
}

TEST(Controller, ZeroGradientGivesZeroInputs) {
  const DomainConfig domain = small_domain();
  CoverageMap covered(domain.grid, domain.c_star);
  for (int c = 0; c < domain.grid.cells(); ++c) covered.set(c, 1.0);
  const Pose pose{{2.1, 1.9}, 1.0};  // within R̃ = 0.5 of the centroid
  for (Objective objective : {Objective::kCoverage, Objective::kGlobalCoverage}) {
    RobotConfig robot = test_robot();
    robot.objectives = {objective};
    robot.indifference = {0.0};
    const RobotController dut(robot, domain, ControllerOptions{});
    const ControlOutput out = dut.compute(0, pose, {pose.position_m}, {}, covered);
    EXPECT_EQ(out.goal_gradient, Vector2d::Zero());
    EXPECT_EQ(out.u1_mps, 0.0);
    EXPECT_EQ(out.u2_radps, 0.0);
    EXPECT_FALSE(out.nearest.found);
    EXPECT_EQ(out.nearest.point, domain.centroid_m);
    EXPECT_EQ(out.values[static_cast<size_t>(objective)], 0.0);
    EXPECT_EQ(out.goal, 0.0);
    EXPECT_TRUE(std::isnan(out.values[static_cast<size_t>(Objective::kAvoidance)]));
  }
}

TEST(Controller, InvalidConfigurationThrows) {
  const DomainConfig domain = small_domain();
  RobotConfig robot = test_robot();
  robot.indifference = {0.3, 0.65, 0.01};  // four objectives, three probabilities
  EXPECT_THROW(RobotController(robot, domain, ControllerOptions{}), InputError);
  robot.indifference = {0.9, 0.9, 0.9, 0.9};  // (16) unsolvable
  EXPECT_THROW(RobotController(robot, domain, ControllerOptions{}), InputError);
  robot.indifference = {0.3, 0.65, 0.01, 0.01};
  robot.copula_parameter = 0.0;
  EXPECT_THROW(RobotController(robot, domain, ControllerOptions{}), InputError);
  robot.copula_parameter = 1.0;
  EXPECT_NO_THROW(RobotController(robot, domain, ControllerOptions{}));
}

}  // namespace
}  // namespace copulacov
