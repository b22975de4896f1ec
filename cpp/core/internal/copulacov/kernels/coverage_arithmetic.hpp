#pragma once
/// @file
/// Internal: the fixed-point arithmetic of coverage values and its row kernels, the increments of (28) two cells at a
/// time (GCC's vector extensions). Not installed.

#include <algorithm>

#include "copulacov/grid.hpp"

namespace copulacov {

/// Fixed-point arithmetic of coverage values, which makes map fusion exact (SPEC §4: "any compact
/// representation is fine if it gives the same Q_i"). Each sensing increment dt·S (28) is rounded to a multiple
/// of a power of two q ≈ C*·2⁻⁴⁰ (below 10⁻¹² C*), and stored values saturate at `cap`, the least multiple of q
/// not below C*. Sums of such numbers are exact in double precision (for teams of up to 8191 robots), so Q_i is
/// the same number whatever order its increments and copies arrive in, and one cell is updated in O(1), not
/// re-summed over every layer. Saturation changes nothing that the controller or the metrics see: the error
/// (29), the direction (35) and Algorithm 1 depend on Q only through max{0, C* − Q}.
class CoverageArithmetic {
 public:
  explicit CoverageArithmetic(double c_star = 1.0);
  double c_star() const { return c_star_; }
  double quantum() const { return quantum_; }
  double cap() const { return cap_; }
  /// A value rounded to a multiple of q and clipped to [0, cap] (NaN becomes 0).
  double quantize(double value) const {
    const double x = value > 0.0 ? std::min(value, cap_) : 0.0;
    return (x + magic_) - magic_;  // rounds to a multiple of q: the sum's last bit is worth exactly q
  }
  /// quantize() for a value known to be ≥ 0 (a sensing increment).
  double quantize_nonnegative(double value) const { return (std::min(value, cap_) + magic_) - magic_; }
  /// dt·M/R̃⁴, the factor of dt·S = dt·(M/R̃⁴)(R̃² − p)² (27), p the squared distance.
  static double increment_scale(const SensorModel& sensor, double dt_s) {
    const double r2 = sensor.radius_m * sensor.radius_m;
    return dt_s * sensor.peak / (r2 * r2);
  }
  /// The quantized increment dt·S (28) at squared distance d2 < r2 = R̃², with scale = increment_scale().
  double increment(double r2, double scale, double d2) const {
    const double m = r2 - d2;  // > 0 inside the disk
    return quantize_nonnegative(scale * m * m);
  }
  /// value + increment, saturated at cap (exact for quantized arguments).
  double add(double value, double increment) const { return std::min(value + increment, cap_); }
  /// Calls f(cell, increment) with the quantized dt·S (27) of a robot at `position` for every cell of its
  /// sensing disk. Every map (a robot node's layers, the simulator's views and union) adds these same numbers.
  template <class F>
  void for_each_increment(const GridGeometry& grid, const Vector2d& position, const SensorModel& sensor, double dt_s,
                          F&& f) const {
    for_each_increment_run(grid, position, sensor, dt_s, [&](int i0, int j, int count, const double* increments) {
      const int first = grid.index(i0, j);
      for (int c = 0; c < count; ++c) f(first + c, increments[c]);
    });
  }
  /// The same increments a run of consecutive cells of one row at a time: f(i0, j, count, increments) for the
  /// cells (i0 + c, j), 0 ≤ c < count ≤ kRun.
  static constexpr int kRun = 128;
  template <class F>
  void for_each_increment_run(const GridGeometry& grid, const Vector2d& position, const SensorModel& sensor,
                              double dt_s, F&& f) const {
    for_each_increment_run_where(grid, position, sensor, dt_s, [](int, int, int) { return true; }, f);
  }
  /// The increments of the cells (i0 + c, r.j), 0 ≤ c < n, of one row of a robot's sensing disk (`r2` = R̃²,
  /// `scale` = increment_scale()) into increments[c], each also added to sums[c] (an
  /// unsaturated sum such as the team's union) in the same pass, two cells at a time (GCC's vector extensions,
  /// SSE2 on x86-64; the same numbers as one at a time). Returns how many sums rose from below C* to at least it.
  int increments_adding(const GridGeometry::DiskRow& r, int i0, int n, double r2, double scale, double* increments,
                        double* sums) const;
  /// increments_adding without counting: for a caller that knows the count otherwise.
  void increments_added(const GridGeometry::DiskRow& r, int i0, int n, double r2, double scale, double* increments,
                        double* sums) const;
  /// sums[c] += increment for the same cells, unsaturated, two at a time: increments_adding when nothing is left to
  /// count (every sum is at least C* already) and no map needs the increments (the union once a view is covered).
  void add_unsaturated(const GridGeometry::DiskRow& r, int i0, int n, double r2, double scale, double* sums) const;
  /// sums[c] = add(sums[c], increment) for the same cells, two at a time (saturating sums of one robot's
  /// steps, as its own layer holds them).
  void add_increments(const GridGeometry::DiskRow& r, int i0, int n, double r2, double scale, double* sums) const;
  /// The same for the runs where wanted(i0, j, count) is true; the increments of the others are not computed
  /// (a caller skips the cells it would not change).
  template <class W, class F>
  void for_each_increment_run_where(const GridGeometry& grid, const Vector2d& position, const SensorModel& sensor,
                                    double dt_s, W&& wanted, F&& f) const {
    const double r2 = sensor.radius_m * sensor.radius_m;
    const double scale = increment_scale(sensor, dt_s);
    double increments[kRun];
    grid.for_each_row_in_disk(position, sensor.radius_m, [&](const GridGeometry::DiskRow& r) {
      for (int lo = r.i_lo; lo <= r.i_hi; lo += kRun) {
        const int count = std::min(kRun, r.i_hi - lo + 1);
        if (!wanted(lo, r.j, count)) continue;
        for (int c = 0; c < count; ++c) increments[c] = increment(r2, scale, r.dx2(lo + c) + r.dy2);  // vectorized
        f(lo, r.j, count, static_cast<const double*>(increments));
      }
    });
  }

