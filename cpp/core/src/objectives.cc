#include "copulacov/objectives.hpp"

#include <limits>

namespace copulacov {

double avoidance_value(const Vector2d& x_i, const Vector2d& x_j, double r, double R, const Matrix2d& P) {
  const double s = weighted_norm_sq(x_i - x_j, P);
  const double r2 = r * r;
  const double R2 = R * R;
  if (s <= r2) return std::numeric_limits<double>::infinity();  // SPEC [R3]
  if (s >= R2) return 0.0;
  const double q = (s - R2) / (s - r2);
  return q * q;
}

Vector2d avoidance_gradient(const Vector2d& x_i, const Vector2d& x_j, double r, double R, const Matrix2d& P) {
  const Vector2d d = x_i - x_j;
  const double s = weighted_norm_sq(d, P);
  const double r2 = r * r;
  const double R2 = R * R;
  if (s <= r2 || s >= R2) return Vector2d::Zero();
  const double denom = s - r2;
  return (4.0 * (R2 - r2) * (s - R2) / (denom * denom * denom)) * (P * d);
}

double proximity_value(const Vector2d& x_i, const Vector2d& x_j, double R_hat) {
  const double m = (x_i - x_j).squaredNorm() - R_hat * R_hat;
  return m > 0.0 ? m * m : 0.0;
}

Vector2d proximity_gradient(const Vector2d& x_i, const Vector2d& x_j, double R_hat) {
  const Vector2d d = x_i - x_j;
  const double m = d.squaredNorm() - R_hat * R_hat;
  return m > 0.0 ? Vector2d(4.0 * m * d) : Vector2d::Zero();
}

double global_coverage_value(const Vector2d& x_i, const Vector2d& target, double sensing_radius, double d_max) {
  const double m = (x_i - target).squaredNorm() - sensing_radius * sensing_radius;
  return m > 0.0 ? m * m / (d_max * d_max) : 0.0;
}

Vector2d global_coverage_gradient(const Vector2d& x_i, const Vector2d& target, double sensing_radius, double d_max) {
  const Vector2d d = x_i - target;
  const double m = d.squaredNorm() - sensing_radius * sensing_radius;
  return m > 0.0 ? Vector2d((4.0 / (d_max * d_max)) * m * d) : Vector2d::Zero();
}

}  // namespace copulacov
