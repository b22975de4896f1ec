// copulacov-robot: one robot's controller as its own process (the paper's per-robot processor).
//
// Reads   COPULACOV_MOCAP     mocap_poses_t     every robot's pose (100 Hz from motion capture or the simulator)
//         COPULACOV_MAP       map_sync_t        map digests and cells from robots within communication range
//                                               (on --map-lcm-url when given: bulk map traffic apart from control)
// Writes  COPULACOV_CMD_<id>  velocity_command_t  u1, u2 at the scenario's control rate (1/dt), after the
//                                               safety layer (docs/safety.md), exactly as copulacov run applies them
//         COPULACOV_STATUS_<id> robot_status_t  objective values, goal, bounds, nearest uncovered point
//         COPULACOV_MAP       map_sync_t        every sync period (real time) or relay round (lockstep)
//
// Poses: the robot keeps every robot's last tracked pose (core's PoseEstimates, docs/uncertainty.md) and acts
// on these estimates; while its own is older than --stale-timeout-s (default: the scenario's
// uncertainty.estimate_timeout_s) it commands zero speed. Sensing: in every frame that tracks it, the robot
// credits itself with the frame's interval of (27) at the measured position (the credited model); a frame that
// does not track it credits nothing. Its status reports every such credit since the previous status, so an
// observer (the ROS bridge) rebuilds its layer exactly.
// Real time: a timer at the control rate; the estimate's age is wall-clock time since a frame tracked the robot.
// A late command leaves the previous one on the wheels, up to the drive's command timeout (--command-hold-s,
// default 2 dt, as copulacov-mocap-sim enforces): the safety layer allows for the age and that hold
// (realtime_allowance_m, docs/safety.md), so no command can carry the robot into an avoidance region.
// Lockstep: the robot takes every frame in order and answers each frame that starts a control step (every
// frames-per-step-th), after the map relay rounds of that step; ages are counted in frames.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include <CLI/CLI.hpp>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/robot_agent.hpp"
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
  int robot = 0;
  std::string lcm_url;
  std::string map_lcm_url;
  std::string mode = "realtime";
  double stale_timeout_s = -1.0;  // < 0: the scenario's uncertainty.estimate_timeout_s
  double command_hold_s = -1.0;   // < 0: 2 dt, copulacov-mocap-sim's default command timeout
  double sync_period_s = 0.1;
  double round_timeout_s = 30.0;
  std::vector<std::string> overrides;
  std::string team_file;
  std::string key_file;
  bool insecure = false;
};

class RobotNode {
 public:
  RobotNode(const Options& options, const Scenario& scenario)
      : options_(options),
        scenario_(scenario),
        agent_(scenario, options.robot),
        frames_per_step_(scenario.uncertainty.frames_per_step(scenario.simulation.dt_s)),
        frame_period_s_(scenario.simulation.dt_s / frames_per_step_),
        estimate_timeout_frames_(estimate_timeout_frames(scenario)),
        stale_timeout_s_(options.stale_timeout_s >= 0.0 ? options.stale_timeout_s
                                                        : scenario.uncertainty.estimate_timeout_s),
        command_hold_s_(options.command_hold_s >= 0.0 ? options.command_hold_s : default_command_hold_s(scenario)),
        lcm_(options.lcm_url),
        rejections_("copulacov-robot[" + std::to_string(options.robot) + "]"),
        security_(Security::from_options("copulacov-robot[" + std::to_string(options.robot) + "]", options.team_file,
                                         options.key_file, {options.lcm_url, options.map_lcm_url}, options.insecure)) {
    if (!lcm_.good()) throw InputError("--lcm-url " + options.lcm_url + ": LCM could not start");
    lcm_.subscribe(kMocapChannel, &RobotNode::on_poses, this);
    if (!options.map_lcm_url.empty() && options.map_lcm_url != options.lcm_url) {
      separate_map_lcm_ = std::make_unique<lcm::LCM>(options.map_lcm_url);
      if (!separate_map_lcm_->good())
        throw InputError("--map-lcm-url " + options.map_lcm_url + ": LCM could not start");
    }
    map_lcm().subscribe(kMapChannel, &RobotNode::on_map, this);
  }

  int run() { return options_.mode == "lockstep" ? run_lockstep() : run_realtime(); }

