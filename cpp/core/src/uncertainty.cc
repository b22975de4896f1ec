#include "copulacov/uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"

namespace copulacov {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// The high and low words of a·b, from 32-bit halves (standard C++, no 128-bit integer type).
inline void multiply_wide(std::uint64_t a, std::uint64_t b, std::uint64_t& high, std::uint64_t& low) {
  const std::uint64_t a_lo = a & 0xffffffffULL, a_hi = a >> 32;
  const std::uint64_t b_lo = b & 0xffffffffULL, b_hi = b >> 32;
  const std::uint64_t lo_lo = a_lo * b_lo;
  const std::uint64_t hi_lo = a_hi * b_lo;
  const std::uint64_t lo_hi = a_lo * b_hi;
  const std::uint64_t hi_hi = a_hi * b_hi;
  const std::uint64_t middle = (lo_lo >> 32) + (hi_lo & 0xffffffffULL) + lo_hi;  // < 2^64: no carry lost
  high = hi_hi + (hi_lo >> 32) + (middle >> 32);
  low = (middle << 32) | (lo_lo & 0xffffffffULL);
}

// A string of bits that tells this project's streams from other uses of the same seed.
constexpr std::uint64_t kStreamKey = 0x636f70756c61636fULL;  // "copulaco"

}  // namespace

const std::vector<UncertaintyProfile>& uncertainty_profiles() {
  static const std::vector<UncertaintyProfile> profiles = [] {
    // An OptiTrack system and small skid-steer robots on 802.11, as the paper's testbed (SPEC §8). Every
    // number and its source: docs/uncertainty.md.
    UncertaintyConfig lab;
    lab.mocap_rate_hz = 100.0;       // the paper's broadcast rate
    lab.position_noise_m = 0.001;    // dynamic tracking error of a rigid body, about 1 mm
    lab.heading_noise_rad = 0.005;   // about 0.3°: 1 mm over markers some 20 cm apart
    lab.dropout_probability = 0.01;  // occlusions: one frame in a hundred per robot
    lab.estimate_timeout_s = 0.2;    // the robot nodes' stale-pose stop
    lab.latency_frames = 3;          // 30 ms: camera-to-broadcast, 802.11 delivery and the robot's own loop
    lab.speed_scale_noise = 0.05;    // wheel slip and motor response, relative, per frame
    lab.speed_noise_mps = 0.01;
    lab.turn_scale_noise = 0.1;  // skid-steer turning slips more than driving straight
    lab.turn_noise_radps = 0.02;
    return std::vector<UncertaintyProfile>{
        {"optitrack_lab",
         "OptiTrack motion capture at 100 Hz and skid-steer robots on Wi-Fi, as the paper's testbed (SPEC §8)", lab}};
  }();
  return profiles;
}

UncertaintyConfig scale_noise(UncertaintyConfig c, double factor) {
  c.position_noise_m *= factor;
  c.heading_noise_rad *= factor;
  c.dropout_probability = std::min(c.dropout_probability * factor, std::max(c.dropout_probability, 0.999));
  c.speed_scale_noise *= factor;
  c.speed_noise_mps *= factor;
  c.turn_scale_noise *= factor;
  c.turn_noise_radps *= factor;
  return c;
}

std::array<std::uint64_t, 4> philox4x64_10(std::array<std::uint64_t, 4> counter, std::array<std::uint64_t, 2> key) {
  // Salmon, Moraes, Dror, Shaw, "Parallel random numbers: as easy as 1, 2, 3" (SC 2011), Philox4x64:
  // multipliers and Weyl constants of the paper and of Random123.
  std::array<std::uint64_t, 4> x = counter;  // the state the rounds transform
  constexpr std::uint64_t kM0 = 0xD2E7470EE14C6C93ULL;
  constexpr std::uint64_t kM1 = 0xCA5A826395121157ULL;
  constexpr std::uint64_t kW0 = 0x9E3779B97F4A7C15ULL;  // golden ratio
  constexpr std::uint64_t kW1 = 0xBB67AE8584CAA73BULL;  // √3 − 1
  for (int round = 0; round < 10; ++round) {
    std::uint64_t hi0, lo0, hi1, lo1;
    multiply_wide(kM0, x[0], hi0, lo0);
    multiply_wide(kM1, x[2], hi1, lo1);
    x = {hi1 ^ x[1] ^ key[0], lo1, hi0 ^ x[3] ^ key[1], lo0};
    key[0] += kW0;
    key[1] += kW1;
  }
  return x;
}

std::array<std::uint64_t, 4> CounterRandom::block(std::int64_t frame, int robot, NoiseQuantity quantity) const {
  return philox4x64_10(
      {static_cast<std::uint64_t>(frame), static_cast<std::uint64_t>(robot), static_cast<std::uint64_t>(quantity), 0},
      {seed_, kStreamKey});
}

