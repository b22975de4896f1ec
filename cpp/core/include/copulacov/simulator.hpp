#pragma once
/// @file
/// The in-process closed-loop simulation (SPEC §3 step order [R8], §5 metrics), entirely in C++.

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "copulacov/communication.hpp"
#include "copulacov/controller.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/indirect.hpp"
#include "copulacov/safety.hpp"
#include "copulacov/scenario.hpp"
#include "copulacov/uncertainty.hpp"

namespace copulacov {

class TeamMaps;

/// A robot came within an avoidance radius during a step (SPEC [R3], §5).
struct AvoidanceEntry {
  double time_s = 0.0;  ///< start of the step in which it happened
  int robot = 0;
  int other = 0;  ///< robot index, or obstacle index when `is_obstacle`
  bool is_obstacle = false;
  double distance_m = 0.0;  ///< closest distance along the step (P-weighted for obstacles)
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
  std::vector<double> covered_fraction;   ///< (S): the true coverage (at the true poses), which ends a run
  /// (S): the union of what the robots sensed at the poses they measured; equal to covered_fraction without
  /// the testbed's uncertainty (docs/uncertainty.md)
  std::vector<double> sensed_covered_fraction;
  /// (S, N, 3): each robot's estimate of its own pose, on which it acted; empty without the uncertainty
  std::vector<double> measured_poses;
  /// (S, N): the robot's estimate was fresh, so it drove; empty without the uncertainty
  std::vector<std::uint8_t> acting;
  std::vector<double> robot_distances;          ///< (S, N(N−1)/2), pairs (0,1), (0,2), …, (1,2), …; empty unless
                                                ///< simulation.record_pair_distances
  std::vector<double> nearest_robot_distance;   ///< (S, N): distance to the nearest other robot (+∞ alone)
  std::vector<double> obstacle_distances;       ///< (S, N, K), P-weighted
  std::vector<std::uint8_t> connected;          ///< (S)
  std::vector<std::uint8_t> all_within_range;   ///< (S): every pair within its R̂ (proximity share)
  std::vector<std::uint8_t> safety_intervened;  ///< (S, N): the safety layer shortened that command
  std::vector<std::uint8_t> progress_changed;   ///< (S, N): the progress extension changed the paper's command
  std::vector<AvoidanceEntry> entries;
  std::vector<GridValues> final_maps;  ///< Q_i at the end
  GridValues final_union;              ///< union coverage at the end

  // Metrics (SPEC §5).
  double coverage_time_s = -1.0;  ///< < 0 when full coverage was not reached
  double covered_fraction_final = 0.0;
  double proximity_fraction = 0.0;
  double connected_fraction = 0.0;
  int collisions = 0;  ///< number of avoidance-region entries
  /// Commands the safety layer shortened, over the commands applied (samples 0..S−2; docs/safety.md).
  std::int64_t safety_interventions = 0;
  /// Commands the progress extension changed from the paper's law, over the commands applied (docs/progress.md).
  std::int64_t progress_changes = 0;
  /// Per objective (paper order): (sample, robot) pairs whose weight w = e^{−v} (39) is below the smallest
  /// normal double, so the copula no longer weighs that objective (SPEC §5.3); 0 for unused objectives.
  std::array<std::int64_t, kNumObjectiveKinds> inactive_objective_steps{};
  /// Commands a robot withheld (u = 0, no sensing) because its pose estimate was older than
  /// uncertainty.estimate_timeout_s, over samples 0..S−2.
  std::int64_t stale_estimate_steps = 0;
  double min_robot_distance_m = 0.0;     ///< +∞ with one robot
  double min_obstacle_distance_m = 0.0;  ///< P-weighted; +∞ without obstacles
  double simulated_s = 0.0;
  std::int64_t steps = 0;
};

/// Builds the SimulationRecord of a run from its samples: the simulator feeds it, and so does a replay of a
/// distributed run's log, so both report the same metrics by construction (SPEC §5).
class RunRecorder {
 public:
  explicit RunRecorder(const Scenario& scenario);
  /// Reserves room for `samples` samples (at most 64 MiB in all), so that the arrays do not grow, and move,
  /// sample by sample. Optional; untouched room costs no resident memory.
  void reserve(std::int64_t samples);
  /// Sample at time t (in order): poses, each robot's controller output and the union's covered share.
  /// `links`, if given, is links(positions of `poses`), already computed by the caller.
  /// `belief`, under the testbed's uncertainty: what the robots believed (see SimulationRecord).
  struct Belief {
    const std::vector<Pose>* measured_poses = nullptr;
    const std::vector<std::uint8_t>* acting = nullptr;
    double sensed_covered_fraction = 0.0;
  };
  void sample(double t_s, const std::vector<Pose>& poses, const std::vector<ControlOutput>& outputs,
              double covered_fraction, const std::vector<std::vector<int>>* links = nullptr,
              const Belief* belief = nullptr);
  /// The step from `before` (at t_s) to `after`: avoidance-region entries and closest approaches along the
  /// straight Euler segments (SPEC §5 [R3]).
  void step(double t_s, const std::vector<Pose>& before, const std::vector<Pose>& after);
  /// The record with its metrics; `coverage_time_s` < 0 when full coverage was not reached.
  SimulationRecord finish(double coverage_time_s, std::int64_t steps, double simulated_s,
                          std::vector<GridValues> final_maps, GridValues final_union);
  /// Link adjacency (‖x_i − x_j‖ ≤ R̂_ij) of these positions.
  std::vector<std::vector<int>> links(const std::vector<Vector2d>& positions) const;
  /// The same into `out`, reusing its storage and this recorder's.
  void links(const std::vector<Vector2d>& positions, std::vector<std::vector<int>>& out);