 private:
  int robots() const { return static_cast<int>(scenario_.robots.size()); }
  int self() const { return options_.robot; }
  lcm::LCM& map_lcm() { return separate_map_lcm_ ? *separate_map_lcm_ : lcm_; }
  void handle(int timeout_ms) {
    if (separate_map_lcm_) {
      handle_any({&lcm_, separate_map_lcm_.get()}, timeout_ms);
    } else {
      lcm_.handleTimeout(timeout_ms);
    }
  }

  void on_poses(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    copulacov_msgs::mocap_poses_t msg;
    if (!decode(buffer, channel, msg, rejections_, security_)) return;
    try {
      Frame frame = to_frame(msg, robots());
      if (options_.mode == "lockstep") {
        if (frame.step < next_frame_) {
          // The simulator repeats a frame until everybody answered: our answer was lost or late, send it again.
          if (last_command_ && last_command_->step == frame.step)
            security_.publish(lcm_, command_channel(self()), *last_command_);
          return;
        }
        frames_.emplace(frame.step, std::move(frame));
      } else {
        take(frame);
        if (frame.tracked[static_cast<size_t>(self())]) self_tracked_at_ = Clock::now();
        // The interval since the last frame heard, at this frame's position; a gap longer than the stale timeout
        // (the robot stopped meanwhile) is not credited.
        if (latest_ && frame.utime > latest_->utime) {
          const double interval_s = 1e-6 * static_cast<double>(frame.utime - latest_->utime);
          if (interval_s <= stale_timeout_s_) sense_frame(frame, interval_s);
        }
        latest_ = std::move(frame);
      }
    } catch (const InputError& e) {
      rejections_.reject("malformed mocap_poses_t", e.what());
    }
  }

  void on_map(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    if (security_.from_self(buffer)) return;  // our own message, back from the multicast group
    copulacov_msgs::map_sync_t msg;
    if (!decode(buffer, channel, msg, rejections_, security_)) return;
    if (msg.sender_id == self()) return;
    try {
      MapSync sync = to_map_sync(msg);
      if (sync.sender < 0 || sync.sender >= robots())
        throw InputError("unknown sender id " + std::to_string(sync.sender));
      if (options_.mode == "lockstep") {
        pending_syncs_[{sync.step, sync.round}].push_back(std::move(sync));
        return;
      }
      // Real time: merge only what a robot within range sent (positions from the estimates).
      if (!estimates_) return;
      const SharingView view = agent_.sharing(positions());
      if (std::find(view.neighbours.begin(), view.neighbours.end(), sync.sender) == view.neighbours.end()) return;
      heard_[sync.sender] = Clock::now();
      agent_.merge(sync);
    } catch (const InputError& e) {
      rejections_.reject("malformed map_sync_t", e.what());
    }
  }

  // The frame into the pose estimates.
  void take(const Frame& frame) {
    MocapFrame m{frame.step, frame.poses, std::vector<std::uint8_t>(frame.tracked.begin(), frame.tracked.end())};
    if (estimates_) {
      estimates_->update(m);
    } else {
      estimates_.emplace(m);
    }
  }

  std::vector<Vector2d> positions() const {
    std::vector<Vector2d> p;
    for (const Pose& pose : estimates_->poses()) p.push_back(pose.position_m);
    return p;
  }
  const Pose& own_estimate() const { return estimates_->poses()[static_cast<size_t>(self())]; }

  // A frame that tracks this robot credits it h·S (27) at the measured position; reported in the next status.
  void sense_frame(const Frame& frame, double h) {
    if (!frame.tracked[static_cast<size_t>(self())] || h <= 0.0) return;
    const Vector2d position = frame.poses[static_cast<size_t>(self())].position_m;
    if (sensed_.empty()) sensed_from_version_ = agent_.maps().version(self());
    agent_.sense(position, h);
    sensed_.push_back({position, h});
  }

