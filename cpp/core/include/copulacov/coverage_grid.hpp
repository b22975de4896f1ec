#pragma once
/// @file
/// The coverage grid (SPEC §2, eqs. 27–36, Algorithm 1): geometry, cumulative sensing Q, coverage error,
/// coverage direction and the nearest-uncovered search.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "copulacov/objectives.hpp"
#include "copulacov/types.hpp"

namespace copulacov {

/// A Q map: values indexed (i, j), i along x, column-major (cell index i + j·nx).
using GridValues = Eigen::MatrixXd;

/// Geometry of the grid of points p̃: point (i, j) is at origin + (i, j)·spacing, 0 ≤ i < nx, 0 ≤ j < ny.
struct GridGeometry {
  Vector2d origin{0.0, 0.0};
  double spacing = 0.1;
  int nx = 1;
  int ny = 1;

  int cells() const { return nx * ny; }
  int index(int i, int j) const { return i + j * nx; }
  bool contains(int i, int j) const { return i >= 0 && j >= 0 && i < nx && j < ny; }
  Vector2d point(int i, int j) const { return origin + spacing * Vector2d(i, j); }
  /// Cell area h² (the quadrature weight of (29) and (35)).
  double cell_area() const { return spacing * spacing; }
  /// Indices of the grid point nearest to `position` (may lie outside the grid).
  Eigen::Vector2i nearest_cell(const Vector2d& position) const {
    const Vector2d q = (position - origin) / spacing;
    return {static_cast<int>(round_half_away(q.x())), static_cast<int>(round_half_away(q.y()))};
  }
  /// std::lround(x) (halves away from zero), inline: the same value for every double, NaN and infinities
  /// included (they go to std::lround). The library call was 1 % of the paper run's instructions.
  static long round_half_away(double x) {
    if (!(std::fabs(x) < 0x1p52)) return std::lround(x);  // NaN, ±∞, or already an integer
    const long n = static_cast<long>(x);                  // x truncated: exact below 2⁵²
    const double f = x - static_cast<double>(n);          // exact, in (−1, 1)
    return n + (f >= 0.5) - (f <= -0.5);
  }

  /// One row of a sensing disk: the grid points (i, j), i_lo ≤ i ≤ i_hi, of cells row + i, strictly closer
  /// than the radius to `position`.
  struct DiskRow {
    int j;
    int row;  ///< j·nx
    int i_lo;
    int i_hi;              ///< ≥ i_lo
    double dy;             ///< p̃_y − position_y
    double dy2;            ///< dy²
    int column0;           ///< the first column of dx_of and dx2_of
    const double* dx_of;   ///< dx_of[i − column0]: p̃_x − position_x of point i (for i_lo ≤ i ≤ i_hi)
    const double* dx2_of;  ///< its square
    /// p̃_x − position_x of point i (origin_x + spacing·i − position_x).
    double dx(int i) const { return dx_of[i - column0]; }
    /// Its square.
    double dx2(int i) const { return dx2_of[i - column0]; }
  };

  /// Grid points (i, j), i_lo ≤ i ≤ i_hi, j_lo ≤ j ≤ j_hi (empty when an upper end is below the lower one).
  struct CellBox {
    int i_lo, i_hi, j_lo, j_hi;
    bool empty() const { return i_lo > i_hi || j_lo > j_hi; }
    int width() const { return i_hi - i_lo + 1; }
    int height() const { return j_hi - j_lo + 1; }
  };
  /// The candidate points of a disk, within the grid: every point strictly closer than `radius` to
  /// `position` lies in it (for_each_row_in_disk tests the candidates exactly).
  CellBox disk_box(const Vector2d& position, double radius) const {
    const double inverse_spacing = 1.0 / spacing;
    const double gx = (position.x() - origin.x()) * inverse_spacing;
    const double gy = (position.y() - origin.y()) * inverse_spacing;
    const double rc = radius * inverse_spacing;
    // Candidate rows and cells are widened by one against rounding (and truncation toward zero only widens
    // them further); the exact test dy² < R̃², dx² + dy² < R̃² decides. Indices are clamped to [−2, n + 1]
    // before conversion, so a far, huge or non-finite disk is an empty or clipped box, never an overflow.
    auto index = [](double v, int n) {
      return v > -2.0 ? (v < n + 1.0 ? static_cast<int>(v) : n + 1) : -2;  // NaN → −2
    };
    return {std::max(0, index(gx - rc, nx) - 1), std::min(nx - 1, index(gx + rc, nx) + 1),
            std::max(0, index(gy - rc, ny) - 1), std::min(ny - 1, index(gy + rc, ny) + 1)};
  }

