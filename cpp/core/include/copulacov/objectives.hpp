#pragma once
/// @file
/// The four objectives of robot i and their closed-form gradients (SPEC §2, eqs. 18–38).
/// Each function takes positions in metres; gradients are with respect to x_i.

#include "copulacov/types.hpp"

namespace copulacov {

/// Squared weighted norm ‖z‖²_P = zᵀPz (SPEC [R2]).
inline double weighted_norm_sq(const Vector2d& z, const Matrix2d& P) { return z.dot(P * z); }

/// Avoidance (18)–(22) of x_i from x_j with avoidance radius r < detection radius R, weight P:
/// s = ‖x_i − x_j‖²_P, v = (min{0, (s − R²)/(s − r²)})².
/// For s ≤ r² (inside the avoidance region, SPEC [R3]) the formula is undefined: value is +∞ and the
/// gradient zero; callers record such states as safety violations.
double avoidance_value(const Vector2d& x_i, const Vector2d& x_j, double r, double R, const Matrix2d& P);
/// Gradient (22): 4(R² − r²)(s − R²)/(s − r²)³ · P(x_i − x_j) for r² < s < R², zero otherwise.
Vector2d avoidance_gradient(const Vector2d& x_i, const Vector2d& x_j, double r, double R, const Matrix2d& P);

/// Proximity (23)–(24): v = max{0, ‖x_i − x_j‖² − R̂²}².
double proximity_value(const Vector2d& x_i, const Vector2d& x_j, double R_hat);
/// Gradient (26): 4·max{0, ‖x_i − x_j‖² − R̂²}·(x_i − x_j).
Vector2d proximity_gradient(const Vector2d& x_i, const Vector2d& x_j, double R_hat);

/// Sensing function (27): S(p) = (M / R̃⁴)·max{0, R̃² − p}², p = squared distance to the robot.
inline double sensing(double distance_sq, double peak, double sensing_radius) {
  const double r2 = sensing_radius * sensing_radius;
  const double m = r2 - distance_sq;
  return m > 0.0 ? peak / (r2 * r2) * m * m : 0.0;
}
/// dS/dp = −2(M/R̃⁴)·max{0, R̃² − p} (SPEC [R6]).
inline double sensing_derivative(double distance_sq, double peak, double sensing_radius) {
  const double r2 = sensing_radius * sensing_radius;
  const double m = r2 - distance_sq;
  return m > 0.0 ? -2.0 * peak / (r2 * r2) * m : 0.0;
}

/// Global coverage (37): v = max{0, ‖x_i − x̃*‖² − R̃²}² / d_max², x̃* the nearest uncovered point.
double global_coverage_value(const Vector2d& x_i, const Vector2d& target, double sensing_radius, double d_max);
/// Gradient (38): (4/d_max²)·max{0, ‖x_i − x̃*‖² − R̃²}·(x_i − x̃*).
Vector2d global_coverage_gradient(const Vector2d& x_i, const Vector2d& target, double sensing_radius, double d_max);

/// Coverage error penalty h(z) = max{0, z}³ of (29) and its derivative h′(z) = 3 max{0, z}².
inline double coverage_penalty(double z) { return z > 0.0 ? z * z * z : 0.0; }
inline double coverage_penalty_derivative(double z) { return z > 0.0 ? 3.0 * z * z : 0.0; }

}  // namespace copulacov