  void publish_sync(const std::vector<int>& neighbours, std::int64_t step, int round) {
    const copulacov_msgs::map_sync_t msg = to_message(agent_.make_sync(neighbours, step, round), wall_utime());
    map_bytes_sent_ += msg.getEncodedSize();
    security_.publish(map_lcm(), kMapChannel, msg);
    if (step >= 0) {
      // Lockstep: keep this step's round messages to repeat them while waiting (a neighbour may have lost one:
      // UDP multicast drops datagrams when a receive buffer overflows). Merging a repeat changes nothing.
      if (!sent_rounds_.empty() && sent_rounds_.begin()->first.first < step) sent_rounds_.clear();
      sent_rounds_[{step, round}] = msg;
    }
  }

  void repeat_rounds() {
    const auto now = Clock::now();
    if (now < next_repeat_) return;
    next_repeat_ = now + std::chrono::milliseconds(200);
    for (const auto& [key, msg] : sent_rounds_) security_.publish(map_lcm(), kMapChannel, msg);
  }

  void publish_control(const Frame& frame, const ControlOutput& out, bool active) {
    copulacov_msgs::velocity_command_t cmd{};
    cmd.utime = frame.utime;
    cmd.step = frame.step;
    cmd.robot_id = self();
    cmd.u1_mps = active ? out.u1_mps : 0.0;
    cmd.u2_radps = active ? out.u2_radps : 0.0;
    last_command_ = cmd;

    copulacov_msgs::robot_status_t status;
    status.utime = frame.utime;
    status.step = frame.step;
    status.robot_id = self();
    status.active = active ? 1 : 0;
    const Pose& pose = own_estimate();
    status.x_m = pose.position_m.x();
    status.y_m = pose.position_m.y();
    status.theta_rad = pose.heading_rad;
    status.u1_mps = cmd.u1_mps;
    status.u2_radps = cmd.u2_radps;
    status.safety_intervened = active && out.safety_intervened ? 1 : 0;
    for (int j = 0; j < 4; ++j) status.values[j] = out.values[static_cast<size_t>(j)];
    status.goal = out.goal;
    status.copula_value = out.copula_value();
    // Bounds (42) at the current C1, in the paper's objective order, and the goal level (44) they imply.
    const UtilityCopula& copula = agent_.controller().copula();
    const AttributeVector bounds = copula.objective_bounds(status.copula_value);
    for (int j = 0; j < 4; ++j) status.objective_bounds[j] = std::numeric_limits<double>::quiet_NaN();
    const auto& objectives = scenario_.robots[static_cast<size_t>(self())].objectives;
    bool finite = true;
    for (size_t k = 0; k < objectives.size(); ++k) {
      status.objective_bounds[static_cast<int>(objectives[k])] = bounds[static_cast<Eigen::Index>(k)];
      finite = finite && std::isfinite(bounds[static_cast<Eigen::Index>(k)]);
    }
    status.epsilon = finite ? copula.epsilon(bounds) : std::numeric_limits<double>::infinity();
    status.nearest_x_m = out.nearest.point.x();
    status.nearest_y_m = out.nearest.point.y();
    status.coverage_error = out.coverage_error_normalized;
    const CoverageMap& map = agent_.maps().map();
    status.covered_fraction = 1.0 - static_cast<double>(map.uncovered_cells()) / map.grid().cells();
    status.map_bytes_sent = map_bytes_sent_;
    status.rejected_messages = rejections_.total();
    const auto refused = security_.refused();
    std::copy(refused.begin(), refused.end(), status.envelope_refused);
    const std::vector<std::int64_t> versions = agent_.versions();
    status.num_robots = static_cast<int32_t>(versions.size());
    status.layer_versions.assign(versions.begin(), versions.end());
    status.sensed_from_version = sensed_from_version_;
    status.num_sensed = static_cast<int32_t>(sensed_.size());
    status.sensed_x_m.clear();
    status.sensed_y_m.clear();
    status.sensed_dt_s.clear();
    for (const Sensed& c : sensed_) {
      status.sensed_x_m.push_back(c.position.x());
      status.sensed_y_m.push_back(c.position.y());
      status.sensed_dt_s.push_back(c.dt_s);
    }
    sensed_.clear();
    // One signature for both (docs/security.md): they leave at the same instant.
    security_.publish(lcm_, command_channel(self()), cmd, status_channel(self()), status);
  }

