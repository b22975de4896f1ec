// copulacov-mocap-sim: the world of a distributed run. Integrates every robot's unicycle (17) from its latest
// command and broadcasts all poses like a motion-capture system; keeps the true union coverage to end the run.
//
// Reads   COPULACOV_CMD_<id>  velocity_command_t  each robot's inputs
//         COPULACOV_STATUS_<id> robot_status_t    real time: a robot reporting a complete map ends the run
// Writes  COPULACOV_MOCAP     mocap_poses_t       every robot's pose: --rate-hz (real time) or one frame per
//                                                 control step (lockstep)
//
// Real time: frames at --rate-hz with optional Gaussian noise and dropout; --pause-at-s/--pause-for-s stop the
// broadcast for a while (robots must stop within their stale timeout).
// Lockstep: frame k+1 is sent only when every robot answered frame k; no noise. The run ends at full
// coverage (if the scenario stops there) or at t_max with a frame marked last_frame.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <random>
#include <set>

#include <CLI/CLI.hpp>

#include "copulacov/errors.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/team_maps.hpp"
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
  double rate_hz = 100.0;
  double noise_m = 0.0;
  double noise_rad = 0.0;
  double dropout = 0.0;
  unsigned seed = 1;
  double t_max_s = -1.0;
  double pause_at_s = -1.0;
  double pause_for_s = 0.0;
  double answer_timeout_s = 60.0;
  double command_timeout_s = 0.5;
  std::vector<std::string> overrides;
};


class MocapSim {
 public:
  MocapSim(const Options& options, const Scenario& scenario)
      : options_(options),
        scenario_(scenario),
        lcm_(options.lcm_url),
        rejections_("copulacov-mocap-sim"),
        world_(scenario.domain.grid, scenario.domain.c_star, sensor_models(scenario)),
        everybody_(1),
        rng_(options.seed) {
    if (!lcm_.good()) throw InputError("--lcm-url " + options.lcm_url + ": LCM could not start");
    const int n = static_cast<int>(scenario.robots.size());
    for (int i = 0; i < n; ++i) {
      const RobotConfig& r = scenario.robots[static_cast<size_t>(i)];
      poses_.push_back({r.position_m, wrap_to_two_pi(r.heading_rad)});
      everybody_[0].push_back(i);
      lcm_.subscribe(command_channel(i), &MocapSim::on_command, this);
      lcm_.subscribe(status_channel(i), &MocapSim::on_status, this);
    }
    commands_.assign(static_cast<size_t>(n), {0.0, 0.0});
    command_time_.assign(static_cast<size_t>(n), Clock::now());
    answered_.assign(static_cast<size_t>(n), -1);
    t_max_s_ = options.t_max_s > 0.0 ? options.t_max_s : scenario.simulation.t_max_s;
  }

  int run() { return options_.mode == "lockstep" ? run_lockstep() : run_realtime(); }

 private:
  int robots() const { return static_cast<int>(poses_.size()); }

  void on_command(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::velocity_command_t msg;
    if (!decode(buffer, channel, msg, rejections_)) return;
    try {
      check_command(msg, robots());
      if (channel != command_channel(msg.robot_id)) throw InputError("command for robot " + std::to_string(msg.robot_id) + " on " + channel);
      if (options_.mode == "lockstep" && msg.step != step_) return;  // an answer to another frame
      commands_[static_cast<size_t>(msg.robot_id)] = {msg.u1_mps, msg.u2_radps};
      command_time_[static_cast<size_t>(msg.robot_id)] = Clock::now();
      answered_[static_cast<size_t>(msg.robot_id)] = msg.step;
    } catch (const InputError& e) {
      rejections_.reject("malformed velocity_command_t", e.what());
    }
  }

  // Real time: a robot whose fused map is complete means the team's own sensing covers everything (a copy
  // never exceeds its owner's layer), even where the world's 100 Hz integration of the true poses lags a cell.
  void on_status(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::robot_status_t msg;
    if (!decode(buffer, channel, msg, rejections_)) return;
    if (options_.mode == "realtime" && msg.active && msg.covered_fraction >= 1.0) team_covered_ = true;
  }

  Frame frame(std::int64_t utime, bool last, bool noisy) {
    Frame f;
    f.utime = utime;
    f.step = step_;
    f.last = last;
    f.covered_fraction = team_covered_ ? 1.0 : 1.0 - static_cast<double>(world_.union_uncovered_cells()) / world_.grid().cells();
    f.poses = poses_;
    f.tracked.assign(poses_.size(), true);
    if (noisy) {
      std::normal_distribution<double> position_noise(0.0, options_.noise_m);
      std::normal_distribution<double> heading_noise(0.0, options_.noise_rad);
      std::uniform_real_distribution<double> coin(0.0, 1.0);
      for (size_t i = 0; i < f.poses.size(); ++i) {
        if (options_.noise_m > 0.0) f.poses[i].position_m += Vector2d(position_noise(rng_), position_noise(rng_));
        if (options_.noise_rad > 0.0) f.poses[i].heading_rad = wrap_to_two_pi(f.poses[i].heading_rad + heading_noise(rng_));
        if (options_.dropout > 0.0 && coin(rng_) < options_.dropout) f.tracked[i] = false;
      }
    }
    return f;
  }

  void advance(double dt) {
    std::vector<Vector2d> positions;
    for (const Pose& p : poses_) positions.push_back(p.position_m);
    world_.sense(positions, dt);  // the true union coverage, positions at the start of the step
    world_.share({everybody_});  // one view: only the union is used
    for (size_t i = 0; i < poses_.size(); ++i) {
      poses_[i] = unicycle_step(poses_[i], commands_[i].first, commands_[i].second, dt);
    }
  }

