// copulacov-mocap-sim: the world of a distributed run. Integrates every robot's unicycle (17) from its latest
// command and broadcasts all poses like a motion-capture system; keeps the true union coverage to end the run.
// The world is core's Testbed (uncertainty.hpp): the scenario's [uncertainty] — measurement noise, dropouts,
// the frame rate, command latency, actuation noise and limits — acts here exactly as in `copulacov run`.
//
// Reads   COPULACOV_CMD_<id>  velocity_command_t  each robot's inputs
// Writes  COPULACOV_MOCAP     mocap_poses_t       every robot's measured pose, every frame: --rate-hz (real
//                                                 time) or the scenario's frames (lockstep)
//         COPULACOV_TRUTH     mocap_poses_t       the true poses of the same frames, under uncertainty or with a
//                                                 pause only (for the logger: what really happened)
//
// Real time: frames at --rate-hz (default: the scenario's uncertainty.mocap_rate_hz, else 100 Hz); the noise
// flags override the scenario's values; --pause-at-s/--pause-for-s stop the broadcast for a while (robots must
// stop within their stale timeout) while COPULACOV_TRUTH goes on, so the log records the world through it.
// Lockstep: frames of the scenario's motion capture (dt / frames per step); a frame that starts a control step
// is sent only when every robot answered the last one, the frames between follow at once. The run ends at full
// coverage (if the scenario stops there) or at t_max with a frame marked last_frame.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <set>

#include <CLI/CLI.hpp>

#include "copulacov/errors.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/uncertainty.hpp"
#include "lcm_io.hpp"

namespace copulacov::nodes {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

using Clock = std::chrono::steady_clock;

struct Options {
  std::string scenario;
  std::string lcm_url;
  std::string mode = "realtime";
  double rate_hz = 0.0;   // 0: the scenario's uncertainty.mocap_rate_hz, else 100 Hz
  double noise_m = -1.0;  // < 0: the scenario's uncertainty values
  double noise_rad = -1.0;
  double dropout = -1.0;
  std::int64_t seed = -1;
  double t_max_s = -1.0;
  double pause_at_s = -1.0;
  double pause_for_s = 0.0;
  double answer_timeout_s = 60.0;
  double command_timeout_s = -1.0;  // < 0: 2 dt
  std::vector<std::string> overrides;
  std::string team_file;
  std::string key_file;
  bool insecure = false;
};

const std::string kTruthChannel = "COPULACOV_TRUTH";

// The scenario with the command line's noise flags applied to its [uncertainty].
Scenario with_flags(Scenario scenario, const Options& options) {
  UncertaintyConfig& u = scenario.uncertainty;
  if (options.noise_m >= 0.0) u.position_noise_m = options.noise_m;
  if (options.noise_rad >= 0.0) u.heading_noise_rad = options.noise_rad;
  if (options.dropout >= 0.0) u.dropout_probability = options.dropout;
  if (options.seed >= 0) u.seed = static_cast<std::uint64_t>(options.seed);
  return scenario;
}

double realtime_rate_hz(const Options& options, const Scenario& scenario) {
  if (options.rate_hz > 0.0) return options.rate_hz;
  return scenario.uncertainty.mocap_rate_hz > 0.0 ? scenario.uncertainty.mocap_rate_hz : 100.0;
}

class MocapSim {
 public:
  MocapSim(const Options& options, const Scenario& scenario)
      : options_(options),
        scenario_(scenario),
        lcm_(options.lcm_url),
        rejections_("copulacov-mocap-sim"),
        security_(Security::from_options("copulacov-mocap-sim", options.team_file, options.key_file, {options.lcm_url},
                                         options.insecure)),
        testbed_(options.mode == "lockstep" ? Testbed(scenario)
                                            : Testbed(scenario, 1.0 / realtime_rate_hz(options, scenario))),
        // The truth goes on its own channel whenever motion capture may differ from it: under uncertainty, and
        // during a pause, when motion capture is silent but the world goes on (the log still records it).
        publish_truth_(scenario.uncertainty.active(scenario.simulation.dt_s) ||
                       (options.pause_at_s >= 0.0 && options.pause_for_s > 0.0)) {
    if (!lcm_.good()) throw InputError("--lcm-url " + options.lcm_url + ": LCM could not start");
    const int n = static_cast<int>(scenario.robots.size());
    for (int i = 0; i < n; ++i) {
      lcm_.subscribe(command_channel(i), &MocapSim::on_command, this);
    }
    frames_since_command_.assign(static_cast<size_t>(n), 0);
    command_timeout_s_ = options.command_timeout_s > 0.0 ? options.command_timeout_s : default_command_hold_s(scenario);
    answered_.assign(static_cast<size_t>(n), -1);
    t_max_s_ = options.t_max_s > 0.0 ? options.t_max_s : scenario.simulation.t_max_s;
  }