  // Lockstep: frame k → relay rounds over the link graph of frame k (k ≥ 1) → control → own sensing at x(k).
  int run_lockstep() {
    std::int64_t& next = next_frame_;
    while (!g_stop) {
      auto it = frames_.find(next);
      if (it == frames_.end()) {
        repeat_rounds();  // neighbours may still wait for our last rounds
        handle(50);
        continue;
      }
      const Frame frame = it->second;
      frames_.erase(frames_.begin(), std::next(it));
      take(frame);
      if (frame.step % frames_per_step_ != 0) {  // a frame between control steps: estimates and sensing only
        sense_frame(frame, frame_period_s_);
        ++next;
        continue;
      }
      if (frame.step > 0) {
        const SharingView view = agent_.sharing(positions());
        for (int round = 1; round <= view.rounds; ++round) {
          publish_sync(view.neighbours, frame.step, round);
          if (!await_round(view.neighbours, frame.step, round)) return 1;
        }
      }
      pending_syncs_.erase(pending_syncs_.begin(), pending_syncs_.lower_bound({frame.step + 1, -1}));
      const bool acting = estimates_->fresh(self(), estimate_timeout_frames_);
      const ControlOutput out = agent_.control(
          estimates_->poses(), uncertainty_allowance_m(scenario_, self(), estimates_->age_frames(self())));
      publish_control(frame, out, acting);
      if (frame.last) return 0;
      sense_frame(frame, frame_period_s_);
      ++next;
    }
    return 0;
  }

  bool await_round(const std::vector<int>& neighbours, std::int64_t step, int round) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(options_.round_timeout_s);
    std::set<int> missing(neighbours.begin(), neighbours.end());
    while (!g_stop) {
      auto& inbox = pending_syncs_[{step, round}];
      for (const MapSync& sync : inbox) {
        if (missing.erase(sync.sender)) {
          try {
            agent_.merge(sync);
          } catch (const InputError& e) {
            rejections_.reject("malformed map_sync_t", e.what());
          }
        }
      }
      inbox.clear();
      if (missing.empty()) return true;
      repeat_rounds();
      if (Clock::now() > deadline) {
        std::fprintf(stderr, "copulacov-robot[%d]: step %lld round %d: no map sync from robot %d within %.0f s\n",
                     self(), static_cast<long long>(step), round, *missing.begin(), options_.round_timeout_s);
        return false;
      }
      handle(50);
    }
    return false;
  }

  int run_realtime() {
    const auto period = std::chrono::duration<double>(scenario_.simulation.dt_s);
    const auto sync_period = std::chrono::duration<double>(options_.sync_period_s);
    auto next_tick = Clock::now();
    auto next_sync = Clock::now();
    while (!g_stop) {
      const auto now = Clock::now();
      if (now >= next_tick) {
        next_tick += std::chrono::duration_cast<Clock::duration>(period);
        if (next_tick < now) next_tick = now;  // fell behind: skip, do not burst
        tick();
      }
      if (now >= next_sync) {
        next_sync = now + std::chrono::duration_cast<Clock::duration>(sync_period);
        sync();
      }
      const auto wake = std::min(next_tick, next_sync);
      const int wait_ms = static_cast<int>(
          std::max<long long>(0, std::chrono::duration_cast<std::chrono::milliseconds>(wake - Clock::now()).count()));
      handle(std::max(1, wait_ms));
    }
    // Leave the robot standing still.
    if (latest_ && estimates_) publish_control(*latest_, ControlOutput{}, false);
    return 0;
  }

  void tick() {
    if (!latest_ || !estimates_) return;
    const bool fresh = Clock::now() - self_tracked_at_ <= std::chrono::duration<double>(stale_timeout_s_);
    if (!fresh) {
      publish_control(*latest_, last_output_, false);  // a stale estimate: stop until motion capture has us again
      return;
    }
    // The safety layer widens its margin by what the robot may travel unseen: the estimate's wall-clock age and
    // the time the drive may keep this command beyond dt (--command-hold-s, the drive's command timeout).
    const double age_s = std::chrono::duration<double>(Clock::now() - self_tracked_at_).count();
    last_output_ = agent_.control(estimates_->poses(), realtime_allowance_m(scenario_, self(), age_s, command_hold_s_));
    publish_control(*latest_, last_output_, true);
    if (latest_->last) g_stop = true;
  }

  void sync() {
    std::vector<int> alive;
    if (estimates_) {
      const auto now = Clock::now();
      for (int m : agent_.sharing(positions()).neighbours) {
        auto it = heard_.find(m);
        if (it != heard_.end() && now - it->second < std::chrono::seconds(2)) alive.push_back(m);
      }
    }
    publish_sync(alive, -1, -1);  // with nobody alive nearby: our digest only, so they can answer
  }

  struct Sensed {
    Vector2d position;
    double dt_s;
  };

  Options options_;
  Scenario scenario_;
  RobotAgent agent_;
  int frames_per_step_;
  double frame_period_s_;                 // lockstep: dt / frames per step
  std::vector<Sensed> sensed_;            // credits since the last status
  std::int64_t sensed_from_version_ = 0;  // own layer's version before the first of them
  std::int64_t estimate_timeout_frames_;
  double stale_timeout_s_;
  double command_hold_s_;  // real time
  lcm::LCM lcm_;
  std::unique_ptr<lcm::LCM> separate_map_lcm_;
  Rejections rejections_;
  Security security_;
  std::map<std::int64_t, Frame> frames_;                                        // lockstep
  std::map<std::pair<std::int64_t, int>, std::vector<MapSync>> pending_syncs_;  // lockstep, by (step, round)
  std::optional<Frame> latest_;                                                 // real time
  std::optional<PoseEstimates> estimates_;
  Clock::time_point self_tracked_at_{};  // real time
  std::map<int, Clock::time_point> heard_;
  ControlOutput last_output_;
  std::int64_t map_bytes_sent_ = 0;
  std::int64_t next_frame_ = 0;  // lockstep: the frame to answer next
  std::optional<copulacov_msgs::velocity_command_t> last_command_;
  std::map<std::pair<std::int64_t, int>, copulacov_msgs::map_sync_t> sent_rounds_;  // lockstep, this step
  Clock::time_point next_repeat_{};
};

}  // namespace
}  // namespace copulacov::nodes