namespace {
inline double unit_interval(std::uint64_t word) {
  return (static_cast<double>(word >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]: ln never sees 0
}
}  // namespace

double CounterRandom::uniform(std::int64_t frame, int robot, NoiseQuantity quantity) const {
  return unit_interval(block(frame, robot, quantity)[0]);
}

double CounterRandom::normal(std::int64_t frame, int robot, NoiseQuantity quantity) const {
  const std::array<std::uint64_t, 4> b = block(frame, robot, quantity);
  const double u1 = unit_interval(b[0]);
  const double u2 = unit_interval(b[1]);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

MocapFrame measure_poses(const UncertaintyConfig& config, std::int64_t index, const std::vector<Pose>& truth) {
  const CounterRandom random(config.seed);
  MocapFrame frame;
  frame.index = index;
  frame.poses = truth;
  frame.tracked.assign(truth.size(), 1);
  for (size_t k = 0; k < truth.size(); ++k) {
    const int robot = static_cast<int>(k);
    Pose& p = frame.poses[k];
    if (config.position_noise_m > 0.0) {
      p.position_m += config.position_noise_m * Vector2d(random.normal(index, robot, NoiseQuantity::kPositionX),
                                                         random.normal(index, robot, NoiseQuantity::kPositionY));
    }
    if (config.heading_noise_rad > 0.0) {
      p.heading_rad = wrap_to_two_pi(p.heading_rad +
                                     config.heading_noise_rad * random.normal(index, robot, NoiseQuantity::kHeading));
    }
    if (index > 0 && config.dropout_probability > 0.0 &&
        random.uniform(index, robot, NoiseQuantity::kDropout) <= config.dropout_probability) {
      frame.tracked[k] = 0;
    }
  }
  return frame;
}

PoseEstimates::PoseEstimates(const MocapFrame& first)
    : poses_(first.poses), last_tracked_(first.poses.size(), first.index), newest_(first.index) {
  constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min() / 4;  // older than any timeout
  for (size_t k = 0; k < poses_.size() && k < first.tracked.size(); ++k) {
    if (!first.tracked[k]) last_tracked_[k] = kNever;
  }
}

namespace {

// h: the scenario's motion-capture frame period, dt / frames per step.
double frame_period_s(const Scenario& scenario) {
  const double dt = scenario.simulation.dt_s;
  return dt / scenario.uncertainty.frames_per_step(dt);
}

// The drive's fastest speed for robot i: 3 standard deviations of the actuation noise above k_i (eq. 47), within
// the saturation; k_i itself when the scenario has no uncertainty model.
double fastest_speed_mps(const Scenario& scenario, int robot) {
  const double k = scenario.robots[static_cast<size_t>(robot)].speed_gain_mps;
  const UncertaintyConfig& u = scenario.uncertainty;
  if (!u.active(scenario.simulation.dt_s)) return k;
  return std::min(u.speed_limit_mps, k * (1.0 + 3.0 * u.speed_scale_noise) + 3.0 * u.speed_noise_mps);
}

// The allowance for `unseen_s` of travel the estimate does not know of, at the fastest speed; what noise adds to
// the commanded k·dt within the step; and 3 standard deviations of the measured position in the plane.
double allowance_for_m(const Scenario& scenario, int robot, double unseen_s) {
  const double dt = scenario.simulation.dt_s;
  const double k = scenario.robots[static_cast<size_t>(robot)].speed_gain_mps;
  const double fastest = fastest_speed_mps(scenario, robot);
  const double sigma = scenario.uncertainty.active(dt) ? scenario.uncertainty.position_noise_m : 0.0;
  return fastest * unseen_s + (fastest - std::min(k, fastest)) * dt + 3.0 * std::sqrt(2.0) * sigma;
}

}  // namespace

double uncertainty_allowance_m(const Scenario& scenario, int robot, std::int64_t age_frames) {
  const double dt = scenario.simulation.dt_s;
  const UncertaintyConfig& u = scenario.uncertainty;
  if (!u.active(dt)) return 0.0;
  // Since the estimate was measured and until the command reaches the wheels.
  return allowance_for_m(
      scenario, robot,
      static_cast<double>(std::max<std::int64_t>(age_frames, 0) + u.latency_frames) * frame_period_s(scenario));
}

double realtime_allowance_m(const Scenario& scenario, int robot, double age_s, double hold_s) {
  const double dt = scenario.simulation.dt_s;
  const UncertaintyConfig& u = scenario.uncertainty;
  const double latency_s = u.active(dt) ? static_cast<double>(u.latency_frames) * frame_period_s(scenario) : 0.0;
  // The estimate's age, the modelled latency, and the time the command may stay on the wheels beyond dt.
  return allowance_for_m(scenario, robot, std::max(age_s, 0.0) + latency_s + std::max(hold_s - dt, 0.0));
}

std::int64_t estimate_timeout_frames(const Scenario& scenario) {
  return static_cast<std::int64_t>(
      std::floor(scenario.uncertainty.estimate_timeout_s / frame_period_s(scenario) + 1e-9));
}

void PoseEstimates::update(const MocapFrame& frame) {
  if (frame.poses.size() != poses_.size() || frame.tracked.size() != poses_.size()) {
    throw InputError("a motion-capture frame of " + std::to_string(frame.poses.size()) + " robots for a team of " +
                     std::to_string(poses_.size()));
  }
  newest_ = frame.index;
  for (size_t k = 0; k < poses_.size(); ++k) {
    if (frame.tracked[k]) {
      poses_[k] = frame.poses[k];
      last_tracked_[k] = frame.index;
    }
  }
}

namespace {

// frames per control step, checked: dt must be a whole number of frame periods.
int checked_frames_per_step(const Scenario& scenario) {
  const double dt = scenario.simulation.dt_s;
  const double rate = scenario.uncertainty.mocap_rate_hz;
  if (rate <= 0.0) return 1;
  const double ratio = dt * rate;
  const double whole = std::round(ratio);
  if (!(whole >= 1.0) || std::abs(ratio - whole) > 1e-9 * whole || whole > 1e6) {
    throw InputError("uncertainty.mocap_rate_hz = " + std::to_string(rate) + ": simulation.dt_s = " +
                     std::to_string(dt) + " s must be a whole number (1 or more) of frame periods");
  }
  return static_cast<int>(whole);
}

}  // namespace

Testbed::Testbed(const Scenario& scenario) : Testbed(scenario, checked_frames_per_step(scenario)) {}
Testbed::Testbed(const Testbed&) = default;
Testbed& Testbed::operator=(const Testbed&) = default;
Testbed::Testbed(Testbed&&) noexcept = default;
Testbed& Testbed::operator=(Testbed&&) noexcept = default;
Testbed::~Testbed() = default;

bool Testbed::fully_covered() const { return truth_->union_uncovered_cells() == 0; }

double Testbed::covered_fraction() const { return truth_->union_covered_fraction(); }

Testbed::Testbed(const Scenario& scenario, int frames_per_step)
    : Testbed(scenario, scenario.simulation.dt_s / frames_per_step) {
  frames_per_step_ = frames_per_step;
}

Testbed::Testbed(const Scenario& scenario, double frame_period_s)
    : config_(scenario.uncertainty),
      random_(scenario.uncertainty.seed),
      frame_period_s_(frame_period_s),
      frames_per_step_(1),
      queued_(scenario.robots.size()),
      current_(scenario.robots.size()),
      truth_(Indirect<TeamMaps>::make(scenario.domain.grid, scenario.domain.c_star, sensor_models(scenario))),
      everybody_(1) {
  for (size_t k = 0; k < scenario.robots.size(); ++k) {
    const RobotConfig& r = scenario.robots[k];
    poses_.push_back({r.position_m, wrap_to_two_pi(r.heading_rad)});
    positions_.push_back(r.position_m);
    everybody_[0].push_back(static_cast<int>(k));
  }
}

void Testbed::command(int robot, double u1_mps, double u2_radps) {
  std::deque<Queued>& q = queued_[static_cast<size_t>(robot)];
  const std::int64_t from = frame_ + config_.latency_frames;
  while (!q.empty() && q.back().from_frame >= from) q.pop_back();  // a newer command of the same frame wins
  q.push_back({from, u1_mps, u2_radps});
  take_due(static_cast<size_t>(robot));
}

void Testbed::take_due(size_t robot) {
  std::deque<Queued>& q = queued_[robot];
  while (!q.empty() && q.front().from_frame <= frame_) {
    current_[robot] = {q.front().u1_mps, q.front().u2_radps};
    q.pop_front();
  }
}

AppliedInput Testbed::applied(int robot) const {
  AppliedInput u = current_[static_cast<size_t>(robot)];
  // A zero input stays zero: a stopped drive does not creep.
  auto disturb = [&](double x, double scale_sd, NoiseQuantity scale_q, double offset_sd, NoiseQuantity offset_q,
                     double limit) {
    if (x == 0.0) return 0.0;
    if (scale_sd > 0.0) x *= 1.0 + scale_sd * random_.normal(frame_, robot, scale_q);
    if (offset_sd > 0.0) x += offset_sd * random_.normal(frame_, robot, offset_q);
    return std::clamp(x, -limit, limit);
  };
  u.u1_mps = disturb(u.u1_mps, config_.speed_scale_noise, NoiseQuantity::kSpeedScale, config_.speed_noise_mps,
                     NoiseQuantity::kSpeedOffset, config_.speed_limit_mps);
  u.u2_radps = disturb(u.u2_radps, config_.turn_scale_noise, NoiseQuantity::kTurnScale, config_.turn_noise_radps,
                       NoiseQuantity::kTurnOffset, config_.turn_limit_radps);
  return u;
}

void Testbed::advance() {
  truth_->sense(positions_, frame_period_s_);
  truth_->share(everybody_);
  for (size_t k = 0; k < poses_.size(); ++k) {
    const AppliedInput u = applied(static_cast<int>(k));
    poses_[k] = unicycle_step(poses_[k], u.u1_mps, u.u2_radps, frame_period_s_, headings_);
    positions_[k] = poses_[k].position_m;
  }
  ++frame_;
  for (size_t k = 0; k < queued_.size(); ++k) take_due(k);  // commands whose latency has passed reach the wheels
}

}  // namespace copulacov
