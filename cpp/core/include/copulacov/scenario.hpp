#pragma once
/// @file
/// Plain configuration structs of a scenario (SPEC §6). Filled by the TOML loader (copulacov::scenario)
/// or by hand; every field has the unit in its name where a reader could doubt it.

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/types.hpp"

namespace copulacov {

/// Heading error of (48), SPEC §3 option `heading_error`.
enum class HeadingError {
  kWrap,      ///< E = θ − φ wrapped to (−π, π]
  kHalfTurn,  ///< E wrapped modulo π to (−π/2, π/2]: turn to the nearer of φ and φ + π
  kLiteral,   ///< E = θ − φ unwrapped
};

/// Scale of the coverage objective v_i3, SPEC [R7] option `coverage_scaling`.
enum class CoverageScaling {
  kNormalized,  ///< v_i3 = e_i(t)/e_i(0) ∈ [0, 1]
  kRaw,         ///< v_i3 = e_i(t)
};

/// Which control law drives coverage, option `progress` (docs/progress.md).
enum class Progress {
  kPaper,  ///< the paper's law (45)–(49) as printed, with (37) zero once x̃*_i lies within R̃_i
  /// The progress extension: (37) pulls until the nearest uncovered point reachable in free space lies within
  /// progress_reach_fraction·R̃_i, around obstacles along a grid path, and while it does not, the descent
  /// direction of (46) is kept within a cone towards that point (docs/progress.md).
  kReach,
};

/// Which robots merge maps, SPEC §4 option `map_sharing`.
enum class MapSharing {
  kComponent,  ///< every connected component of the link graph merges
  kGlobal,     ///< everybody merges, only while the whole link graph is connected
  kAll,        ///< everybody merges at every step
  kNone,       ///< no map exchange
};

/// The coverage domain D and its grid (eqs. 27–29, Algorithm 1).
struct DomainConfig {
  Vector2d min_m{0.0, 0.0};             ///< lower-left corner (also grid point (0, 0))
  Vector2d max_m{10.0, 10.0};           ///< upper-right corner
  GridGeometry grid;                    ///< grid points covering [min_m, max_m]
  double c_star = 1.0;                  ///< satisfactory coverage level C*
  double d_max_m = 14.142135623730951;  ///< search radius of Algorithm 1 and scale of (37)
  Vector2d centroid_m{5.0, 5.0};        ///< fallback target of Algorithm 1
};

/// One robot: its start pose, objectives, copula and physical parameters.
struct RobotConfig {
  std::string name;
  /// ROS 1 graph name of the robot (its topics are /<ros_name>/pose, /<ros_name>/cmd_vel); default robot<id>
  /// with the 0-based scenario index id, as in the LCM channels COPULACOV_CMD_<id>.
  std::string ros_name;
  Vector2d position_m{0.0, 0.0};
  double heading_rad = 0.0;
  /// Objectives used, in the order of `indifference` (any subset of the four, SPEC symbols j).
  std::vector<Objective> objectives{Objective::kAvoidance, Objective::kProximity, Objective::kCoverage,
                                    Objective::kGlobalCoverage};
  std::vector<double> indifference{0.3, 0.65, 0.01, 0.01};  ///< U_j of (16)
  std::string copula_family = "frank";
  double copula_parameter = 1.0;                  ///< Frank δ (15), or the other family's parameter
  double speed_gain_mps = 1.0;                    ///< k of (47)
  double turn_gain_radps = 1.0;                   ///< k_θ of (48)
  double sensing_radius_m = 1.0;                  ///< R̃_i of (27)
  double sensing_peak = 1.0;                      ///< M_i of (27)
  double avoidance_radius_m = 0.1;                ///< r for robot–robot pairs (18)
  double detection_radius_m = 0.6;                ///< R for robot–robot pairs (18)
  double communication_radius_m = 8.0;            ///< R̂_i: proximity (23) and map-exchange range (§4)
  Matrix2d weight_matrix = Matrix2d::Identity();  ///< P for robot–robot pairs (SPEC [R2])
};

/// A point obstacle with its avoidance and detection radii and P-weighted norm.
struct ObstacleConfig {
  Vector2d position_m{0.0, 0.0};
  double avoidance_radius_m = 0.1;
  double detection_radius_m = 0.6;
  Matrix2d weight_matrix = Matrix2d::Identity();
};

/// How the proximity sum (23) over the other robots is evaluated, option `proximity_sum`.
enum class ProximitySum {
  kAuto,     ///< `moments` from kMomentsFromRobots robots up, `direct` below
  kDirect,   ///< the printed sum over every other robot: O(robots) per robot
  kMoments,  ///< team moments minus the robots within R̂: O(nearby robots), equal up to rounding
};

/// Options shared by every robot's controller (SPEC §2–3).
struct ControllerOptions {
  HeadingError heading_error = HeadingError::kWrap;
  CoverageScaling coverage_scaling = CoverageScaling::kNormalized;
  NearestUncoveredMethod nearest_uncovered = NearestUncoveredMethod::kDiamond;
  ProximitySum proximity_sum = ProximitySum::kAuto;
  /// Control law: the progress extension by default; the paper's scenarios set `paper` (docs/progress.md).
  Progress progress = Progress::kReach;
  /// `reach`: (37) is zero only once the target lies within this fraction of R̃_i (the paper: 1), in [0, 1).
  double progress_reach_fraction = 0.5;
  /// `reach`: while the target is out of reach, the descent direction −∂ρ/∂x_i makes at least this cosine with
  /// the direction to the next waypoint, in (0, 1].
  double progress_min_cosine = 0.5;
  /// `reach`: grid points closer than r_k + this to obstacle k (P-weighted) are not free space for the path to
  /// the target (> 0).
  double progress_clearance_m = 0.05;