  int run() { return options_.mode == "lockstep" ? run_lockstep() : run_realtime(); }

 private:
  int robots() const { return static_cast<int>(scenario_.robots.size()); }

  void on_command(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::velocity_command_t msg{};
    if (!decode(buffer, channel, msg, rejections_, security_)) return;
    try {
      check_command(msg, robots());
      if (channel != command_channel(msg.robot_id))
        throw InputError("command for robot " + std::to_string(msg.robot_id) + " on " + channel);
      if (options_.mode == "lockstep") {
        // Only the answer to the frame being waited on; a repeat of an answer changes nothing.
        if (msg.step != testbed_.frame() || answered_[static_cast<size_t>(msg.robot_id)] == msg.step) return;
      }
      testbed_.command(msg.robot_id, msg.u1_mps, msg.u2_radps);
      frames_since_command_[static_cast<size_t>(msg.robot_id)] = 0;
      answered_[static_cast<size_t>(msg.robot_id)] = msg.step;
    } catch (const InputError& e) {
      rejections_.reject("malformed velocity_command_t", e.what());
    }
  }

  // The current frame as measured (MOCAP) and as it truly is (TRUTH).
  std::pair<copulacov_msgs::mocap_poses_t, copulacov_msgs::mocap_poses_t> frames(std::int64_t utime, bool last) {
    const MocapFrame measured = testbed_.measure();
    Frame f;
    f.utime = utime;
    f.step = testbed_.frame();
    f.last = last;
    f.covered_fraction = testbed_.covered_fraction();  // the truth; a robot's claim never ends a run
    f.poses = measured.poses;
    f.tracked.assign(measured.tracked.begin(), measured.tracked.end());
    Frame truth = f;
    truth.poses = testbed_.true_poses();
    truth.tracked.assign(truth.poses.size(), true);
    return {to_message(f), to_message(truth)};
  }

  void publish(const std::pair<copulacov_msgs::mocap_poses_t, copulacov_msgs::mocap_poses_t>& frame) {
    if (publish_truth_) security_.publish(lcm_, kTruthChannel, frame.second);  // first: a logged pose has its truth
    security_.publish(lcm_, kMocapChannel, frame.first);
  }

  bool finished(double t) const {
    return (scenario_.simulation.stop_at_full_coverage && testbed_.fully_covered()) || t >= t_max_s_ - 1e-9;
  }

  int run_lockstep() {
    const double dt = scenario_.simulation.dt_s;
    const int m = testbed_.frames_per_step();
    const auto max_steps = static_cast<std::int64_t>(std::floor(t_max_s_ / dt + 1e-9));
    // Frames since the last control frame: repeated together, so a robot that lost one still gets them all.
    std::vector<std::pair<copulacov_msgs::mocap_poses_t, copulacov_msgs::mocap_poses_t>> window;
    while (!g_stop) {
      const std::int64_t f = testbed_.frame();
      const bool control = f % m == 0;
      const bool last =
          control && (f / m >= max_steps || (scenario_.simulation.stop_at_full_coverage && testbed_.fully_covered()));
      const std::int64_t utime = std::llround(static_cast<double>(f) * testbed_.frame_period_s() * 1e6);
      window.push_back(frames(utime, last));
      publish(window.back());
      if (control) {
        const auto deadline = Clock::now() + std::chrono::duration<double>(options_.answer_timeout_s);
        auto repeat = Clock::now() + std::chrono::milliseconds(500);
        while (!g_stop && std::count(answered_.begin(), answered_.end(), f) < robots()) {
          if (Clock::now() > repeat) {
            // Robots that start late or lost a frame get them again; those that answered resend their answer.
            for (const auto& frame : window) publish(frame);
            repeat = Clock::now() + std::chrono::milliseconds(500);
          }
          if (Clock::now() > deadline) {
            for (int i = 0; i < robots(); ++i) {
              if (answered_[static_cast<size_t>(i)] != f) {
                std::fprintf(stderr, "copulacov-mocap-sim: robot %d did not answer frame %lld within %.0f s\n", i,
                             static_cast<long long>(f), options_.answer_timeout_s);
              }
            }
            return 1;
          }
          lcm_.handleTimeout(50);
        }
        window.clear();
      }
      if (last || g_stop) break;
      testbed_.advance();
    }
    return 0;
  }

