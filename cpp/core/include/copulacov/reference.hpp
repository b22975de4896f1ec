#pragma once
/// @file
/// The reference layer: the paper's coverage mathematics (SPEC §2, eqs. 27–36 and Algorithm 1) stated equation
/// by equation as plain loops over every grid point, in doubles, for a reader to check against the paper and for
/// the tests to check the fast kernels against. Nothing in the simulator or the robot nodes calls it: they run
/// the fast kernels (the disk enumeration of grid.hpp; the tiles, uncovered-cell bits, block index and fixed-point
/// increments internal to the library, cpp/core/internal/copulacov/kernels/), which the property tests in
/// tests/cpp/test_reference_layer.cc, test_coverage_grid.cc and test_grid_properties.cc hold to these definitions.
///
/// The pointwise formulas (27) S, dS/dp and the penalty h of (29) are the one-line functions of objectives.hpp,
/// as are the global-coverage objective (37)–(38), which have no fast variant.
///
/// Notation: grid points p̃ = origin + h·(i, j) (GridGeometry::point, h = spacing), Q the cumulative coverage,
/// C* the desired coverage, x_i the robot's position, M its sensing peak, R̃ its sensing radius.

#include <vector>

#include <Eigen/Core>

#include "copulacov/grid.hpp"
#include "copulacov/types.hpp"

namespace copulacov::reference {

/// (28), left rectangle rule: Q(p̃) += dt·S(‖x_i − p̃‖²) at every grid point p̃, with S of (27),
/// S(p) = (M/R̃⁴)·max{0, R̃² − p}².
void add_sensing(const GridGeometry& grid, GridValues& q, const Vector2d& x, double peak, double sensing_radius,
                 double dt);

/// (29): e = Σ_p̃ h(C* − Q(p̃))·h², with h(z) = max{0, z}³ and φ ≡ 1.
double coverage_error(const GridGeometry& grid, const GridValues& q, double c_star);

/// (32)–(36), SPEC [R6]: a_i = 2 Σ_p̃ h′(C* − Q(p̃))·S′(‖x_i − p̃‖²)·(x_i − p̃)·h², with h′(z) = 3 max{0, z}²
/// and S′(p) = dS/dp = −2(M/R̃⁴)·max{0, R̃² − p}. Since S′ ≤ 0, a_i points towards under-covered points.
Vector2d coverage_direction(const GridGeometry& grid, const GridValues& q, double c_star, const Vector2d& x,
                            double peak, double sensing_radius);

/// The cell offsets (Δi, Δj) of Algorithm 1's L1 ring of radius d ≥ 1, in the order they are scanned
/// (SPEC [R9]): for k = 0..d, (−d + k, −k) then (d − k, k); then for k = 1..d − 1, (−k, d − k) then (d − k, −k).
/// The printed loop bounds visit the corners twice; the second visits are left out.
std::vector<Eigen::Vector2i> ring_offsets(int d);

/// Algorithm 1, SPEC [R9]: from the cell nearest x_i (halves rounded away from zero), scan the rings
/// d = 1, 2, …, ⌊d_max/h⌋ and return the first cell inside the grid with Q < C*; the centroid when there is none.
NearestUncovered nearest_uncovered_diamond(const GridGeometry& grid, const GridValues& q, double c_star,
                                           const Vector2d& x, double d_max, const Vector2d& centroid);

/// The `euclidean` option of SPEC [R9]: the grid point with Q < C* of least Euclidean distance ≤ d_max from x_i
/// (the lowest cell index i + j·nx among equals); the centroid when there is none.
NearestUncovered nearest_uncovered_euclidean(const GridGeometry& grid, const GridValues& q, double c_star,
                                             const Vector2d& x, double d_max, const Vector2d& centroid);

}  // namespace copulacov::reference