 private:
  // Up to this many robots, pair searches compare every pair instead of building a neighbour index.
  static constexpr std::size_t kAllPairsRobots = 16;
  void check(double t_s, const std::vector<Pose>& before, const std::vector<Pose>& after);
  // Appends each robot's distance to its nearest other robot; `links` is the link graph of `positions`.
  void nearest_robot_distances(const std::vector<Vector2d>& positions, const std::vector<std::vector<int>>& links);

  Scenario scenario_;
  SimulationRecord record_;
  std::vector<std::uint8_t> inside_;         // per (robot, other): inside an avoidance region at the last check
  std::vector<std::size_t> inside_slots_;    // the slots of inside_ that are set
  std::vector<std::size_t> inside_scratch_;  // check()'s next inside_slots_
  std::vector<double> obstacle_norm_bound_;  // per obstacle, √λ with ‖v‖_W ≥ √λ·‖v‖ (0: none known)
  double longest_link_m_ = 0.0;              // the largest R̂
  bool one_link_radius_ = false;             // every robot has that R̂ (common_link_radius)
  double min_robot_distance_m_;
  double min_obstacle_distance_m_;
  bool started_ = false;
  // Storage reused from step to step and sample to sample.
  GraphWorkspace graph_;                     // links(), and the components of a sample's link graph
  std::vector<Vector2d> points_;             // check(): positions at the start of the step; sample(): the positions
  std::vector<int> everybody_;               // nearest_robot_distances(): 0 … n − 1
  std::vector<std::vector<int>> own_links_;  // sample(): the link graph when the caller gives none
};

/// Runs a scenario. Build once, then `run()`; or `step()` for stepwise use.
class Simulator {
 public:
  /// Throws InputError for an invalid scenario (e.g. an unsolvable copula).
  explicit Simulator(const Scenario& scenario);
  Simulator(Simulator&&) noexcept;
  Simulator& operator=(Simulator&&) noexcept;
  ~Simulator();

  /// Runs until full coverage (if the scenario stops there) or t_max; returns the record.
  SimulationRecord run(double t_max_s);
  /// One step of [R8]: controls at t, sensing at t, motion, sharing at t + dt.
  void step();

  double time_s() const { return static_cast<double>(steps_) * scenario_.simulation.dt_s; }
  /// The true poses.
  const std::vector<Pose>& poses() const { return poses_; }
  /// The poses the robots act on: the true ones, or under the testbed's uncertainty their estimates.
  const std::vector<Pose>& believed_poses() const { return estimates_ ? estimates_->poses() : poses_; }
  /// The robots' maps (each Q_i as the robot sensed it). TeamMaps is internal to the library (not installed).
  const TeamMaps& maps() const { return *maps_; }
  /// Robot i's map Q_i as a grid (a copy).
  GridValues map_values(int i) const;
  /// The union Σ_k own_k of what the robots sensed, unsaturated, as a grid (a copy).
  GridValues union_values() const;
  const RobotController& controller(int i) const { return controllers_[static_cast<size_t>(i)]; }
  const std::vector<ControlOutput>& outputs() const { return outputs_; }
  /// The true coverage (SPEC §5): without the testbed's uncertainty the union of the robots' own sensing.
  bool fully_covered() const;
  double covered_fraction() const;
  /// The union of what the robots sensed, where they believed they were.
  double sensed_covered_fraction() const;

