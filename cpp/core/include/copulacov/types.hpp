#pragma once
/// @file
/// Small fixed-capacity vector types used on the hot path (no heap allocation per control step).

#include <Eigen/Core>

namespace copulacov {

/// The paper's objectives, in its order (SPEC symbols j = 1..4).
enum class Objective { kAvoidance = 0, kProximity = 1, kCoverage = 2, kGlobalCoverage = 3 };
inline constexpr int kNumObjectiveKinds = 4;

/// Largest copula dimension supported (the paper uses at most 4 objectives).
inline constexpr int kMaxAttributes = 16;

/// A vector of copula attributes / objective values: dynamic size, stored inline.
using AttributeVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxAttributes, 1>;

using Eigen::Matrix2d;
using Eigen::Vector2d;

}  // namespace copulacov
