// Google Benchmark micro-benchmarks of the per-step kernels (never timed assertions in tests).
//   cmake -S . -B build/bench -DCOPULACOV_BUILD_BENCHMARKS=ON && cmake --build build/bench
//   build/bench/bench/copulacov_micro_kernels
// `TouchDisk` is the floor: reading every cell of one sensing disk once. The other kernels are compared to it.
#include <benchmark/benchmark.h>

#include <random>

#include "copulacov/controller.hpp"
#include "copulacov/copula.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/neighbours.hpp"
#include "copulacov/objectives.hpp"

namespace copulacov {
namespace {

GridGeometry paper_grid() {
  GridGeometry g;
  g.origin = {0.0, 0.0};
  g.spacing = 0.1;
  g.nx = 101;
  g.ny = 101;
  return g;
}

// A map covered except for a few random holes (the end phase of a run, the hardest for the search).
CoverageMap mostly_covered(const GridGeometry& grid, double uncovered_share) {
  CoverageMap map(grid, 1.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  for (int cell = 0; cell < grid.cells(); ++cell) map.set(cell, coin(rng) < uncovered_share ? 0.5 : 1.5);
  return map;
}

void TouchDisk(benchmark::State& state) {
  const GridGeometry grid = paper_grid();
  GridValues q = GridValues::Constant(grid.nx, grid.ny, 0.5);
  for (auto _ : state) {
    double sum = 0.0;
    grid.for_each_in_disk({5.03, 4.97}, 1.0, [&](int cell, double, double, double) { sum += q.data()[cell]; });
    benchmark::DoNotOptimize(sum);
  }
}
BENCHMARK(TouchDisk);

void AddSensing(benchmark::State& state) {
  const GridGeometry grid = paper_grid();
  GridValues q = GridValues::Zero(grid.nx, grid.ny);
  for (auto _ : state) add_sensing(grid, q, {5.03, 4.97}, 1.0, 1.0, 1e-9);
  benchmark::DoNotOptimize(q.data());
}
BENCHMARK(AddSensing);

void RobotMapsOwnSensing(benchmark::State& state) {
  const GridGeometry grid = paper_grid();
  RobotMaps maps(grid, 1.0, static_cast<int>(state.range(0)));
  const SensorModel sensor{1.0, 1.0};
  for (auto _ : state) maps.add_sensing(0, {5.03, 4.97}, sensor, 1e-9);
}
BENCHMARK(RobotMapsOwnSensing)->Arg(3)->Arg(20);

void CoverageDirection(benchmark::State& state) {
  const GridGeometry grid = paper_grid();
  const CoverageMap map = mostly_covered(grid, 0.5);
  for (auto _ : state) {
    benchmark::DoNotOptimize(coverage_direction(map, {5.03, 4.97}, 1.0, 1.0));
  }
}
BENCHMARK(CoverageDirection);

void NearestUncovered(benchmark::State& state) {
  const GridGeometry grid = paper_grid();
  const CoverageMap map = mostly_covered(grid, static_cast<double>(state.range(1)) / 1000.0);
  const auto method = state.range(0) == 0 ? NearestUncoveredMethod::kDiamond : NearestUncoveredMethod::kEuclidean;
  for (auto _ : state) {
    benchmark::DoNotOptimize(find_nearest_uncovered(map, {5.03, 4.97}, 14.14, {5.0, 5.0}, method));
  }
}
// method (0 diamond, 1 euclidean) × uncovered share in ‰.
BENCHMARK(NearestUncovered)->Args({0, 1})->Args({0, 100})->Args({1, 1})->Args({1, 100});

// One step of the team's maps: every robot senses, one group shares (the common case of a team that stays
// connected). Arg: robots, spread over a 1001 × 1001 grid. Per robot this is one disk of the floor above.
void TeamMapsStep(benchmark::State& state) {
  GridGeometry grid = paper_grid();
  grid.nx = grid.ny = 1001;
  const int n = static_cast<int>(state.range(0));
  std::vector<SensorModel> sensors(static_cast<size_t>(n), SensorModel{1.0, 1.0});
  TeamMaps maps(grid, 1.0, sensors);
  std::vector<Vector2d> positions;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> where(5.0, 95.0);
  for (int i = 0; i < n; ++i) positions.emplace_back(where(rng), where(rng));
  std::vector<std::vector<int>> everybody(1);
  for (int i = 0; i < n; ++i) everybody[0].push_back(i);
  double step_m = 0.01;
  for (auto _ : state) {
    for (Vector2d& p : positions) p.x() += step_m;  // back and forth by 1 cm: a fixed, mostly uncovered area
    step_m = -step_m;
    maps.sense(positions, 1e-6);
    maps.share(everybody);
  }
  state.counters["per_robot_us"] = benchmark::Counter(
      static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(TeamMapsStep)->Arg(3)->Arg(100)->Unit(benchmark::kMicrosecond);

std::vector<Vector2d> team(int n, double side) {
  std::vector<Vector2d> positions;
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> where(0.0, side);
  for (int i = 0; i < n; ++i) positions.emplace_back(where(rng), where(rng));
  return positions;
}

// The proximity sum (23) for one robot: direct over every robot, and moments minus the robots within R̂.
void ProximityDirect(benchmark::State& state) {
  const auto positions = team(static_cast<int>(state.range(0)), 100.0);
  for (auto _ : state) {
    double v = 0.0;
    for (const Vector2d& p : positions) v += proximity_value(positions[0], p, 8.0);
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(ProximityDirect)->Arg(100)->Arg(500);

void ProximityMomentsQuery(benchmark::State& state) {
  const auto positions = team(static_cast<int>(state.range(0)), 100.0);
  const TeamState state_now(positions, true, 4.0);
  std::vector<int> near;
  for (auto _ : state) {
    Vector2d g;
    double v = state_now.moments().sum_over_all(positions[0], 8.0, &g);
    state_now.index().within(positions[0], 8.0, near);
    for (int j : near) {
      const double m = (positions[0] - positions[static_cast<size_t>(j)]).squaredNorm() - 64.0;
      v -= m * m;
    }
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(ProximityMomentsQuery)->Arg(100)->Arg(500);

void GoalAndWeights(benchmark::State& state) {
  AttributeVector u(4);
  u << 0.3, 0.65, 0.01, 0.01;
  const UtilityCopula copula(u, make_frank_generator(1.0));
  AttributeVector v(4);
  v << 0.2, 0.0, 0.6, 0.01;
  AttributeVector weights;
  for (auto _ : state) benchmark::DoNotOptimize(copula.goal_and_weights(v, &weights));
}
BENCHMARK(GoalAndWeights);

}  // namespace
}  // namespace copulacov

BENCHMARK_MAIN();
