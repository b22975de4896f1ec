#pragma once
/// @file
/// Brute-force references for the nearest-uncovered searches (SPEC [R9]), shared by the GoogleTest files.

#include <gtest/gtest.h>

#include <limits>

#include "copulacov/coverage_grid.hpp"

namespace copulacov::testing {

/// The uncovered grid point of least Euclidean distance ≤ d_max from `pos`, lowest cell index on ties, by a
/// scan of every cell; `centroid` when there is none.
inline NearestUncovered euclidean_reference(const GridGeometry& g, const GridValues& q, double c_star,
                                            const Vector2d& pos, double d_max, const Vector2d& centroid) {
  NearestUncovered out;
  out.point = centroid;
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {  // increasing cell index i + j·nx: strict < keeps the lowest on ties
      if (!(q(i, j) < c_star)) continue;
      const double d2 = (g.point(i, j) - pos).squaredNorm();
      if (d2 <= d_max * d_max && d2 < best) {
        best = d2;
        out.found = true;
        out.cell = {i, j};
        out.point = g.point(i, j);
      }
    }
  }
  return out;
}

inline void expect_same(const NearestUncovered& got, const NearestUncovered& want, const char* what) {
  EXPECT_EQ(got.found, want.found) << what;
  if (want.found) {
    EXPECT_EQ(got.cell, want.cell) << what;
    EXPECT_NEAR((got.point - want.point).norm(), 0.0, 1e-12) << what;
  } else {
    EXPECT_EQ(got.point, want.point) << what << ": the centroid";
  }
}

}  // namespace copulacov::testing