  /// One row's points of a disk: (i, j), i_lo ≤ i ≤ i_hi, with dy = p̃_y − position_y and dy².
  struct RowSpan {
    int j, i_lo, i_hi;
    double dy, dy2;
    /// Its DiskRow on a grid `width` points wide, with the disk's column tables (whose first column is column0).
    DiskRow row(int width, int column0, const double* dx_of, const double* dx2_of) const {
      return {j, j * width, i_lo, i_hi, dy, dy2, column0, dx_of, dx2_of};
    }
  };

  /// A sensing disk's enumeration (its candidate columns and row spans), kept to be walked again: the simulator
  /// computes a robot's disk once a step for the coverage direction (35) and reuses it for the sensing (28) at the
  /// same position. Storage is reused from one disk to the next.
  class Disk {
   public:
    /// This is the enumeration of the disk of `radius` about `position` (on the grid it was made for).
    bool is(const Vector2d& position, double radius) const {
      return radius == radius_ && position.x() == position_.x() && position.y() == position_.y();
    }
    /// Calls f(const DiskRow&) for every row, as GridGeometry::for_each_row_in_disk does.
    template <class F>
    void for_each_row(F&& f) const {
      for (int s = 0; s < row_count_; ++s) {
        f(rows_[static_cast<std::size_t>(s)].row(nx_, column0_, dx_.data(), dx2_.data()));
      }
    }

   private:
    friend struct GridGeometry;
    Vector2d position_{0.0, 0.0};
    double radius_ = -1.0;  // no disk yet
    int nx_ = 0;
    int column0_ = 0;
    int row_count_ = 0;
    std::vector<double> dx_;  // these only grow, so a disk's storage is reused without being cleared
    std::vector<double> dx2_;
    std::vector<RowSpan> rows_;
  };

  /// Makes `disk` the enumeration of the points strictly closer than `radius` to `position`.
  void make_disk(const Vector2d& position, double radius, Disk& disk) const {
    disk.position_ = position;
    disk.radius_ = radius;
    disk.nx_ = nx;
    disk.row_count_ = 0;
    const CellBox box = disk_box(position, radius);
    if (box.empty()) return;
    disk.column0_ = box.i_lo;
    const auto width = static_cast<std::size_t>(box.width());
    if (disk.dx_.size() < width) {
      disk.dx_.resize(width);
      disk.dx2_.resize(width);
    }
    fill_columns(position, box, disk.dx_.data(), disk.dx2_.data());
    if (disk.rows_.size() < static_cast<std::size_t>(box.height()))
      disk.rows_.resize(static_cast<std::size_t>(box.height()));
    disk.row_count_ = row_spans(position, radius, box, disk.dx2_.data(), box.j_lo, box.j_hi, disk.rows_.data());
  }

