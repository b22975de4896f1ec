#pragma once
/// @file
/// Grids, and comparing nearest-uncovered answers (SPEC [R9]) with those of the reference layer
/// (copulacov/reference.hpp), shared by the GoogleTest files.

#include <gtest/gtest.h>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"

namespace copulacov::testing {

/// The grid of nx × ny points from `origin`, `spacing` apart.
inline GridGeometry make_grid(const Vector2d& origin, double spacing, int nx, int ny) {
  GridGeometry g;
  g.origin = origin;
  g.spacing = spacing;
  g.nx = nx;
  g.ny = ny;
  return g;
}

/// Two answers of a nearest-uncovered search (SPEC [R9]) agree: the same cell, or both none and the centroid.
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
