#pragma once
/// @file
/// The testbed's uncertainty (docs/uncertainty.md): what a real team meets and the paper's equations leave out.
/// Motion capture measures the true poses with noise, drops robots from frames and may run faster than the
/// controllers; each robot acts on its own estimate of the poses, credits its sensing (28) in every frame that
/// tracks it at the pose measured there (bounded so it never runs ahead of the truth, communication.hpp), and its
/// command reaches the wheels late, with noise and within the drive's limits. The true poses move by the
/// unicycle (17) integrated once per frame, and the true coverage — the one a run ends on — is sensed there.
///
/// Every random number is a pure function of (seed, frame, robot, quantity): a counter-based generator
/// (Philox4x64-10, Salmon et al. 2011, the generator of Random123 and NumPy's `Philox`), never a standard-library
/// distribution. A run depends only on its scenario: not on the order of calls, the platform's <random>, the
/// number of threads, or whether it runs in process or as separate LCM processes.

#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "copulacov/communication.hpp"
#include "copulacov/controller.hpp"
#include "copulacov/indirect.hpp"
#include "copulacov/scenario.hpp"

namespace copulacov {

class TeamMaps;

/// A named set of [uncertainty] values (docs/uncertainty.md gives the sources of each number).
struct UncertaintyProfile {
  std::string name;
  std::string description;
  UncertaintyConfig config;
};
/// The profiles a scenario can start from with `uncertainty.profile`.
const std::vector<UncertaintyProfile>& uncertainty_profiles();
/// Multiplies every standard deviation and the dropout probability by `factor` (≥ 0): 0 leaves the rate,
/// latency and limits only; 1 is `config` itself.
UncertaintyConfig scale_noise(UncertaintyConfig config, double factor);

/// Philox4x64 with 10 rounds: the block of four 64-bit words for one counter and key.
std::array<std::uint64_t, 4> philox4x64_10(std::array<std::uint64_t, 4> counter, std::array<std::uint64_t, 2> key);

/// What a draw is for: part of its counter, so that every quantity has its own independent stream.
enum class NoiseQuantity : std::uint64_t {
  kPositionX = 1,
  kPositionY = 2,
  kHeading = 3,
  kDropout = 4,
  kSpeedScale = 5,
  kSpeedOffset = 6,
  kTurnScale = 7,
  kTurnOffset = 8,
};

/// Random numbers keyed on (seed, frame, robot, quantity).
class CounterRandom {
 public:
  explicit CounterRandom(std::uint64_t seed) : seed_(seed) {}
  /// Uniform on (0, 1]: the top 53 bits of the block's first word, plus one, times 2^−53.
  double uniform(std::int64_t frame, int robot, NoiseQuantity quantity) const;
  /// Standard normal by Box–Muller, √(−2 ln u₁)·cos(2π u₂), from the block's first two words.
  double normal(std::int64_t frame, int robot, NoiseQuantity quantity) const;

 private:
  std::array<std::uint64_t, 4> block(std::int64_t frame, int robot, NoiseQuantity quantity) const;
  std::uint64_t seed_;
};

/// One motion-capture frame: every robot's measured pose, and whether it was tracked (an untracked robot's pose
/// is meaningless).
struct MocapFrame {
  std::int64_t index = 0;  ///< frame counter; frame k is taken at t = k·h, h the frame period
  std::vector<Pose> poses;
  std::vector<std::uint8_t> tracked;
};

/// The motion-capture frame `index` of the true poses under `config`: Gaussian noise on every coordinate and
/// the heading (wrapped to [0, 2π)), and per robot an independent dropout (never in frame 0: a run starts with
/// every robot located).
MocapFrame measure_poses(const UncertaintyConfig& config, std::int64_t index, const std::vector<Pose>& truth);

/// What a robot knows of the team's poses: each robot's last tracked pose and the frame it came from. Every
/// robot hears the same frames, so every robot holds the same estimates; a robot node keeps one of these, and
/// so does the in-process simulator for the whole team.
class PoseEstimates {
 public:
  /// Starts from a first frame (in a run, frame 0, which tracks every robot); a robot it does not track has
  /// no estimate until a frame does.
  explicit PoseEstimates(const MocapFrame& first);
  /// Takes the next frame (frames are taken in the order they come): a tracked robot's pose replaces its
  /// estimate; an untracked robot keeps its last one.
  void update(const MocapFrame& frame);
  const std::vector<Pose>& poses() const { return poses_; }
  /// Robot i's estimate is at most `timeout_frames` frames older than the newest frame: it may act on it.
  bool fresh(int robot, std::int64_t timeout_frames) const {
    return newest_ - last_tracked_[static_cast<size_t>(robot)] <= timeout_frames;
  }
  std::int64_t newest_frame() const { return newest_; }
  /// Frames since robot i was last tracked (0: tracked in the newest frame).
  std::int64_t age_frames(int robot) const { return newest_ - last_tracked_[static_cast<size_t>(robot)]; }