  /// Calls f(const DiskRow&) for every row of the grid points p̃ strictly closer than `radius` to `position`.
  /// Sensing, copying and coverage-direction sums all use this one enumeration, so they agree on the support
  /// of S (27) exactly; a row is contiguous, so kernels walk it as one run of cells.
  template <class F>
  void for_each_row_in_disk(const Vector2d& position, double radius, F&& f) const {
    const CellBox box = disk_box(position, radius);
    if (box.empty()) return;
    // dx and dx² of every candidate column, once per disk: each row reads them (on the stack unless the disk
    // is very wide).
    constexpr int kStackColumns = 128;
    const int width = box.width();
    double on_stack[2 * kStackColumns];
    std::vector<double> on_heap;
    if (width > kStackColumns) on_heap.resize(2 * static_cast<std::size_t>(width));
    double* const columns = width > kStackColumns ? on_heap.data() : on_stack;
    double* const dx_of = columns;
    double* const dx2_of = columns + width;
    fill_columns(position, box, dx_of, dx2_of);
    // Rows a batch at a time: first every row's span (independent square roots and tests, which the processor
    // overlaps), then f for each.
    constexpr int kBatch = 64;
    RowSpan spans[kBatch];
    for (int j0 = box.j_lo; j0 <= box.j_hi; j0 += kBatch) {
      const int count = row_spans(position, radius, box, dx2_of, j0, std::min(box.j_hi, j0 + kBatch - 1), spans);
      for (int s = 0; s < count; ++s) f(spans[s].row(nx, box.i_lo, dx_of, dx2_of));
    }
  }
  /// for_each_row_in_disk from `disk` when it is this disk's enumeration (Disk::is), else computed.
  template <class F>
  void for_each_row_in_disk(const Disk* disk, const Vector2d& position, double radius, F&& f) const {
    if (disk != nullptr && disk->is(position, radius)) {
      disk->for_each_row(f);
    } else {
      for_each_row_in_disk(position, radius, f);
    }
  }

  /// Calls f(cell_index, distance_sq, dx, dy) for every grid point p̃ strictly closer than `radius` to
  /// `position`, with (dx, dy) = p̃ − position, row by row (for_each_row_in_disk).
  template <class F>
  void for_each_in_disk(const Vector2d& position, double radius, F&& f) const {
    for_each_row_in_disk(position, radius, [&](const DiskRow& r) {
      for (int i = r.i_lo; i <= r.i_hi; ++i) {
        f(r.row + i, r.dx2(i) + r.dy2, r.dx(i), r.dy);
      }
    });
  }