 private:
  // Every robot's controls at the current poses; `links`, if given, is the link graph of these positions.
  void evaluate_controls(const std::vector<std::vector<int>>* links);
  // step() under the testbed's uncertainty.
  void step_testbed();
  void sample();

  Scenario scenario_;
  std::vector<RobotController> controllers_;
  SafetyFilter safety_;      // between the control law and the unicycle step (docs/safety.md)
  Indirect<TeamMaps> maps_;  // null only in a moved-from simulator
  RunRecorder recorder_;
  std::vector<Pose> poses_;
  std::vector<Vector2d> positions_;
  std::vector<ControlOutput> outputs_;  // controls at the current time
  // Each robot's sensing disk at the current position: enumerated once for the coverage direction (35) and
  // again used for the next step's sensing (28), which happens at the same position.
  std::vector<GridGeometry::Disk> disks_;
  std::vector<std::vector<int>> links_;  // link graph at the current positions
  double common_link_radius_m_ = 0.0;    // common_link_radius(scenario_)
  // Storage reused from step to step.
  ControlWorkspace workspace_;  // every robot's control step, one after the other
  GraphWorkspace graph_;        // the sharing groups
  TeamState team_;
  std::vector<Pose> before_;
  std::vector<std::vector<int>> groups_;
  double coverage_time_s_ = -1.0;
  std::int64_t steps_ = 0;
  // The testbed's uncertainty (docs/uncertainty.md), when the scenario has any: the true world, the team's
  // pose estimates (poses_ are then the true poses, positions_ the estimated positions) and which robots act.
  std::unique_ptr<Testbed> testbed_;
  std::unique_ptr<PoseEstimates> estimates_;
  std::vector<std::uint8_t> acting_;
  std::vector<std::uint8_t> tracked_;  // per robot: tracked in the frame being sensed
  std::int64_t estimate_timeout_frames_ = 0;
};

/// The most steps one run may take (t_max / dt): beyond it a step count no longer means a duration.
inline constexpr double kMaxSimulationSteps = 1e9;

/// Convenience: build and run.
SimulationRecord simulate(const Scenario& scenario, double t_max_s);

/// The record of a run given its samples (e.g. decoded from a distributed run's log): poses and each
/// robot's controller output per sample, k = 0..S−1 at t = k·dt. The union coverage is rebuilt from the
/// poses exactly as the simulator builds it, so a lockstep run reproduces `simulate` to the bit.
SimulationRecord evaluate_run(const Scenario& scenario, const std::vector<std::vector<Pose>>& poses,
                              const std::vector<std::vector<ControlOutput>>& outputs);

/// What a run under the testbed's uncertainty (docs/uncertainty.md) leaves to rebuild its record from.
struct RunSamples {
  /// The true poses at every motion-capture frame: (S − 1)·m + 1 frames, m = frames per control step.
  std::vector<std::vector<Pose>> true_poses;
  std::vector<std::vector<ControlOutput>> outputs;  ///< per sample (control step), every robot
  std::vector<std::vector<Pose>> measured_poses;    ///< per sample: each robot's own estimate
  std::vector<std::vector<std::uint8_t>> acting;    ///< per sample: whether the robot drove
};

/// The record of a run under the testbed's uncertainty, rebuilt as the simulator builds it: the true coverage
/// from the true poses at every frame; the sensed coverage from motion capture's frames of them (measure_poses
/// with the scenario's seed, frame 0 the run's first), each tracked robot crediting itself at its measured
/// position; collisions along every frame's segment. With the scenario's uncertainty inactive it is
/// evaluate_run of the poses.
SimulationRecord evaluate_run(const Scenario& scenario, const RunSamples& samples);

}  // namespace copulacov