  int run_realtime() {
    const double period = testbed_.frame_period_s();
    const auto start = Clock::now();
    auto next = start;
    bool last = false;
    while (!g_stop && !last) {
      const double t = std::chrono::duration<double>(Clock::now() - start).count();
      last = finished(t);
      const bool paused =
          options_.pause_at_s >= 0.0 && t >= options_.pause_at_s && t < options_.pause_at_s + options_.pause_for_s;
      if (paused && !last) {
        const auto frame = frames(wall_utime(), false);
        if (publish_truth_) security_.publish(lcm_, kTruthChannel, frame.second);
      } else {
        const auto frame = frames(wall_utime(), last);
        publish(frame);
        // The last frame ends every robot's run: repeat it so that a lossy network cannot swallow it.
        for (int repeat = 0; last && repeat < 5; ++repeat) {
          lcm_.handleTimeout(20);
          publish(frame);
        }
      }
      next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
      while (!g_stop) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
        if (left <= 0) break;
        lcm_.handleTimeout(static_cast<int>(left));
      }
      // A drive keeps a command for at most --command-timeout-s of motion (default 2 dt), then stops until the
      // next: a late command cannot carry a robot further than its safety layer allowed for (real time only).
      for (size_t i = 0; i < frames_since_command_.size(); ++i) {
        if (static_cast<double>(++frames_since_command_[i]) * period > command_timeout_s_ + 1e-9) {
          testbed_.command(static_cast<int>(i), 0.0, 0.0);
        }
      }
      testbed_.advance();
    }
    return 0;
  }

  Options options_;
  Scenario scenario_;
  lcm::LCM lcm_;
  Rejections rejections_;
  Security security_;
  Testbed testbed_;
  bool publish_truth_;
  std::vector<std::int64_t> answered_;
  std::vector<std::int64_t> frames_since_command_;  // real time: frames moved on each robot's last command
  double command_timeout_s_ = 0.0;
  double t_max_s_ = 0.0;
};

}  // namespace
}  // namespace copulacov::nodes

int main(int argc, char** argv) {
  using namespace copulacov::nodes;
  Options options;
  CLI::App app{"copulacov-mocap-sim: unicycle world and motion-capture broadcast for copulacov robots over LCM"};
  app.add_option("--scenario", options.scenario, "scenario TOML file")->required()->check(CLI::ExistingFile);
  app.add_option("--lcm-url", options.lcm_url, "LCM provider URL (default: LCM's own, or $LCM_DEFAULT_URL)");
  app.add_option("--mode", options.mode, "realtime or lockstep")->check(CLI::IsMember({"realtime", "lockstep"}));
  app.add_option("--rate-hz", options.rate_hz,
                 "real time: frame rate (default: the scenario's uncertainty.mocap_rate_hz, else 100)")
      ->check(finite_positive());
  app.add_option("--noise-m", options.noise_m,
                 "position noise (standard deviation, m; overrides uncertainty.position_noise_m)")
      ->check(finite_non_negative() & CLI::Range(0.0, 10.0));
  app.add_option("--noise-rad", options.noise_rad,
                 "heading noise (standard deviation, rad; overrides uncertainty.heading_noise_rad)")
      ->check(finite_non_negative() & CLI::Range(0.0, 10.0));
  app.add_option("--dropout", options.dropout,
                 "probability that a robot is untracked in a frame (overrides uncertainty.dropout_probability)")
      ->check(finite_non_negative() & CLI::Range(0.0, 0.999999));
  app.add_option("--seed", options.seed, "seed of the noise and dropout (overrides uncertainty.seed)")
      ->check(finite_non_negative());
  app.add_option("--t-max", options.t_max_s, "time limit in seconds (default: the scenario's)")
      ->check(finite_positive());
  app.add_option("--pause-at-s", options.pause_at_s, "real time: stop broadcasting at this time ...")
      ->check(finite_non_negative());
  app.add_option("--pause-for-s", options.pause_for_s, "... for this long")->check(finite_non_negative());
  app.add_option("--answer-timeout-s", options.answer_timeout_s, "lockstep: give up waiting for a robot after this")
      ->check(finite_positive());
  app.add_option(
         "--command-timeout-s", options.command_timeout_s,
         "real time: a robot keeps a command for this long of motion, then stops until the next (default: 2 dt)")
      ->check(finite_positive());
  app.add_option("--set", options.overrides, "override a scenario value, KEY=VALUE (repeatable)");
  add_security_options(app, options.team_file, options.key_file, options.insecure);
  return run_node("copulacov-mocap-sim", app, argc, argv, [&] {
    const copulacov::Scenario scenario =
        with_flags(copulacov::load_scenario_file(options.scenario, options.overrides), options);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    MocapSim sim(options, scenario);
    return sim.run();
  });
}