 private:
  // dx = p̃_x − position_x and dx² of the box's columns i_lo..i_hi, into dx_of[i − i_lo] and dx2_of[i − i_lo].
  void fill_columns(const Vector2d& position, const CellBox& box, double* dx_of, double* dx2_of) const {
    for (int i = box.i_lo; i <= box.i_hi; ++i) {
      const double dx = origin.x() + spacing * i - position.x();
      dx_of[i - box.i_lo] = dx;
      dx2_of[i - box.i_lo] = dx * dx;
    }
  }
  // The spans of the box's rows j0..j1 that hold points strictly closer than `radius` to `position`, in order,
  // into out; returns how many. dx2_of: fill_columns' squares.
  int row_spans(const Vector2d& position, double radius, const CellBox& box, const double* dx2_of, int j0, int j1,
                RowSpan* out) const {
    const double r2 = radius * radius;
    const double inverse_spacing = 1.0 / spacing;
    const double gx = (position.x() - origin.x()) * inverse_spacing;
    const int c_lo = box.i_lo;
    const int c_hi = box.i_hi;
    // index() within the disk's columns: a value outside [c_lo − 1, c_hi + 1] gives the same ends once they are
    // clipped to [c_lo, c_hi], so clamping first leaves a plain conversion (gx ± half is never NaN here).
    const double column_min = c_lo - 1.0;
    const double column_max = c_hi + 1.0;
    auto column = [&](double v) { return static_cast<int>(std::min(std::max(v, column_min), column_max)); };
    int count = 0;
    for (int j = j0; j <= j1; ++j) {
      const double dy = origin.y() + spacing * j - position.y();
      const double dy2 = dy * dy;
      if (!(dy2 < r2)) continue;
      auto inside = [&](int i) { return dx2_of[i - c_lo] + dy2 < r2; };
      // The computed squared distance is monotone in |dx| (rounding is monotone), so the points inside form
      // one run. Its ends in exact arithmetic are the guess; the exact test confirms them (the usual case),
      // otherwise a widened span is narrowed by it.
      const double half = std::sqrt(r2 - dy2) * inverse_spacing;
      int lo = std::max(c_lo, column(gx - half) + 1);
      int hi = std::min(c_hi, column(gx + half));
      const bool confirmed =
          lo <= hi && inside(lo) && (lo == c_lo || !inside(lo - 1)) && inside(hi) && (hi == c_hi || !inside(hi + 1));
      if (!confirmed) {
        lo = std::max(c_lo, column(gx - half) - 1);
        hi = std::min(c_hi, column(gx + half) + 1);
        while (lo <= hi && !inside(lo)) ++lo;
        while (hi >= lo && !inside(hi)) --hi;
        if (lo > hi) continue;
      }
      out[count++] = {j, lo, hi, dy, dy2};
    }
    return count;
  }
};

/// How the nearest uncovered point is searched (SPEC [R9], option `nearest_uncovered`).
enum class NearestUncoveredMethod {
  kDiamond,    ///< Algorithm 1: L1 rings around the robot's cell, the paper's order.
  kEuclidean,  ///< the exact Euclidean-nearest uncovered grid point within d_max.
};

/// Counts of uncovered cells (Q < C*) per 8×8 block and per 64×64 super-block, so a search skips covered
/// regions at two scales (a large, mostly covered grid costs a few super-blocks, not every block). Purely an
/// accelerator: searches return the same cell with or without it.
class UncoveredBlocks {
 public:
  static constexpr int kShift = 3;       // 8×8 cells per block
  static constexpr int kSuperShift = 3;  // 8×8 blocks per super-block
  UncoveredBlocks() = default;
  UncoveredBlocks(const GridGeometry& grid, const GridValues& values, double c_star);
  /// The index of a map whose every cell is uncovered (or, with `uncovered` false, covered), without a map to
  /// scan: the same counts as from such a map.
  static UncoveredBlocks uniform(const GridGeometry& grid, bool uncovered);
  void add(int cell, int delta) {
    const int i = cell % nx_;
    const int j = cell / nx_;
    counts_[(i >> kShift) + (j >> kShift) * bx_] += delta;
    super_counts_[(i >> (kShift + kSuperShift)) + (j >> (kShift + kSuperShift)) * sx_] += delta;
    total_ += delta;
  }
  int total() const { return total_; }
  int blocks_x() const { return bx_; }
  int blocks_y() const { return by_; }
  int count(int bx, int by) const { return counts_[bx + by * bx_]; }
  int supers_x() const { return sx_; }
  int supers_y() const { return sy_; }
  int super_count(int sx, int sy) const { return super_counts_[sx + sy * sx_]; }
  /// Whether any cell (i, j) with i_lo ≤ i ≤ i_hi, j_lo ≤ j ≤ j_hi (clipped to the grid) may be uncovered.
  bool any_uncovered(int i_lo, int i_hi, int j_lo, int j_hi) const;

