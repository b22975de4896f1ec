#pragma once
/// @file
/// The in-process closed-loop simulation (SPEC §3 step order [R8], §5 metrics), entirely in C++.

#include <cstdint>
#include <memory>
#include <vector>

#include "copulacov/controller.hpp"
#include "copulacov/scenario.hpp"
#include "copulacov/team_maps.hpp"

namespace copulacov {

/// A robot came within an avoidance radius during a step (SPEC [R3], §5).
struct AvoidanceEntry {
  double time_s = 0.0;       ///< start of the step in which it happened
  int robot = 0;
  int other = 0;             ///< robot index, or obstacle index when `is_obstacle`
  bool is_obstacle = false;
  double distance_m = 0.0;   ///< closest distance along the step (P-weighted for obstacles)
};

/// Everything recorded, one row per sample (sample k at t = k·dt; the last is the final state).
/// Flat row-major arrays; shapes are given per field.
struct SimulationRecord {
  int robots = 0;
  int obstacles = 0;
  int samples = 0;
  std::vector<double> t;                  ///< (S)
  std::vector<double> poses;              ///< (S, N, 3)
  std::vector<double> controls;           ///< (S, N, 2)
  std::vector<double> values;             ///< (S, N, 4), NaN for unused objectives
  std::vector<double> goal;               ///< (S, N)
  std::vector<double> nearest_uncovered;  ///< (S, N, 2)
  std::vector<double> coverage_error;     ///< (S, N), normalised e_i/e_i(0)
  std::vector<double> covered_fraction;   ///< (S)
  std::vector<double> robot_distances;    ///< (S, N(N−1)/2), pairs (0,1), (0,2), …, (1,2), …
  std::vector<double> obstacle_distances; ///< (S, N, K), P-weighted
  std::vector<std::uint8_t> connected;    ///< (S)
  std::vector<std::uint8_t> all_within_range;  ///< (S): every pair within its R̂ (proximity share)
  std::vector<AvoidanceEntry> entries;
  std::vector<GridValues> final_maps;     ///< Q_i at the end
  GridValues final_union;                 ///< union coverage at the end

  // Metrics (SPEC §5).
  double coverage_time_s = -1.0;  ///< < 0 when full coverage was not reached
  double covered_fraction_final = 0.0;
  double proximity_fraction = 0.0;
  double connected_fraction = 0.0;
  int collisions = 0;             ///< number of avoidance-region entries
  double min_robot_distance_m = 0.0;     ///< +∞ with one robot
  double min_obstacle_distance_m = 0.0;  ///< P-weighted; +∞ without obstacles
  double simulated_s = 0.0;
  std::int64_t steps = 0;
};

/// Runs a scenario. Build once, then `run()`; or `step()` for stepwise use.
class Simulator {
 public:
  /// Throws InputError for an invalid scenario (e.g. an unsolvable copula).
  explicit Simulator(const Scenario& scenario);

  /// Runs until full coverage (if the scenario stops there) or t_max; returns the record.
  SimulationRecord run(double t_max_s);
  /// One step of [R8]: controls at t, sensing at t, motion, sharing at t + dt.
  void step();

  double time_s() const { return static_cast<double>(steps_) * scenario_.simulation.dt_s; }
  const std::vector<Pose>& poses() const { return poses_; }
  const TeamMaps& maps() const { return maps_; }
  const RobotController& controller(int i) const { return controllers_[static_cast<size_t>(i)]; }
  bool fully_covered() const { return maps_.union_uncovered_cells() == 0; }

 private:
  void evaluate_controls();
  void record_sample(SimulationRecord& rec) const;
  void check_segments(const std::vector<Pose>& before, const std::vector<Pose>& after);
  std::vector<std::vector<int>> link_neighbours() const;

  Scenario scenario_;
  std::vector<RobotController> controllers_;
  TeamMaps maps_;
  std::vector<Pose> poses_;
  std::vector<Vector2d> positions_;
  std::vector<ControlOutput> outputs_;  // controls at the current time
  std::vector<std::vector<int>> neighbours_;
  std::vector<std::uint8_t> inside_;    // per (robot, other) pair: inside an avoidance region last step
  std::vector<AvoidanceEntry> entries_;
  double min_robot_distance_m_;
  double min_obstacle_distance_m_;
  double coverage_time_s_ = -1.0;
  std::int64_t steps_ = 0;
};

/// Convenience: build and run.
SimulationRecord simulate(const Scenario& scenario, double t_max_s);

}  // namespace copulacov
