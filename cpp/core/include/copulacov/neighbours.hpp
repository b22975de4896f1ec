#pragma once
/// @file
/// What a robot's controller needs to know about the rest of the team at one instant, prepared once per step:
/// a spatial index of the positions (pairwise objectives over nearby robots only) and the moments that give
/// the proximity sum (23) over far robots in O(1) (SPEC §2; the per-step cost grows with nearby pairs, not
/// with robots²).

#include <cstdint>
#include <vector>

#include "copulacov/types.hpp"

namespace copulacov {

/// Points bucketed on a uniform grid. Queries return the points within a radius in increasing index order,
/// so sums over them add the same terms in the same order as a loop over every point (whose other terms are
/// exactly zero): results are bit-for-bit those of the loop.
class NeighbourIndex {
 public:
  NeighbourIndex() = default;
  /// Indexes `points` with buckets of side `bucket_m` (about the usual query radius). The buckets cover the
  /// points' bounding box; if that would take more than a few buckets per point, they are made larger.
  NeighbourIndex(const std::vector<Vector2d>& points, double bucket_m) { rebuild(points, bucket_m); }
  /// Indexes `points` anew, reusing this index's storage (for a caller that indexes every step).
  void rebuild(const std::vector<Vector2d>& points, double bucket_m);

  int size() const { return static_cast<int>(points_.size()); }
  /// Indices j (ascending) with ‖p_j − center‖ ≤ radius, written to `out` (cleared first). `seen` is the
  /// caller's storage for ordering many answers (a bitset of the points, all zero between queries): one per
  /// caller, so queries of one index from several threads share nothing.
  void within(const Vector2d& center, double radius, std::vector<int>& out, std::vector<std::uint64_t>& seen) const;
  /// The same with storage of its own.
  void within(const Vector2d& center, double radius, std::vector<int>& out) const {
    std::vector<std::uint64_t> seen;
    within(center, radius, out, seen);
  }

 private:
  void scan_all(const Vector2d& center, double r2, std::vector<int>& out) const;

  std::vector<Vector2d> points_;
  bool bucketed_ = false;  // false: every query scans every point (few points, non-finite points)
  double bucket_m_ = 1.0;
  Vector2d origin_{0.0, 0.0};
  int buckets_x_ = 1;
  int buckets_y_ = 1;
  std::vector<int> start_;  // bucket b = bx·buckets_y + by holds order_[start_[b] .. start_[b + 1])
  std::vector<int> order_;  // point indices by bucket, ascending within a bucket
  std::vector<int> next_;   // rebuild()'s scratch
};

/// Moments of the team's positions about their mean c: Σ z_j, Σ z_j z_jᵀ, Σ ‖z_j‖², Σ ‖z_j‖⁴, Σ ‖z_j‖² z_j with
/// z_j = x_j − c. They give Σ_j (‖x − x_j‖² − R̂²)² and its gradient over every robot at once.
struct ProximityMoments {
  ProximityMoments() = default;
  explicit ProximityMoments(const std::vector<Vector2d>& points);
  /// Σ_j (‖x − x_j‖² − R̂²)² over every point j, and its gradient 4 Σ_j (‖x − x_j‖² − R̂²)(x − x_j) in `gradient`.
  double sum_over_all(const Vector2d& x, double R_hat, Vector2d* gradient) const;

  double count = 0.0;
  Vector2d mean{0.0, 0.0};
  Vector2d s1{0.0, 0.0};
  Matrix2d second = Matrix2d::Zero();
  double s2 = 0.0;
  double s4 = 0.0;
  Vector2d third{0.0, 0.0};
};

/// Every robot's position at one instant, with what the pairwise objectives need precomputed.
class TeamState {
 public:
  /// `use_moments`: evaluate the proximity sum (23) from moments (equal to the direct sum up to rounding);
  /// otherwise by the direct sum over every robot. `query_m`: the usual neighbour query radius.
  TeamState(std::vector<Vector2d> positions, bool use_moments, double query_m);
  TeamState() : TeamState({}, false, 1.0) {}
  /// The same for new positions, reusing this state's storage.
  void rebuild(const std::vector<Vector2d>& positions, bool use_moments, double query_m);

  const std::vector<Vector2d>& positions() const { return positions_; }
  int size() const { return static_cast<int>(positions_.size()); }
  const NeighbourIndex& index() const { return index_; }
  bool use_moments() const { return use_moments_; }
  const ProximityMoments& moments() const { return moments_; }
  /// Gives the link lists at these positions (`links`[i]: every j ≠ i with ‖x_i − x_j‖ ≤ `radius_m`,
  /// ascending), which within() then reads for a query of that radius; null forgets them. The lists must
  /// outlive their use; rebuild() forgets them.
  void set_links(const std::vector<std::vector<int>>* links, double radius_m) {
    links_ = links;
    links_radius_m_ = radius_m;
  }
  /// index().within(center, radius, out, seen), from the link lists when `center` is robot `self`'s position
  /// and `radius` theirs.
  void within(int self, const Vector2d& center, double radius, std::vector<int>& out,
              std::vector<std::uint64_t>& seen) const;
  /// The same with storage of its own.
  void within(int self, const Vector2d& center, double radius, std::vector<int>& out) const {
    std::vector<std::uint64_t> seen;
    within(self, center, radius, out, seen);
  }

 private:
  void prepare(bool use_moments, double query_m);  // the index and moments of positions_

  std::vector<Vector2d> positions_;
  NeighbourIndex index_;
  bool use_moments_ = false;
  ProximityMoments moments_;
  const std::vector<std::vector<int>>* links_ = nullptr;
  double links_radius_m_ = 0.0;
};

}  // namespace copulacov