 private:
  explicit UncoveredBlocks(const GridGeometry& grid);  // sized for the grid, every count zero
  int nx_ = 0;
  int bx_ = 0;
  int by_ = 0;
  int sx_ = 0;
  int sy_ = 0;
  int total_ = 0;
  std::vector<int> counts_;
  std::vector<int> super_counts_;
};

struct NearestUncovered {
  Vector2d point{0.0, 0.0};  ///< the point x̃*_i (the centroid when none was found)
  bool found = false;        ///< false when no uncovered point lies within d_max
  Eigen::Vector2i cell{-1, -1};
};

/// Nearest uncovered point x̃*_i (SPEC [R9]). Diamond: scans L1 rings d = 1..⌊d_max/h⌋ around the cell
/// nearest `position` in the paper's order and returns the first grid point with Q < C*; Euclidean: the
/// uncovered grid point of least Euclidean distance ≤ d_max from `position` (ties: lowest cell index).
/// Returns `centroid` when there is none. `blocks` must describe `values` (or be null).
NearestUncovered find_nearest_uncovered(const GridGeometry& grid, const GridValues& values, double c_star,
                                        const Vector2d& position, double d_max, const Vector2d& centroid,
                                        NearestUncoveredMethod method, const UncoveredBlocks* blocks = nullptr);

/// Adds dt·S(p̃) (27) of a robot at `position` to Q, left rectangle rule (28).
void add_sensing(const GridGeometry& grid, GridValues& values, const Vector2d& position, double peak,
                 double sensing_radius, double dt);

/// What the nearest-uncovered searches reuse from one search to the next: storage, and the last answers found
/// with it, which bound a later diamond search's rings once they are checked against that search's map (so they
/// change how much a search scans, never what it returns). Its owner (a simulator, a robot agent) keeps one per
/// thread that searches, and passes it explicitly: nothing of a search outlives it elsewhere.
struct NearestSearch {
  static constexpr int kRecent = 8;
  std::array<Eigen::Vector2i, kRecent> recent{};  ///< the last answers, (−1, −1) where none
  int recent_next = 0;                            ///< where the next answer goes
  std::vector<std::pair<int, int>> candidates;    ///< diamond: (L1 bound, block index)
  std::vector<std::pair<double, int>> supers;     ///< Euclidean: (squared bound, super-block index)
  std::vector<std::pair<double, int>> order;      ///< Euclidean: (squared bound, block index)
  NearestSearch() { recent.fill(Eigen::Vector2i(-1, -1)); }
};

class CoverageMap;
/// The same on a robot's map, with its uncovered-cell index, reusing `search`.
NearestUncovered find_nearest_uncovered(const CoverageMap& map, const Vector2d& position, double d_max,
                                        const Vector2d& centroid, NearestUncoveredMethod method, NearestSearch& search);
/// The same with a search of its own.
NearestUncovered find_nearest_uncovered(const CoverageMap& map, const Vector2d& position, double d_max,
                                        const Vector2d& centroid, NearestUncoveredMethod method);

/// Coverage error (29): e = Σ h(C* − Q(p̃))·h², φ ≡ 1.
double coverage_error(const GridGeometry& grid, const GridValues& values, double c_star);
/// Error of an empty map, e(0) = n_cells·C*³·h² (102.01 for the paper's grid): the scale of
/// the `normalized` coverage option (SPEC [R7]).
double initial_coverage_error(const GridGeometry& grid, double c_star);

/// Coverage direction a_i (35)–(36), SPEC [R6]: 2 Σ h′(C* − Q)·S′(p)·(x_i − p̃)·h² over the sensing disk.
/// Points from the robot towards under-covered points.
/// `blocks`, if given, must describe `values`; it lets a disk with no uncovered cell return zero at once.
Vector2d coverage_direction(const GridGeometry& grid, const GridValues& values, double c_star, const Vector2d& position,
                            double peak, double sensing_radius, const UncoveredBlocks* blocks = nullptr);
/// The same on a robot's map, with its uncovered-cell index. `disk`, if given and the enumeration of this sensing
/// disk (GridGeometry::Disk::is), saves enumerating it again.
Vector2d coverage_direction(const CoverageMap& map, const Vector2d& position, double peak, double sensing_radius,
                            const GridGeometry::Disk* disk = nullptr);

/// Sensing model of one robot (27).
struct SensorModel {
  double peak = 1.0;      ///< M_i
  double radius_m = 1.0;  ///< R̃_i
};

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

/// Q values of an nx × ny grid in copy-on-write square tiles of 32 × 32 cells: copying a map copies tile
/// pointers, and a tile is duplicated only when one of its sharers first writes to it. Robots whose views
/// separate (the simulator's TeamMaps) therefore share every tile neither has sensed since, and a split costs
/// a pointer table, not a grid. A sensing disk lies in a few tiles (one to four for a disk up to 32 cells
/// across), so a write after a split duplicates little, and each of its rows is one or two runs of
/// consecutive values.
///
/// Each tile also keeps one bit per cell, set while the cell's value is below the map's threshold (C*: the
/// cell is uncovered), so the kernels visit only uncovered cells of a mostly covered disk. Writes go through
/// a Run, whose writer keeps the bits (CoverageMap does).
class ChunkedValues {
 public:
  static constexpr int kTileShift = 5;
  static constexpr int kTile = 1 << kTileShift;  ///< cells along a tile's side
  static constexpr int kTileCells = kTile * kTile;
  static constexpr std::size_t kChunkBytes = kTileCells * sizeof(double);
  static_assert(kTile <= 32, "a tile row's bits are one 32-bit word");
  /// Bits 0..n−1 set (n ≤ kTile).
  static std::uint32_t low_bits(int n) { return n >= 32 ? ~std::uint32_t{0} : (std::uint32_t{1} << n) - 1u; }

