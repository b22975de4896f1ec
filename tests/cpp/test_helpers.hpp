#pragma once
/// @file
/// Small helpers shared by the GoogleTest files (not a test file itself: the glob takes test_*.cc only).

#include <cmath>
#include <functional>
#include <initializer_list>
#include <random>

#include "copulacov/types.hpp"

namespace copulacov::testing {

inline constexpr double kPi = 3.14159265358979323846;

inline AttributeVector attributes(std::initializer_list<double> values) {
  AttributeVector out(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double v : values) out[i++] = v;
  return out;
}

inline double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline int uniform_int(std::mt19937& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }

/// Central finite-difference gradient of a scalar function of a 2-D point.
inline Vector2d central_gradient(const std::function<double(const Vector2d&)>& f, const Vector2d& x, double step) {
  Vector2d g;
  for (int k = 0; k < 2; ++k) {
    Vector2d plus = x;
    Vector2d minus = x;
    plus[k] += step;
    minus[k] -= step;
    g[k] = (f(plus) - f(minus)) / (2.0 * step);
  }
  return g;
}

/// A random symmetric positive-definite 2×2 matrix with eigenvalues in roughly [0.2, 3].
inline Matrix2d random_spd(std::mt19937& rng) {
  const double angle = uniform(rng, 0.0, kPi);
  Matrix2d rotation;
  rotation << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  const Vector2d eig(uniform(rng, 0.2, 3.0), uniform(rng, 0.2, 3.0));
  Matrix2d P = rotation * eig.asDiagonal() * rotation.transpose();
  P(1, 0) = P(0, 1);  // exactly symmetric
  return P;
}

}  // namespace copulacov::testing
