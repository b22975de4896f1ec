#pragma once
/// @file
/// Forwarding header: the coverage grid's public interface is grid.hpp, which this includes, so a program that
/// includes coverage_grid.hpp builds unchanged. The map and kernel types (CoverageMap, ChunkedValues, TiledValues,
/// UncoveredBlocks, CoverageArithmetic) are internal to the library and not installed; docs/library.md lists the
/// installed headers.

#include "copulacov/grid.hpp"
