// Objectives and their gradients (SPEC §2, eqs. 18–38): values against the formulas written here,
// gradients against central finite differences of the values.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "copulacov/objectives.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::central_gradient;
using testing::random_spd;
using testing::uniform;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Random unit-P-norm direction scaled to P-distance `d`: ‖z‖_P = d.
Vector2d at_p_distance(std::mt19937& rng, const Matrix2d& P, double d) {
  const double angle = uniform(rng, 0.0, 2.0 * testing::kPi);
  const Vector2d u(std::cos(angle), std::sin(angle));
  return d / std::sqrt(u.dot(P * u)) * u;
}

double relative_gap(const Vector2d& a, const Vector2d& b) { return (a - b).norm() / (1.0 + b.norm()); }

TEST(Objectives, WeightedNorm) {
  Matrix2d P;
  P << 2.0, 0.5, 0.5, 1.0;
  const Vector2d z(1.0, -2.0);
  // zᵀPz = 2·1 + 2·0.5·(1)(−2) + 1·4 = 4.
  EXPECT_DOUBLE_EQ(weighted_norm_sq(z, P), 4.0);
  EXPECT_DOUBLE_EQ(weighted_norm_sq(z, Matrix2d::Identity()), 5.0);
}

TEST(Objectives, AvoidanceValueFollowsFormula) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 500; ++trial) {
    const double r = uniform(rng, 0.05, 0.5);
    const double R = r + uniform(rng, 0.05, 1.0);
    const Matrix2d P = trial % 2 ? random_spd(rng) : Matrix2d::Identity();
    const Vector2d x_j(uniform(rng, -5, 5), uniform(rng, -5, 5));
    const double d = uniform(rng, 0.0, 1.5 * R);
    const Vector2d x_i = x_j + at_p_distance(rng, P, d);
    const Vector2d z = x_i - x_j;
    const double s = z.dot(P * z);
    const double value = avoidance_value(x_i, x_j, r, R, P);
    if (s <= r * r) {
      EXPECT_EQ(value, kInf) << "s=" << s;  // SPEC [R3]: a collision, never silently 0
    } else if (s >= R * R) {
      EXPECT_EQ(value, 0.0);
      EXPECT_EQ(avoidance_gradient(x_i, x_j, r, R, P), Vector2d::Zero());
    } else {
      const double q = std::min(0.0, (s - R * R) / (s - r * r));
      EXPECT_NEAR(value, q * q, 1e-12 * (1.0 + q * q));
      EXPECT_GT(value, 0.0);
    }
  }
  // Exactly on the avoidance and detection circles (exact binary values).
  const Vector2d origin(1.0, 2.0);
  EXPECT_EQ(avoidance_value(origin + Vector2d(0.5, 0.0), origin, 0.5, 1.0, Matrix2d::Identity()), kInf);
  EXPECT_EQ(avoidance_value(origin, origin, 0.5, 1.0, Matrix2d::Identity()), kInf);
  EXPECT_EQ(avoidance_value(origin + Vector2d(0.0, 1.0), origin, 0.5, 1.0, Matrix2d::Identity()), 0.0);
  EXPECT_EQ(avoidance_value(origin + Vector2d(0.0, 3.0), origin, 0.5, 1.0, Matrix2d::Identity()), 0.0);
  // P-weighting: Euclidean distance 0.6 > r but ‖·‖_P = 0.6·√0.5 < r = 0.5 → collision.
  Matrix2d P;
  P << 1.0, 0.0, 0.0, 0.5;
  EXPECT_EQ(avoidance_value(origin + Vector2d(0.0, 0.6), origin, 0.5, 1.0, P), kInf);
  EXPECT_LT(avoidance_value(origin + Vector2d(0.6, 0.0), origin, 0.5, 1.0, P), kInf);
}

TEST(Objectives, AvoidanceGradientMatchesFiniteDifferences) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 500; ++trial) {
    const double r = uniform(rng, 0.05, 0.5);
    const double R = r + uniform(rng, 0.1, 1.0);
    const Matrix2d P = random_spd(rng);
    const Vector2d x_j(uniform(rng, -5, 5), uniform(rng, -5, 5));
    // Inside the band r < ‖·‖_P < R, away from its edges.
    const double d = r + uniform(rng, 0.05, 0.95) * (R - r);
    const Vector2d x_i = x_j + at_p_distance(rng, P, d);
    const Vector2d g = avoidance_gradient(x_i, x_j, r, R, P);
    const Vector2d fd = central_gradient([&](const Vector2d& x) { return avoidance_value(x, x_j, r, R, P); }, x_i,
                                         1e-7 * (d - r + 1e-3));
    EXPECT_LT(relative_gap(g, fd), 1e-5) << "trial " << trial << " d=" << d << " r=" << r << " R=" << R;
    // The gradient points away from x_j in the P metric: moving along it increases v.
    EXPECT_LT(g.dot(P * (x_i - x_j)), 0.0);
  }
  // Zero inside the avoidance region (the formula is undefined there).
  EXPECT_EQ(avoidance_gradient(Vector2d(0.05, 0.0), Vector2d::Zero(), 0.1, 0.6, Matrix2d::Identity()),
            Vector2d::Zero());
}