  bool finished(double t) const {
    const bool covered = world_.union_uncovered_cells() == 0 || team_covered_;
    return (scenario_.simulation.stop_at_full_coverage && covered) || t >= t_max_s_ - 1e-9;
  }

  int run_lockstep() {
    const double dt = scenario_.simulation.dt_s;
    const auto max_steps = static_cast<std::int64_t>(std::floor(t_max_s_ / dt + 1e-9));
    while (!g_stop) {
      const bool last = step_ >= max_steps || (scenario_.simulation.stop_at_full_coverage && world_.union_uncovered_cells() == 0);
      const copulacov_msgs::mocap_poses_t msg = to_message(frame(static_cast<std::int64_t>(std::llround(static_cast<double>(step_) * dt * 1e6)), last, false));
      lcm_.publish(kMocapChannel, &msg);
      const auto deadline = Clock::now() + std::chrono::duration<double>(options_.answer_timeout_s);
      auto repeat = Clock::now() + std::chrono::milliseconds(500);
      while (!g_stop && std::count(answered_.begin(), answered_.end(), step_) < robots()) {
        if (Clock::now() > repeat) {
          // Robots that start late or lost the frame get it again; those that answered resend their answer.
          lcm_.publish(kMocapChannel, &msg);
          repeat = Clock::now() + std::chrono::milliseconds(500);
        }
        if (Clock::now() > deadline) {
          for (int i = 0; i < robots(); ++i) {
            if (answered_[static_cast<size_t>(i)] != step_) {
              std::fprintf(stderr, "copulacov-mocap-sim: robot %d did not answer frame %lld within %.0f s\n", i,
                           static_cast<long long>(step_), options_.answer_timeout_s);
            }
          }
          return 1;
        }
        lcm_.handleTimeout(50);
      }
      if (last || g_stop) break;
      advance(dt);
      ++step_;
    }
    return 0;
  }

  int run_realtime() {
    const double period = 1.0 / options_.rate_hz;
    const auto start = Clock::now();
    auto next = start;
    bool last = false;
    while (!g_stop && !last) {
      const double t = std::chrono::duration<double>(Clock::now() - start).count();
      last = finished(t);
      const bool paused = options_.pause_at_s >= 0.0 && t >= options_.pause_at_s && t < options_.pause_at_s + options_.pause_for_s;
      if (!paused || last) {
        const copulacov_msgs::mocap_poses_t msg = to_message(frame(wall_utime(), last, true));
        lcm_.publish(kMocapChannel, &msg);
        // The last frame ends every robot's run: repeat it so that a lossy network cannot swallow it.
        for (int repeat = 0; last && repeat < 5; ++repeat) {
          lcm_.handleTimeout(20);
          lcm_.publish(kMocapChannel, &msg);
        }
      }
      next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
      while (!g_stop) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()).count();
        if (left <= 0) break;
        lcm_.handleTimeout(static_cast<int>(left));
      }
      // A robot whose controller went silent stops, as its drive would (real time only).
      for (size_t i = 0; i < commands_.size(); ++i) {
        if (Clock::now() - command_time_[i] > std::chrono::duration<double>(options_.command_timeout_s)) commands_[i] = {0.0, 0.0};
      }
      advance(period);
      ++step_;
    }
    return 0;
  }

  Options options_;
  Scenario scenario_;
  lcm::LCM lcm_;
  Rejections rejections_;
  TeamMaps world_;
  std::vector<std::vector<int>> everybody_;  // the world's robots as one group: one view, the union is what counts
  std::vector<Pose> poses_;
  std::vector<std::pair<double, double>> commands_;
  std::vector<std::int64_t> answered_;
  std::vector<Clock::time_point> command_time_;
  std::int64_t step_ = 0;
  double t_max_s_ = 0.0;
  bool team_covered_ = false;
  std::mt19937 rng_;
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
  app.add_option("--rate-hz", options.rate_hz, "real time: frame rate")->check(CLI::PositiveNumber);
  app.add_option("--noise-m", options.noise_m, "real time: position noise (standard deviation, m)")->check(CLI::NonNegativeNumber);
  app.add_option("--noise-rad", options.noise_rad, "real time: heading noise (standard deviation, rad)")->check(CLI::NonNegativeNumber);
  app.add_option("--dropout", options.dropout, "real time: probability that a robot is untracked in a frame")->check(CLI::Range(0.0, 1.0));
  app.add_option("--seed", options.seed, "seed of the noise and dropout");
  app.add_option("--t-max", options.t_max_s, "time limit in seconds (default: the scenario's)")->check(CLI::PositiveNumber);
  app.add_option("--pause-at-s", options.pause_at_s, "real time: stop broadcasting at this time ...")->check(CLI::NonNegativeNumber);
  app.add_option("--pause-for-s", options.pause_for_s, "... for this long")->check(CLI::NonNegativeNumber);
  app.add_option("--answer-timeout-s", options.answer_timeout_s, "lockstep: give up waiting for a robot after this")->check(CLI::PositiveNumber);
  app.add_option("--command-timeout-s", options.command_timeout_s, "real time: a robot without a command for this long stops")
      ->check(CLI::PositiveNumber);
  app.add_option("--set", options.overrides, "override a scenario value, KEY=VALUE (repeatable)");
  return run_node("copulacov-mocap-sim", app, argc, argv, [&] {
    const copulacov::Scenario scenario = copulacov::load_scenario_file(options.scenario, options.overrides);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    MocapSim sim(options, scenario);
    return sim.run();
  });
}
