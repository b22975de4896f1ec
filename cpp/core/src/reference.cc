#include "copulacov/reference.hpp"

#include <cmath>

#include "copulacov/errors.hpp"
#include "copulacov/objectives.hpp"

namespace copulacov::reference {

namespace {

void demand_grid_values(const GridGeometry& grid, const GridValues& q) {
  COPULACOV_DEMAND(q.rows() == grid.nx && q.cols() == grid.ny, "values of another shape than the grid's");
}

}  // namespace

void add_sensing(const GridGeometry& grid, GridValues& q, const Vector2d& x, double peak, double sensing_radius,
                 double dt) {
  demand_grid_values(grid, q);
  for (int j = 0; j < grid.ny; ++j) {
    for (int i = 0; i < grid.nx; ++i) {
      const double p = (grid.point(i, j) - x).squaredNorm();
      q(i, j) += dt * sensing(p, peak, sensing_radius);  // (27): zero outside the sensing disk
    }
  }
}

double coverage_error(const GridGeometry& grid, const GridValues& q, double c_star) {
  demand_grid_values(grid, q);
  double e = 0.0;
  for (int j = 0; j < grid.ny; ++j) {
    for (int i = 0; i < grid.nx; ++i) e += coverage_penalty(c_star - q(i, j)) * grid.cell_area();
  }
  return e;
}

Vector2d coverage_direction(const GridGeometry& grid, const GridValues& q, double c_star, const Vector2d& x,
                            double peak, double sensing_radius) {
  demand_grid_values(grid, q);
  Vector2d a = Vector2d::Zero();
  for (int j = 0; j < grid.ny; ++j) {
    for (int i = 0; i < grid.nx; ++i) {
      const Vector2d p_tilde = grid.point(i, j);
      const double p = (x - p_tilde).squaredNorm();
      a += 2.0 * coverage_penalty_derivative(c_star - q(i, j)) * sensing_derivative(p, peak, sensing_radius) *
           (x - p_tilde) * grid.cell_area();
    }
  }
  return a;
}

std::vector<Eigen::Vector2i> ring_offsets(int d) {
  std::vector<Eigen::Vector2i> ring;
  for (int k = 0; k <= d; ++k) {
    ring.emplace_back(-d + k, -k);
    ring.emplace_back(d - k, k);
  }
  for (int k = 1; k <= d - 1; ++k) {
    ring.emplace_back(-k, d - k);
    ring.emplace_back(d - k, -k);
  }
  return ring;
}

namespace {

NearestUncovered at_cell(const GridGeometry& grid, int i, int j) {
  NearestUncovered out;
  out.found = true;
  out.cell = {i, j};
  out.point = grid.point(i, j);
  return out;
}

NearestUncovered none(const Vector2d& centroid) {
  NearestUncovered out;
  out.point = centroid;
  return out;
}

}  // namespace

NearestUncovered nearest_uncovered_diamond(const GridGeometry& grid, const GridValues& q, double c_star,
                                           const Vector2d& x, double d_max, const Vector2d& centroid) {
  demand_grid_values(grid, q);
  const long i0 = std::lround((x.x() - grid.origin.x()) / grid.spacing);
  const long j0 = std::lround((x.y() - grid.origin.y()) / grid.spacing);
  const auto rings = static_cast<int>(std::floor(d_max / grid.spacing));
  for (int d = 1; d <= rings; ++d) {
    for (const Eigen::Vector2i& offset : ring_offsets(d)) {
      const long i = i0 + offset.x();
      const long j = j0 + offset.y();
      if (i < 0 || j < 0 || i >= grid.nx || j >= grid.ny) continue;
      if (q(i, j) < c_star) return at_cell(grid, static_cast<int>(i), static_cast<int>(j));
    }
  }
  return none(centroid);
}

NearestUncovered nearest_uncovered_euclidean(const GridGeometry& grid, const GridValues& q, double c_star,
                                             const Vector2d& x, double d_max, const Vector2d& centroid) {
  demand_grid_values(grid, q);
  NearestUncovered best = none(centroid);
  double best_distance_sq = 0.0;
  for (int j = 0; j < grid.ny; ++j) {
    for (int i = 0; i < grid.nx; ++i) {  // increasing cell index: a later point must be strictly nearer
      if (!(q(i, j) < c_star)) continue;
      const double distance_sq = (grid.point(i, j) - x).squaredNorm();
      if (distance_sq <= d_max * d_max && (!best.found || distance_sq < best_distance_sq)) {
        best = at_cell(grid, i, j);
        best_distance_sq = distance_sq;
      }
    }
  }
  return best;
}

}  // namespace copulacov::reference