  ChunkedValues() = default;
  /// Every cell `fill`; the bits say fill < threshold.
  ChunkedValues(int nx, int ny, double fill, double threshold);

  /// Q at grid point (i, j).
  double operator()(int i, int j) const { return tile(i, j)->values[tile_offset(i, j)]; }
  /// Q at cell index i + j·nx.
  double operator[](int cell) const { return (*this)(cell % nx_, cell / nx_); }
  /// Calls f(i0, n, values, below) over the cells (i, j), i_lo ≤ i < i_lo + count, of row j, once per tile they
  /// lie in (so n ≤ kTile), with values[c] the value of cell (i0 + c, j) and bit c of `below` its bit.
  template <class F>
  void for_each_run(int i_lo, int j, int count, F&& f) const {
    split_at_tiles(i_lo, count, [&](int i, int n) {
      const Tile* t = tile(i, j);
      f(i, n, static_cast<const double*>(t->values + tile_offset(i, j)), bits_of(t, i, j, n));
    });
  }
  /// The bits of cells (i, j), i_lo ≤ i < i_lo + count (any count), are all clear.
  bool none_below(int i_lo, int j, int count) const {
    bool none = true;
    split_at_tiles(i_lo, count, [&](int i, int n) { none = none && below_bits(i, j, n) == 0; });
    return none;
  }
  /// The bits of cells (i, j) .. (i + n − 1, j), within one tile row, as bits 0..n−1.
  std::uint32_t below_bits(int i, int j, int n) const { return bits_of(tile(i, j), i, j, n); }
  /// The same for any n ≤ kTile cells of the grid's row j, which may lie in two tiles: both tiles' words at once.
  std::uint32_t window_bits(int i, int j, int n) const {
    const int offset = i & (kTile - 1);
    std::uint64_t word = tile(i, j)->below[j & (kTile - 1)];
    if (offset + n > kTile) word |= std::uint64_t{tile(i + kTile, j)->below[j & (kTile - 1)]} << kTile;
    return static_cast<std::uint32_t>(word >> offset) & low_bits(n);
  }
  /// Where cell (i, j) lies within its tile.
  static int tile_offset(int i, int j) { return (i & (kTile - 1)) + ((j & (kTile - 1)) << kTileShift); }
  /// Calls f(i0, n) for the pieces of columns [i_lo, i_lo + count) that lie in one tile column each.
  template <class F>
  static void split_at_tiles(int i_lo, int count, F&& f) {
    int i = i_lo;
    while (count > 0) {
      const int n = std::min(count, kTile - (i & (kTile - 1)));
      f(i, n);
      i += n;
      count -= n;
    }
  }
  /// Writable cells (i, j), (i + 1, j), … of one tile row: values[c] is cell (i + c, j), and its bit is bit
  /// `shift` + c of *below, which the writer keeps.
  struct Run {
    double* values;
    std::uint32_t* below;
    int shift;
    void set_below(int c, bool is_below) const {
      const std::uint32_t bit = std::uint32_t{1} << (shift + c);
      *below = is_below ? (*below | bit) : (*below & ~bit);
    }
  };
  /// The run at cell (i, j), first duplicating its tile if another map shares it.
  Run writable_run(int i, int j) { return run_in(writable_tile(i, j), i, j); }
  /// The same, except that a shared tile stays shared (and a Run with null `values` is returned) when
  /// unchanged(values) says the caller would not change the run.
  template <class P>
  Run writable_run_unless(int i, int j, P&& unchanged) {
    std::shared_ptr<Tile>& t = tiles_[tile_index(i, j)];
    if (t.use_count() != 1) {
      if (unchanged(static_cast<const double*>(t->values + tile_offset(i, j)))) return {nullptr, nullptr, 0};
      t = std::make_shared<Tile>(*t);
    }
    return run_in(t.get(), i, j);
  }
  /// Adds the addresses of this map's tiles to `chunks` (to count storage shared between maps once).
  template <class Set>
  void collect(Set& chunks) const {
    for (const auto& t : tiles_) chunks.insert(t.get());
  }