 private:
  using Pair = double __attribute__((vector_size(16)));
  // The one row kernel behind increments_adding, increments_added, add_unsaturated and add_increments: the
  // increments of the cells (i0 + c, r.j) added to sums[c], two cells at a time, and, as asked, stored into
  // increments[c] (kStore), saturated at cap (kSaturate) and counted as they reach C* (kCount; the count is
  // returned, else 0).
  template <bool kStore, bool kCount, bool kSaturate>
  int add_row(const GridGeometry::DiskRow& r, int i0, int n, double r2, double scale, double* increments,
              double* sums) const;
  // increment() of two cells at once, d2 their squared distances (`r2`, `scale`, `cap`, `magic` broadcast):
  // the same operations on two lanes, so the same numbers.
  static Pair increments_of(Pair d2, Pair r2, Pair scale, Pair cap, Pair magic) {
    const Pair m = r2 - d2;  // > 0 inside the disk
    Pair v = scale * m * m;
    v = cap < v ? cap : v;       // std::min(v, cap)
    return (v + magic) - magic;  // quantize_nonnegative
  }

  double c_star_;
  double quantum_;
  double cap_;
  double magic_;  // 1.5·2⁵²·q
};

template <bool kStore, bool kCount, bool kSaturate>
inline __attribute__((always_inline)) int CoverageArithmetic::add_row(const GridGeometry::DiskRow& r, int i0, int n,
                                                                      double r2, double scale, double* increments,
                                                                      double* sums) const {
  using Mask = std::int64_t __attribute__((vector_size(16)));
  const Pair two_r2 = {r2, r2};
  const Pair dy2 = {r.dy2, r.dy2};
  const Pair two_scale = {scale, scale};
  const Pair cap = {cap_, cap_};
  const Pair magic = {magic_, magic_};
  const Pair threshold = {c_star_, c_star_};
  const double* dx2 = r.dx2_of + (i0 - r.column0);
  Mask below_before = {0, 0};  // −1 per sum below C* before the pass, and after it (sums only grow)
  Mask below_after = {0, 0};
  int c = 0;
  for (; c + 2 <= n; c += 2) {
    Pair d;
    std::memcpy(&d, dx2 + c, sizeof d);
    const Pair v = increments_of(d + dy2, two_r2, two_scale, cap, magic);
    if constexpr (kStore) std::memcpy(increments + c, &v, sizeof v);
    Pair old;
    std::memcpy(&old, sums + c, sizeof old);
    Pair sum = old + v;
    if constexpr (kSaturate) sum = cap < sum ? cap : sum;  // std::min(sum, cap)
    std::memcpy(sums + c, &sum, sizeof sum);
    if constexpr (kCount) {
      below_before += old < threshold;
      below_after += sum < threshold;
    }
  }
  int count = static_cast<int>((below_after[0] + below_after[1]) - (below_before[0] + below_before[1]));
  for (; c < n; ++c) {
    const double v = increment(r2, scale, dx2[c] + r.dy2);
    if constexpr (kStore) increments[c] = v;
    const bool was_below = sums[c] < c_star_;
    sums[c] = kSaturate ? add(sums[c], v) : sums[c] + v;
    if constexpr (kCount) count += was_below && !(sums[c] < c_star_);
  }
  return count;
}

inline __attribute__((always_inline)) int CoverageArithmetic::increments_adding(const GridGeometry::DiskRow& r, int i0,
                                                                                int n, double r2, double scale,
                                                                                double* increments,
                                                                                double* sums) const {
  return add_row<true, true, false>(r, i0, n, r2, scale, increments, sums);
}

inline __attribute__((always_inline)) void CoverageArithmetic::increments_added(const GridGeometry::DiskRow& r, int i0,
                                                                                int n, double r2, double scale,
                                                                                double* increments,
                                                                                double* sums) const {
  add_row<true, false, false>(r, i0, n, r2, scale, increments, sums);
}

inline __attribute__((always_inline)) void CoverageArithmetic::add_unsaturated(const GridGeometry::DiskRow& r, int i0,
                                                                               int n, double r2, double scale,
                                                                               double* sums) const {
  add_row<false, false, false>(r, i0, n, r2, scale, nullptr, sums);
}

}  // namespace copulacov