  static constexpr int kMomentsFromRobots = 16;
  bool proximity_from_moments(int robots) const {
    return proximity_sum == ProximitySum::kMoments ||
           (proximity_sum == ProximitySum::kAuto && robots >= kMomentsFromRobots);
  }
};

/// The in-process simulation (SPEC §3 [R8], §5).
struct SimulationConfig {
  double dt_s = 0.1;       ///< Euler step and control period
  double t_max_s = 500.0;  ///< time limit (the paper caps at 500 s)
  bool stop_at_full_coverage = true;
  MapSharing map_sharing = MapSharing::kComponent;
  /// Keep every robot's final map Q_i in the record (robots × grid doubles: turn off for large teams).
  bool record_robot_maps = true;
  /// Keep the distance of every robot pair at every sample (robots²/2 doubles a sample: turn off for large
  /// teams; each robot's nearest-robot distance is recorded either way).
  bool record_pair_distances = true;
  /// Refuse a scenario whose coverage maps may need more than this many GiB (coverage_memory_bytes, the worst
  /// case of every robot holding its own view); none: no limit. A limit the scenario states, so whether it
  /// loads is the same on every machine (Python's scenario_warnings compares with this machine's memory).
  std::optional<double> memory_limit_gib;
};

/// The safety layer (docs/safety.md): inside detection regions it shortens the translational step of (47),
/// and turns the robot along the boundary, so that no robot enters an avoidance region during any step of
/// the unicycle (17), the path between the states included. Off reproduces the paper's raw discrete-time
/// dynamics (SPEC §7).
struct SafetyConfig {
  bool enabled = true;
  /// Extra clearance kept beyond every avoidance radius: P-weighted for obstacles; each robot of a pair
  /// keeps this much beyond its half of the pair's radius, so a pair keeps 2·margin_m beyond r.
  double margin_m = 1e-3;
};

/// uncertainty.sensing_credit.
enum class SensingCredit { kBounded, kMeasured };

/// The testbed's uncertainty (docs/uncertainty.md): motion-capture noise, dropouts and rate, and the
/// actuation's latency, noise and saturation. Every random number is drawn from a counter-based generator
/// keyed on (seed, frame, robot, quantity) (uncertainty.hpp), so a run depends on nothing but the scenario.
/// All off by default: then the simulator is exactly the paper's discrete-time loop.
struct UncertaintyConfig {
  std::uint64_t seed = 0;
  /// Motion-capture frames per second; 0: one frame per control step (1/dt). The true motion is integrated
  /// once per frame, so dt must be a whole number of frame periods (the paper: 100 Hz).
  double mocap_rate_hz = 0.0;
  double position_noise_m = 0.0;     ///< standard deviation of each measured coordinate
  double heading_noise_rad = 0.0;    ///< standard deviation of the measured heading
  double dropout_probability = 0.0;  ///< per robot and frame (from frame 1 on): the robot is not tracked
  /// A robot acts on its last tracked pose for at most this long; then it stops (u = 0) until motion capture
  /// tracks it again. (Sensing is credited only in frames that track the robot.)
  double estimate_timeout_s = 0.2;
  int latency_frames = 0;          ///< a command reaches the wheels this many frames after its pose
  double speed_scale_noise = 0.0;  ///< relative standard deviation of u1 (slip), per frame
  double speed_noise_mps = 0.0;    ///< additive standard deviation of u1, per frame
  double turn_scale_noise = 0.0;   ///< relative standard deviation of u2, per frame
  double turn_noise_radps = 0.0;   ///< additive standard deviation of u2, per frame
  double speed_limit_mps = std::numeric_limits<double>::infinity();   ///< |u1| the drive can apply
  double turn_limit_radps = std::numeric_limits<double>::infinity();  ///< |u2| the drive can apply
  /// Robots cover every cell to (1 + coverage_margin)·C* in their own maps: a safety factor on coverage for
  /// what the uncertainty model leaves out (sensing_credit bounds what it includes). The truth (covered_fraction,
  /// coverage_time_s) is always measured against C*. In [0, 1); not part of any profile, not scaled by
  /// noise_scale.
  double coverage_margin = 0.0;
  /// What a robot credits itself with in a frame that tracks it (docs/uncertainty.md, "Sensing credit"):
  /// kBounded, (27) shrunk by the measurement's 3σ radius, never more than it truly sensed; kMeasured, (27) at
  /// the measured position as it is, which noise can put ahead of the truth.
  SensingCredit sensing_credit = SensingCredit::kBounded;