 private:
  struct Tile {
    double values[kTileCells];
    std::uint32_t below[kTile];  // bit i of below[j]: cell (i, j) of the tile is below the threshold
  };
  static std::uint32_t bits_of(const Tile* t, int i, int j, int n) {
    return (t->below[j & (kTile - 1)] >> (i & (kTile - 1))) & low_bits(n);
  }
  static Run run_in(Tile* t, int i, int j) {
    return {t->values + tile_offset(i, j), t->below + (j & (kTile - 1)), i & (kTile - 1)};
  }
  std::size_t tile_index(int i, int j) const {
    return static_cast<std::size_t>(i >> kTileShift) + static_cast<std::size_t>(j >> kTileShift) * tiles_x_;
  }
  const Tile* tile(int i, int j) const { return tiles_[tile_index(i, j)].get(); }
  Tile* writable_tile(int i, int j) {
    std::shared_ptr<Tile>& t = tiles_[tile_index(i, j)];
    if (t.use_count() != 1) t = std::make_shared<Tile>(*t);
    return t.get();
  }
  int nx_ = 0;
  std::size_t tiles_x_ = 0;
  std::vector<std::shared_ptr<Tile>> tiles_;
};

/// Values of an nx × ny grid stored tile by tile like ChunkedValues (32 × 32 cells a tile), in one array and
/// without sharing: a sensing disk's rows are short runs in a few pages, as in the views.
class TiledValues {
 public:
  TiledValues() = default;
  TiledValues(int nx, int ny, double fill)
      : nx_(nx),
        ny_(ny),
        tiles_x_((nx + ChunkedValues::kTile - 1) >> ChunkedValues::kTileShift),
        values_(static_cast<std::size_t>(tiles_x_) *
                    static_cast<std::size_t>((ny + ChunkedValues::kTile - 1) >> ChunkedValues::kTileShift) *
                    ChunkedValues::kTileCells,
                fill) {}
  /// Calls f(i0, n, values) like ChunkedValues::for_each_run, with writable values.
  template <class F>
  void for_each_run(int i_lo, int j, int count, F&& f) {
    ChunkedValues::split_at_tiles(i_lo, count, [&](int i, int n) { f(i, n, values_.data() + index(i, j)); });
  }
  /// The grid as a GridValues (a copy).
  GridValues values() const {
    GridValues out(nx_, ny_);
    for (int j = 0; j < ny_; ++j)
      for (int i = 0; i < nx_; ++i) out(i, j) = values_[index(i, j)];
    return out;
  }