TEST(Objectives, ProximityValueAndGradient) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 500; ++trial) {
    const double R_hat = uniform(rng, 0.5, 8.0);
    const Vector2d x_j(uniform(rng, -5, 5), uniform(rng, -5, 5));
    const double angle = uniform(rng, 0.0, 2.0 * testing::kPi);
    const double d = uniform(rng, 0.0, 2.0 * R_hat);
    const Vector2d x_i = x_j + d * Vector2d(std::cos(angle), std::sin(angle));
    const double m = std::max(0.0, (x_i - x_j).squaredNorm() - R_hat * R_hat);
    EXPECT_NEAR(proximity_value(x_i, x_j, R_hat), m * m, 1e-12 * (1.0 + m * m));
    const Vector2d g = proximity_gradient(x_i, x_j, R_hat);
    if (d < R_hat) {
      EXPECT_EQ(g, Vector2d::Zero());
      EXPECT_EQ(proximity_value(x_i, x_j, R_hat), 0.0);
    } else {
      const Vector2d fd =
          central_gradient([&](const Vector2d& x) { return proximity_value(x, x_j, R_hat); }, x_i, 1e-6);
      EXPECT_LT(relative_gap(g, fd), 1e-6) << "trial " << trial;
    }
  }
}

TEST(Objectives, GlobalCoverageValueAndGradient) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 500; ++trial) {
    const double radius = uniform(rng, 0.3, 1.5);
    const double d_max = uniform(rng, 3.0, 15.0);
    const Vector2d target(uniform(rng, 0, 10), uniform(rng, 0, 10));
    const double angle = uniform(rng, 0.0, 2.0 * testing::kPi);
    const double d = uniform(rng, 0.0, d_max);
    const Vector2d x = target + d * Vector2d(std::cos(angle), std::sin(angle));
    const double m = std::max(0.0, (x - target).squaredNorm() - radius * radius);
    EXPECT_NEAR(global_coverage_value(x, target, radius, d_max), m * m / (d_max * d_max), 1e-12 * (1.0 + m * m));
    const Vector2d g = global_coverage_gradient(x, target, radius, d_max);
    if (d < radius) {
      EXPECT_EQ(g, Vector2d::Zero());
    } else {
      const Vector2d fd =
          central_gradient([&](const Vector2d& p) { return global_coverage_value(p, target, radius, d_max); }, x, 1e-6);
      EXPECT_LT(relative_gap(g, fd), 1e-6) << "trial " << trial;
      // Pulls the robot towards the target.
      EXPECT_GT(g.dot(x - target), 0.0);
    }
  }
}

TEST(Objectives, SensingAndPenalty) {
  // S(p) = (M/R̃⁴)·max{0, R̃² − p}² (27) at a few points.
  EXPECT_DOUBLE_EQ(sensing(0.0, 1.0, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(sensing(0.25, 1.0, 1.0), 0.5625);
  EXPECT_DOUBLE_EQ(sensing(0.25, 2.0, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(sensing(1.0, 1.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(sensing(4.0, 1.0, 1.0), 0.0);
  EXPECT_NEAR(sensing(0.1, 3.0, 0.65), 3.0 / std::pow(0.65, 4) * std::pow(0.65 * 0.65 - 0.1, 2), 1e-14);
  // dS/dp against central differences in p.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const double M = uniform(rng, 0.5, 3.0);
    const double radius = uniform(rng, 0.3, 2.0);
    const double p = uniform(rng, 0.0, 1.3 * radius * radius);
    const double h = 1e-7;
    if (std::abs(p - radius * radius) < 2 * h) continue;
    const double fd = (sensing(p + h, M, radius) - sensing(p - h, M, radius)) / (2 * h);
    EXPECT_NEAR(sensing_derivative(p, M, radius), fd, 1e-6 * (1.0 + std::abs(fd)));
    EXPECT_LE(sensing_derivative(p, M, radius), 0.0);
  }
  // h(z) = max{0, z}³ and h′(z) = 3 max{0, z}² of (29).
  EXPECT_DOUBLE_EQ(coverage_penalty(0.5), 0.125);
  EXPECT_DOUBLE_EQ(coverage_penalty(-0.5), 0.0);
  EXPECT_DOUBLE_EQ(coverage_penalty_derivative(0.5), 0.75);
  EXPECT_DOUBLE_EQ(coverage_penalty_derivative(-0.5), 0.0);
}

}  // namespace
}  // namespace copulacov