  /// Motion-capture frames per control step (≥ 1).
  int frames_per_step(double dt_s) const {
    return mocap_rate_hz > 0.0 ? static_cast<int>(std::llround(dt_s * mocap_rate_hz)) : 1;
  }
  /// Whether anything differs from the ideal loop (one exact frame per step, commands applied as issued).
  bool active(double dt_s) const {
    return frames_per_step(dt_s) != 1 || position_noise_m > 0.0 || heading_noise_rad > 0.0 ||
           dropout_probability > 0.0 || latency_frames > 0 || speed_scale_noise > 0.0 || speed_noise_mps > 0.0 ||
           turn_scale_noise > 0.0 || turn_noise_radps > 0.0 || std::isfinite(speed_limit_mps) ||
           std::isfinite(turn_limit_radps) || coverage_margin > 0.0;
  }
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source;  ///< file it was read from, for messages
  DomainConfig domain;
  std::vector<RobotConfig> robots;
  std::vector<ObstacleConfig> obstacles;
  ControllerOptions controller;
  SimulationConfig simulation;
  SafetyConfig safety;
  UncertaintyConfig uncertainty;
};

/// The domain as the robots' controllers and maps see it: C* raised by uncertainty.coverage_margin. The truth
/// map of a run uses scenario.domain itself.
inline DomainConfig robots_domain(const Scenario& scenario) {
  DomainConfig domain = scenario.domain;
  domain.c_star *= 1.0 + scenario.uncertainty.coverage_margin;
  return domain;
}

/// Link radius of a robot pair: both must be in range of each other (SPEC §4).
inline double link_radius(const RobotConfig& a, const RobotConfig& b) {
  return std::min(a.communication_radius_m, b.communication_radius_m);
}

/// Every robot's R̂ when all robots have the same one (then it is every pair's link radius), else 0.
inline double common_link_radius(const Scenario& scenario) {
  if (scenario.robots.empty()) return 0.0;
  const double radius = scenario.robots.front().communication_radius_m;
  for (const RobotConfig& r : scenario.robots) {
    if (r.communication_radius_m != radius) return 0.0;
  }
  return radius;
}

}  // namespace copulacov