 private:
  std::size_t index(int i, int j) const {
    const int tile = (i >> ChunkedValues::kTileShift) + (j >> ChunkedValues::kTileShift) * tiles_x_;
    return static_cast<std::size_t>(tile) * ChunkedValues::kTileCells +
           static_cast<std::size_t>(ChunkedValues::tile_offset(i, j));
  }
  int nx_ = 0;
  int ny_ = 0;
  int tiles_x_ = 0;
  std::vector<double> values_;
};

/// One robot's map Q_i with its coverage error and uncovered-cell index kept up to date cell by cell.
/// Copies share storage until written (ChunkedValues).
class CoverageMap {
 public:
  CoverageMap() = default;
  CoverageMap(const GridGeometry& grid, double c_star);

  const GridGeometry& grid() const { return grid_; }
  double c_star() const { return c_star_; }
  /// Q as a grid (a copy).
  GridValues values() const;
  const ChunkedValues& chunks() const { return values_; }
  double value(int cell) const { return values_[cell]; }
  /// Sets one cell, updating the error and the uncovered index.
  void set(int cell, double value) {
    const int i = cell % grid_.nx;
    const int j = cell / grid_.nx;
    const double old = values_(i, j);
    if (old == value) return;
    const ChunkedValues::Run run = values_.writable_run(i, j);
    run.values[0] = value;
    // Covered before and after (the common case: coverage only grows): error and index are unchanged.
    if (old >= c_star_ && value >= c_star_) return;
    const bool was_uncovered = old < c_star_;
    const bool is_uncovered = value < c_star_;
    run.set_below(0, is_uncovered);
    if (was_uncovered != is_uncovered) blocks_.add(cell, is_uncovered ? 1 : -1);
    penalty_sum_ += penalty_fixed(value) - penalty_fixed(old);
  }
  /// Adds increments[c] to cell (i_lo + c, j) for 0 ≤ c < count, saturating at `cap` (the least multiple of the
  /// quantum not below C*); covered cells (Q ≥ C*, hence Q ≥ cap when quantized) stay as they are. For
  /// quantized values the same as set(cell, min(value + increment, cap)) cell by cell.
  void add_run(int i_lo, int j, int count, const double* increments, double cap);
  /// add_run for a run of for_each_run (within one tile).
  void add_tile_run(int i_lo, int j, int count, const double* increments, double cap) {
    const std::uint32_t uncovered = values_.below_bits(i_lo, j, count);
    if (uncovered != 0) add_to_uncovered(i_lo, j, uncovered, increments, cap);  // covered cells stay as they are
  }
  /// Coverage error (29) of this map.
  double error() const;
  int uncovered_cells() const { return blocks_.total(); }
  const UncoveredBlocks& blocks() const { return blocks_; }

 private:
  GridGeometry grid_;
  double c_star_ = 1.0;
  ChunkedValues values_;
  UncoveredBlocks blocks_;
  // add_tile_run for its cells with bits set in `uncovered`.
  void add_to_uncovered(int i_lo, int j, std::uint32_t uncovered, const double* increments, double cap);
  // h(C* − Q)/C*³ of one cell in fixed point (units of 2⁻⁶²). Integer sums are exact and associative, so
  // the running error is a pure function of the map's values, whatever order the cells were updated in
  // (the simulator and a robot node that receives the same cells agree to the last bit).
  std::int64_t penalty_fixed(double value) const {
    const double r = (c_star_ - value) * inverse_c_star_;
    return r > 0.0 ? static_cast<std::int64_t>(r * r * r * 0x1p62) : 0;
  }
  double inverse_c_star_ = 1.0;
  __extension__ using Int128 = __int128;
  Int128 penalty_sum_ = 0;
};

}  // namespace copulacov
