#include "copulacov/neighbours.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

namespace copulacov {

void NeighbourIndex::rebuild(const std::vector<Vector2d>& points, double bucket_m) {
  points_ = points;
  bucketed_ = false;
  bucket_m_ = 1.0;
  origin_ = Vector2d::Zero();
  buckets_x_ = 1;
  buckets_y_ = 1;
  start_.clear();
  order_.clear();
  const size_t n = points_.size();
  if (n < 8) return;  // a few points: scanning them all is cheapest
  Vector2d lo = points_.front();
  Vector2d hi = points_.front();
  for (const Vector2d& p : points_) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return;  // unbucketed: queries scan every point
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // At most about four buckets per point (and 64 in all): a wider spread gets wider buckets. Any bucket size
  // gives the same answers; the distance test decides.
  const double limit = std::max(64.0, 4.0 * static_cast<double>(n));
  const Vector2d extent = hi - lo;
  double bucket = bucket_m > 0.0 && std::isfinite(bucket_m) ? bucket_m : 1.0;
  auto count = [&](double b) { return (std::floor(extent.x() / b) + 1.0) * (std::floor(extent.y() / b) + 1.0); };
  if (!(count(bucket) <= limit)) bucket = std::max(extent.x(), extent.y()) / (std::sqrt(limit) - 1.0);
  while (!(count(bucket) <= limit)) bucket *= 1.25;  // rounding, or a zero extent on one axis
  if (!(bucket > 0.0) || !std::isfinite(bucket)) return;
  bucketed_ = true;
  bucket_m_ = bucket;
  origin_ = lo;
  buckets_x_ = static_cast<int>(std::floor(extent.x() / bucket)) + 1;
  buckets_y_ = static_cast<int>(std::floor(extent.y() / bucket)) + 1;
  auto bucket_of = [&](const Vector2d& p) {
    const int bx = std::min(buckets_x_ - 1, static_cast<int>((p.x() - origin_.x()) / bucket_m_));
    const int by = std::min(buckets_y_ - 1, static_cast<int>((p.y() - origin_.y()) / bucket_m_));
    return bx * buckets_y_ + by;
  };
  // Counting sort by bucket, stable: ascending point index within a bucket.
  start_.assign(static_cast<size_t>(buckets_x_) * static_cast<size_t>(buckets_y_) + 1, 0);
  for (const Vector2d& p : points_) ++start_[static_cast<size_t>(bucket_of(p)) + 1];
  for (size_t b = 1; b < start_.size(); ++b) start_[b] += start_[b - 1];
  order_.resize(n);
  next_.assign(start_.begin(), start_.end() - 1);
  for (size_t j = 0; j < n; ++j) {
    int& slot = next_[static_cast<size_t>(bucket_of(points_[j]))];
    order_[static_cast<size_t>(slot++)] = static_cast<int>(j);
  }
}

void NeighbourIndex::scan_all(const Vector2d& center, double r2, std::vector<int>& out) const {
  for (int j = 0; j < size(); ++j) {
    if ((points_[static_cast<size_t>(j)] - center).squaredNorm() <= r2) out.push_back(j);
  }
}

void NeighbourIndex::within(const Vector2d& center, double radius, std::vector<int>& out,
                            std::vector<std::uint64_t>& seen) const {
  out.clear();
  if (points_.empty() || !(radius >= 0.0)) return;
  const double r2 = radius * radius;
  if (!bucketed_ || !std::isfinite(r2) || !std::isfinite(center.x()) || !std::isfinite(center.y())) {
    return scan_all(center, r2, out);
  }
  // Bucket range of the query box, widened by a few parts in 10⁹ against rounding (a point the distance test
  // accepts lies inside it) and clipped to the buckets (every point lies inside them).
  const Vector2d c = center - origin_;
  const Vector2d slack = 1e-9 * (c.cwiseAbs().array() + radius) + 1e-300;
  const Vector2d lo = c.array() - radius - slack.array();
  const Vector2d hi = c.array() + radius + slack.array();
  auto bucket = [&](double v, int buckets) {
    return v <= 0.0 ? 0 : v >= buckets * bucket_m_ ? buckets : static_cast<int>(v / bucket_m_);
  };
  const int bx_lo = bucket(lo.x(), buckets_x_);
  const int by_lo = bucket(lo.y(), buckets_y_);
  const int bx_hi = std::min(buckets_x_ - 1, bucket(hi.x(), buckets_x_));
  const int by_hi = std::min(buckets_y_ - 1, bucket(hi.y(), buckets_y_));
  if (bx_lo > bx_hi || by_lo > by_hi) return;
  // A query much wider than the buckets scans every point instead.
  if ((bx_hi - bx_lo + 1.0) * (by_hi - by_lo + 1.0) > static_cast<double>(points_.size())) {
    return scan_all(center, r2, out);
  }
  // Buckets (bx, by_lo..by_hi) are contiguous: entries [begin(bx), end(bx)).
  auto begin = [&](int bx) { return start_[static_cast<size_t>(bx * buckets_y_ + by_lo)]; };
  auto end = [&](int bx) { return start_[static_cast<size_t>(bx * buckets_y_ + by_hi + 1)]; };
  int candidates = 0;
  for (int bx = bx_lo; bx <= bx_hi; ++bx) candidates += end(bx) - begin(bx);
  // Most of the team in range (a tight cluster): one pass over every point is cheaper than sorting them.
  if (2 * candidates > size()) return scan_all(center, r2, out);
  for (int bx = bx_lo; bx <= bx_hi; ++bx) {
    for (int e = begin(bx); e < end(bx); ++e) {
      const int j = order_[static_cast<size_t>(e)];
      if ((points_[static_cast<size_t>(j)] - center).squaredNorm() <= r2) out.push_back(j);
    }
  }
  if (out.size() > 16) {
    // Many results: ascending order through a bitset of the team (O(results + team/64), no comparisons).
    seen.resize((points_.size() + 63) / 64, 0);
    size_t first = seen.size();
    size_t last = 0;
    for (int j : out) {
      const auto w = static_cast<size_t>(j) >> 6;
      seen[w] |= std::uint64_t{1} << (j & 63);
      first = std::min(first, w);
      last = std::max(last, w);
    }
    out.clear();
    for (size_t w = first; w <= last; ++w) {
      for (std::uint64_t bits = seen[w]; bits != 0; bits &= bits - 1) {
        out.push_back(static_cast<int>(w * 64 + static_cast<size_t>(__builtin_ctzll(bits))));
      }
      seen[w] = 0;
    }
    return;
  }
  for (size_t a = 1; a < out.size(); ++a) {  // few results: insertion sort
    const int v = out[a];
    size_t b = a;
    for (; b > 0 && out[b - 1] > v; --b) out[b] = out[b - 1];
    out[b] = v;
  }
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
    : positions_(std::move(positions)) {
  prepare(use_moments, query_m);
}

void TeamState::rebuild(const std::vector<Vector2d>& positions, bool use_moments, double query_m) {
  positions_ = positions;
  prepare(use_moments, query_m);
}

void TeamState::within(int self, const Vector2d& center, double radius, std::vector<int>& out,
                       std::vector<std::uint64_t>& seen) const {
  if (links_ == nullptr || radius != links_radius_m_ || self < 0 || self >= size() ||
      center != positions_[static_cast<size_t>(self)]) {
    return index_.within(center, radius, out, seen);
  }
  // The index's test, ‖x_j − center‖² ≤ radius², is the link test (the squared norm of a difference is
  // symmetric), so the answer is the robot's links with itself in its place.
  const std::vector<int>& others = (*links_)[static_cast<size_t>(self)];
  out.clear();
  const auto at = std::lower_bound(others.begin(), others.end(), self);
  out.insert(out.end(), others.begin(), at);
  out.push_back(self);
  out.insert(out.end(), at, others.end());
}

void TeamState::prepare(bool use_moments, double query_m) {
  links_ = nullptr;
  index_.rebuild(positions_, query_m);
  use_moments_ = use_moments;
  moments_ = use_moments_ ? ProximityMoments(positions_) : ProximityMoments();
}

}  // namespace copulacov