int main(int argc, char** argv) {
  using namespace copulacov::nodes;
  Options options;
  CLI::App app{"copulacov-robot: one robot's multi-objective coverage controller over LCM"};
  app.add_option("--scenario", options.scenario, "scenario TOML file")->required()->check(CLI::ExistingFile);
  app.add_option("--robot", options.robot, "robot index in the scenario (0-based)")->required();
  app.add_option("--lcm-url", options.lcm_url, "LCM provider URL (default: LCM's own, or $LCM_DEFAULT_URL)");
  app.add_option("--map-lcm-url", options.map_lcm_url, "LCM URL for map synchronisation (default: --lcm-url)");
  app.add_option("--mode", options.mode, "realtime (wall-clock rates) or lockstep (answer each simulator frame)")
      ->check(CLI::IsMember({"realtime", "lockstep"}));
  app.add_option("--stale-timeout-s", options.stale_timeout_s,
                 "real time: stop while this robot's pose estimate is older than this (default: the scenario's "
                 "uncertainty.estimate_timeout_s)")
      ->check(finite_positive());
  app.add_option("--command-hold-s", options.command_hold_s,
                 "real time: the longest the drive keeps one command, which the safety layer allows for (default: "
                 "2 dt, the motion-capture simulator's --command-timeout-s)")
      ->check(finite_positive());
  app.add_option("--sync-period-s", options.sync_period_s, "real time: map synchronisation period")
      ->check(finite_positive());
  app.add_option("--round-timeout-s", options.round_timeout_s, "lockstep: give up waiting for a neighbour after this")
      ->check(finite_positive());
  app.add_option("--set", options.overrides, "override a scenario value, KEY=VALUE (repeatable)");
  add_security_options(app, options.team_file, options.key_file, options.insecure);
  return run_node("copulacov-robot", app, argc, argv, [&] {
    const copulacov::Scenario scenario = copulacov::load_scenario_file(options.scenario, options.overrides);
    if (options.robot < 0 || options.robot >= static_cast<int>(scenario.robots.size())) {
      throw copulacov::InputError("--robot " + std::to_string(options.robot) + ": the scenario has robots 0 to " +
                                  std::to_string(scenario.robots.size() - 1));
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    RobotNode node(options, scenario);
    return node.run();
  });
}
