#include "copulacov/neighbours.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace copulacov {

NeighbourIndex::NeighbourIndex(const std::vector<Vector2d>& points, double bucket_m)
    : points_(points), bucket_m_(bucket_m > 0.0 && std::isfinite(bucket_m) ? bucket_m : 1.0) {
  if (points_.empty()) return;
  origin_ = points_.front();
  for (const Vector2d& p : points_) origin_ = origin_.cwiseMin(p);
  const size_t n = points_.size();
  std::vector<std::int64_t> point_key(n);
  for (size_t j = 0; j < n; ++j) {
    const Vector2d q = (points_[j] - origin_) / bucket_m_;
    point_key[j] = key(bucket(q.x()), bucket(q.y()));
  }
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), 0);
  std::sort(order_.begin(), order_.end(), [&](int a, int b) {
    return point_key[static_cast<size_t>(a)] != point_key[static_cast<size_t>(b)]
               ? point_key[static_cast<size_t>(a)] < point_key[static_cast<size_t>(b)]
               : a < b;
  });
  keys_.resize(n);
  for (size_t e = 0; e < n; ++e) keys_[e] = point_key[static_cast<size_t>(order_[e])];
}

void NeighbourIndex::within(const Vector2d& center, double radius, std::vector<int>& out) const {
  out.clear();
  if (points_.empty() || !(radius >= 0.0)) return;
  const double r2 = radius * radius;
  auto scan_all = [&] {
    for (int j = 0; j < size(); ++j) {
      if ((points_[static_cast<size_t>(j)] - center).squaredNorm() <= r2) out.push_back(j);
    }
  };
  if (!std::isfinite(r2) || !std::isfinite(center.x()) || !std::isfinite(center.y())) return scan_all();
  const Vector2d lo = (center - origin_).array() - radius;
  const Vector2d hi = (center - origin_).array() + radius;
  if (hi.x() < 0.0 || hi.y() < 0.0) return;
  const std::int64_t bx_lo = bucket(lo.x() / bucket_m_);
  const std::int64_t by_lo = bucket(lo.y() / bucket_m_);
  const std::int64_t bx_hi = bucket(hi.x() / bucket_m_);
  const std::int64_t by_hi = bucket(hi.y() / bucket_m_);
  // A query much wider than the buckets scans every point instead.
  const double area = (static_cast<double>(bx_hi - bx_lo) + 1.0) * (static_cast<double>(by_hi - by_lo) + 1.0);
  if (!(area <= static_cast<double>(points_.size()))) return scan_all();
  for (std::int64_t bx = bx_lo; bx <= bx_hi; ++bx) {
    // Buckets (bx, by_lo..by_hi) are contiguous in key order.
    auto it = std::lower_bound(keys_.begin(), keys_.end(), key(bx, by_lo));
    const std::int64_t last = key(bx, by_hi);
    for (; it != keys_.end() && *it <= last; ++it) {
      const int j = order_[static_cast<size_t>(it - keys_.begin())];
      if ((points_[static_cast<size_t>(j)] - center).squaredNorm() <= r2) out.push_back(j);
    }
  }
  std::sort(out.begin(), out.end());
}

ProximityMoments::ProximityMoments(const std::vector<Vector2d>& points) {
  count = static_cast<double>(points.size());
  if (points.empty()) return;
  for (const Vector2d& p : points) mean += p;
  mean /= count;
  for (const Vector2d& p : points) {
    const Vector2d z = p - mean;
    const double z2 = z.squaredNorm();
    s1 += z;
    second += z * z.transpose();
    s2 += z2;
    s4 += z2 * z2;
    third += z2 * z;
  }
}

double ProximityMoments::sum_over_all(const Vector2d& x, double R_hat, Vector2d* gradient) const {
  // With y = x − c and a_j = ‖y − z_j‖² − R̂² = A − 2y·z_j + ‖z_j‖², A = ‖y‖² − R̂²:
  //   Σ a_j²      = N A² + 4 yᵀMy + S4 − 4A y·S1 + 2A S2 − 4 y·T
  //   Σ a_j (y − z_j) = A N y − A S1 − 2(y·S1) y + 2 M y + S2 y − T
  const Vector2d y = x - mean;
  const double a = y.squaredNorm() - R_hat * R_hat;
  const Vector2d my = second * y;
  const double y_s1 = y.dot(s1);
  const double value = count * a * a + 4.0 * y.dot(my) + s4 - 4.0 * a * y_s1 + 2.0 * a * s2 - 4.0 * y.dot(third);
  if (gradient != nullptr) {
    *gradient = 4.0 * ((a * count + s2 - 2.0 * y_s1) * y - a * s1 + 2.0 * my - third);
  }
  return value;
}

TeamState::TeamState(std::vector<Vector2d> positions, bool use_moments, double query_m)
    : positions_(std::move(positions)), index_(positions_, query_m), use_moments_(use_moments) {
  if (use_moments_) moments_ = ProximityMoments(positions_);
}

}  // namespace copulacov