 private:
  std::vector<Pose> poses_;
  std::vector<std::int64_t> last_tracked_;
  std::int64_t newest_ = 0;
};

/// How far robot i's true position may be from its estimate while its next command is applied, which the
/// safety layer adds to its margin (docs/uncertainty.md): the drive's fastest motion (3 standard deviations of
/// its noise) over the estimate's age, the command latency and the step, beyond the commanded step itself, plus
/// 3 standard deviations of the measured position in the plane. 0 when the scenario's uncertainty is inactive.
double uncertainty_allowance_m(const Scenario& scenario, int robot, std::int64_t age_frames);

/// The same for a robot running against the wall clock (copulacov-robot in real time, on a testbed): the
/// estimate is `age_s` old, and the drive may keep a command for up to `hold_s` (its command timeout) instead
/// of dt, because the next command can be late. The allowance covers the fastest motion over the age, the
/// scenario's modelled latency and hold_s − dt, plus the scenario's measurement noise if it has an uncertainty
/// model; unlike uncertainty_allowance_m it is not 0 without one, since real time always has an age and a hold.
double realtime_allowance_m(const Scenario& scenario, int robot, double age_s, double hold_s);

/// The longest a drive keeps one command in real time unless told otherwise: 2 dt. copulacov-mocap-sim stops a
/// command after this much motion, and copulacov-robot's safety layer allows for it; both take it from here.
inline double default_command_hold_s(const Scenario& scenario) { return 2.0 * scenario.simulation.dt_s; }

/// uncertainty.estimate_timeout_s in frames of the scenario's motion capture (dt / frames per step each).
std::int64_t estimate_timeout_frames(const Scenario& scenario);

/// The applied input of one robot: its command `frames` late, with per-frame noise, within the drive's limits.
struct AppliedInput {
  double u1_mps = 0.0;
  double u2_radps = 0.0;
};

/// The true world of a run under the testbed's uncertainty: true poses, integrated once per frame of period
/// h = dt / frames_per_step by the unicycle (17); the true coverage (28) sensed at them for h each frame; each
/// robot's command queued for `latency_frames` and applied with noise and saturation. The in-process simulator
/// and copulacov-mocap-sim both run one, so a lockstep LCM run equals `copulacov run` to the bit.
class Testbed {
 public:
  /// Throws InputError when dt is not a whole number of frame periods.
  explicit Testbed(const Scenario& scenario);
  /// A world whose frames follow a clock of their own (copulacov-mocap-sim in real time): frames of
  /// `frame_period_s`, whatever the controllers' period.
  Testbed(const Scenario& scenario, double frame_period_s);
  Testbed(const Testbed& other);
  Testbed& operator=(const Testbed& other);
  Testbed(Testbed&&) noexcept;
  Testbed& operator=(Testbed&&) noexcept;
  ~Testbed();

  double frame_period_s() const { return frame_period_s_; }
  int frames_per_step() const { return frames_per_step_; }
  /// The current frame's index: the world is at t = frame·h.
  std::int64_t frame() const { return frame_; }
  const std::vector<Pose>& true_poses() const { return poses_; }
  /// The motion-capture frame of now.
  MocapFrame measure() const { return measure_poses(config_, frame_, poses_); }

  /// Robot i's command issued now; from frame + latency_frames on the wheels get it (until a newer one).
  void command(int robot, double u1_mps, double u2_radps);
  /// What robot i's wheels apply during the current frame.
  AppliedInput applied(int robot) const;
  /// One frame: the true coverage gains h·S (27) at the true positions (left rectangle rule, as (28)), then
  /// every robot moves by its applied input for h.
  void advance();

  /// The true coverage (TeamMaps is internal to the library, not installed).
  const TeamMaps& truth() const { return *truth_; }
  bool fully_covered() const;
  double covered_fraction() const;

 private:
  UncertaintyConfig config_;
  CounterRandom random_;
  double frame_period_s_;
  int frames_per_step_;
  std::int64_t frame_ = 0;
  std::vector<Pose> poses_;
  std::vector<Vector2d> positions_;
  HeadingVectors headings_;  // the Euler steps' heading vectors
  // Per robot: commands not yet reaching the wheels, with the frame from which they apply; and the current one.
  struct Queued {
    std::int64_t from_frame;
    double u1_mps;
    double u2_radps;
  };
  std::vector<std::deque<Queued>> queued_;
  // Moves robot k's commands whose frame has come from its queue to the wheels.
  void take_due(size_t robot);
  Testbed(const Scenario& scenario, int frames_per_step);  // dt must be that many frames (checked by the caller)
  std::vector<AppliedInput> current_;
  Indirect<TeamMaps> truth_;                 // null only in a moved-from testbed
  std::vector<std::vector<int>> everybody_;  // one group: the truth is the union of everybody's sensing
};

}  // namespace copulacov
