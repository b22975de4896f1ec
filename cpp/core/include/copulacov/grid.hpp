#pragma once
/// @file
/// The coverage grid's public interface (SPEC §2, eqs. 27–36, Algorithm 1): the grid of points p̃ and the
/// enumeration of a sensing disk, the sensor model, and cumulative sensing Q, the coverage error, the coverage
/// direction and the nearest-uncovered search on a plain map of values. The same equations stated as plain
/// loops, for checking against the paper, are reference.hpp; the fast kernels behind the simulator and the
/// robot nodes (copy-on-write tiles, uncovered-cell bits and blocks, the fixed-point row kernels) are internal
/// to the library and not installed (cpp/core/internal/copulacov/kernels/).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include <Eigen/Core>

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

/// Sensing model of one robot (27).
struct SensorModel {
  double peak = 1.0;      ///< M_i
  double radius_m = 1.0;  ///< R̃_i
};

struct NearestUncovered {
  Vector2d point{0.0, 0.0};  ///< the point x̃*_i (the centroid when none was found)
  bool found = false;        ///< false when no uncovered point lies within d_max
  Eigen::Vector2i cell{-1, -1};
};

/// Counts of uncovered cells per block of the grid (internal: the library's searches keep one with a map).
class UncoveredBlocks;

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

}  // namespace copulacov
