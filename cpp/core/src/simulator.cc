#include "copulacov/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/neighbours.hpp"
#include "copulacov/objectives.hpp"

namespace copulacov {
namespace {

// Least value of ‖d0 + τ·delta‖_P over τ ∈ [0, 1]: the closest approach along one straight Euler segment.
double closest_approach(const Vector2d& d0, const Vector2d& delta, const Matrix2d& P) {
  const double dd = weighted_norm_sq(delta, P);
  double tau = 0.0;
  if (dd > 0.0) tau = std::clamp(-d0.dot(P * delta) / dd, 0.0, 1.0);
  const Vector2d d = d0 + tau * delta;
  return std::sqrt(std::max(0.0, weighted_norm_sq(d, P)));
}

}  // namespace

RunRecorder::RunRecorder(const Scenario& scenario)
    : scenario_(scenario),
      min_robot_distance_m_(std::numeric_limits<double>::infinity()),
      min_obstacle_distance_m_(std::numeric_limits<double>::infinity()) {
  const size_t n = scenario_.robots.size();
  record_.robots = static_cast<int>(n);
  record_.obstacles = static_cast<int>(scenario_.obstacles.size());
  inside_.assign(n * (n + scenario_.obstacles.size()), 0);
  for (const ObstacleConfig& o : scenario_.obstacles) {
    // Gershgorin: every eigenvalue of W's symmetric part is at least min(a − |b|, c − |b|); 0 when that is not
    // positive (no bound, every pair is computed).
    const Matrix2d& w = o.weight_matrix;
    const double b = std::abs(0.5 * (w(0, 1) + w(1, 0)));
    const double least = std::min(w(0, 0) - b, w(1, 1) - b);
    obstacle_norm_bound_.push_back(least > 0.0 && std::isfinite(least) ? std::sqrt(least) * (1.0 - 1e-12) : 0.0);
  }
  for (const RobotConfig& r : scenario_.robots) longest_link_m_ = std::max(longest_link_m_, r.communication_radius_m);
  one_link_radius_ = common_link_radius(scenario_) > 0.0;
}

void RunRecorder::reserve(std::int64_t samples) {
  const auto n = static_cast<std::size_t>(record_.robots);
  const auto k = static_cast<std::size_t>(record_.obstacles);
  const std::size_t pairs = scenario_.simulation.record_pair_distances && n >= 2 ? n * (n - 1) / 2 : 0;
  // Doubles (and bytes) per sample of every array sample() appends to.
  const bool belief = scenario_.uncertainty.active(scenario_.simulation.dt_s);
  const std::size_t doubles =
      1 + n * (3 + 2 + kNumObjectiveKinds + 1 + 2 + 1 + 1 + k) + 2 + pairs + (belief ? 3 * n : 0);
  const std::size_t bytes = 8 * doubles + 2 + n + (belief ? n : 0);
  constexpr std::size_t kLimit = std::size_t{64} << 20;
  const auto s =
      static_cast<std::size_t>(std::clamp<std::int64_t>(samples, 0, static_cast<std::int64_t>(kLimit / bytes)));
  SimulationRecord& rec = record_;
  rec.t.reserve(s);
  rec.poses.reserve(s * n * 3);
  rec.controls.reserve(s * n * 2);
  rec.values.reserve(s * n * kNumObjectiveKinds);
  rec.goal.reserve(s * n);
  rec.nearest_uncovered.reserve(s * n * 2);
  rec.coverage_error.reserve(s * n);
  rec.covered_fraction.reserve(s);
  rec.sensed_covered_fraction.reserve(s);
  if (belief) {
    rec.measured_poses.reserve(s * n * 3);
    rec.acting.reserve(s * n);
  }
  rec.robot_distances.reserve(s * pairs);
  rec.nearest_robot_distance.reserve(s * n);
  rec.obstacle_distances.reserve(s * n * k);
  rec.connected.reserve(s);
  rec.all_within_range.reserve(s);
  rec.safety_intervened.reserve(s * n);
  rec.progress_changed.reserve(s * n);
}

std::vector<std::vector<int>> RunRecorder::links(const std::vector<Vector2d>& positions) const {
  return link_graph(scenario_, positions);
}

void RunRecorder::links(const std::vector<Vector2d>& positions, std::vector<std::vector<int>>& out) {
  link_graph(scenario_, positions, out, graph_);
}

void RunRecorder::check(double t, const std::vector<Pose>& before, const std::vector<Pose>& after) {
  const size_t n = before.size();
  const size_t k_count = scenario_.obstacles.size();
  const size_t stride = n + k_count;
  // The pairs inside at the last check are flagged kUnvisited; a pair this check skips (it is outside, see
  // below) keeps that flag and is cleared at the end, so its next entry is recorded.
  constexpr std::uint8_t kUnvisited = 2;
  for (size_t slot : inside_slots_) inside_[slot] = kUnvisited;
  std::vector<std::size_t>& inside_now = inside_scratch_;
  inside_now.clear();
  auto mark = [&](size_t i, size_t other, bool is_obstacle, double distance, double radius) {
    const size_t slot = i * stride + (is_obstacle ? n + other : other);
    const bool inside = distance <= radius;
    if (inside && inside_[slot] == 0) {
      record_.entries.push_back({t, static_cast<int>(i), static_cast<int>(other), is_obstacle, distance});
    }
    inside_[slot] = inside;
    if (inside) inside_now.push_back(slot);
  };
  // Only pairs that start within (the larger of the least distance so far and every avoidance radius) plus
  // both moves can come closer than either during this step; every other pair is, and stays, outside.
  std::vector<Vector2d>& start = points_;
  start.resize(n);
  double longest_move = 0.0;
  double largest_radius = 0.0;
  for (size_t i = 0; i < n; ++i) {
    start[i] = before[i].position_m;
    longest_move = std::max(longest_move, (after[i].position_m - before[i].position_m).norm());
    largest_radius = std::max(largest_radius, scenario_.robots[i].avoidance_radius_m);
  }
  const double reach = std::max(min_robot_distance_m_, largest_radius) * (1.0 + 1e-9) + 2.0 * longest_move;
  // A small team looks at every pair: the others are outside and stay so, so marking them changes nothing.
  const bool all_pairs = n <= kAllPairsRobots;
  NeighbourIndex& index = graph_.index;
  if (!all_pairs) index.rebuild(start, std::isfinite(reach) ? std::max(reach, 1e-3) : 1.0);
  std::vector<int>& near = graph_.near;
  for (size_t i = 0; i < n; ++i) {
    const Vector2d move_i = after[i].position_m - before[i].position_m;
    if (all_pairs) {
      near.resize(n);
      std::iota(near.begin(), near.end(), 0);
    } else {
      index.within(start[i], reach, near, graph_.seen);
    }
    for (int j_index : near) {
      const auto j = static_cast<size_t>(j_index);
      if (j <= i) continue;
      const Vector2d d0 = before[i].position_m - before[j].position_m;
      const Vector2d delta = move_i - (after[j].position_m - before[j].position_m);
      const double d = closest_approach(d0, delta, Matrix2d::Identity());
      min_robot_distance_m_ = std::min(min_robot_distance_m_, d);
      const double r = std::max(scenario_.robots[i].avoidance_radius_m, scenario_.robots[j].avoidance_radius_m);
      mark(i, j, false, d, r);
    }
    const double move_length = move_i.norm();
    for (size_t k = 0; k < k_count; ++k) {
      const ObstacleConfig& o = scenario_.obstacles[k];
      const Vector2d d0 = before[i].position_m - o.position_m;
      // Over the step ‖x − o‖_W ≥ √λ·(‖d0‖ − ‖move‖), λ ≤ the least eigenvalue of W: a robot farther than that
      // from both the obstacle's radius and the least distance so far stays outside (and is marked so).
      const double lower = obstacle_norm_bound_[k];
      if (lower > 0.0) {
        const double far =
            std::max(min_obstacle_distance_m_, o.avoidance_radius_m) * (1.0 + 1e-9) / lower + move_length;
        if (d0.squaredNorm() > far * far) continue;
      }
      const double d = closest_approach(d0, move_i, o.weight_matrix);
      min_obstacle_distance_m_ = std::min(min_obstacle_distance_m_, d);
      mark(i, k, true, d, o.avoidance_radius_m);
    }
  }
  for (size_t slot : inside_slots_) {
    if (inside_[slot] == kUnvisited) inside_[slot] = 0;
  }
  inside_slots_.swap(inside_now);
}

void RunRecorder::step(double t, const std::vector<Pose>& before, const std::vector<Pose>& after) {
  check(t, before, after);
}

void RunRecorder::sample(double t, const std::vector<Pose>& poses, const std::vector<ControlOutput>& outputs,
                         double covered_fraction, const std::vector<std::vector<int>>* links_now,
                         const Belief* belief) {
  if (!started_) {
    check(t, poses, poses);  // the initial state
    started_ = true;
  }
  SimulationRecord& rec = record_;
  const size_t n = poses.size();
  std::vector<Vector2d>& positions = points_;
  positions.clear();
  for (const Pose& p : poses) positions.push_back(p.position_m);
  rec.t.push_back(t);
  for (size_t i = 0; i < n; ++i) {
    const Pose& p = poses[i];
    const ControlOutput& o = outputs[i];
    // One push_back per value: into reserved storage a store and an increment (a range insert is a call).
    rec.poses.push_back(p.position_m.x());
    rec.poses.push_back(p.position_m.y());
    rec.poses.push_back(p.heading_rad);
    rec.controls.push_back(o.u1_mps);
    rec.controls.push_back(o.u2_radps);
    for (double v : o.values) rec.values.push_back(v);
    for (size_t k = 0; k < o.values.size(); ++k) {
      // SPEC §5.3: once e^{−v} underflows, the objective is silently inactive; count it for the summary.
      // (e^{−700} ≈ 1e−304 is far above the smallest normal double: below 700 no exponential is needed.)
      if (o.values[k] >= 700.0 && std::exp(-o.values[k]) < std::numeric_limits<double>::min()) {
        ++rec.inactive_objective_steps[k];
      }
    }
    rec.goal.push_back(o.goal);
    rec.nearest_uncovered.push_back(o.nearest.point.x());
    rec.nearest_uncovered.push_back(o.nearest.point.y());
    rec.coverage_error.push_back(o.coverage_error_normalized);
    rec.safety_intervened.push_back(o.safety_intervened);
    rec.progress_changed.push_back(o.progress_changed);
  }
  rec.covered_fraction.push_back(covered_fraction);
  rec.sensed_covered_fraction.push_back(belief ? belief->sensed_covered_fraction : covered_fraction);
  if (belief && belief->measured_poses && belief->acting) {
    for (size_t i = 0; i < n; ++i) {
      const Pose& p = (*belief->measured_poses)[i];
      rec.measured_poses.push_back(p.position_m.x());
      rec.measured_poses.push_back(p.position_m.y());
      rec.measured_poses.push_back(p.heading_rad);
      rec.acting.push_back((*belief->acting)[i]);
    }
  }
  if (scenario_.simulation.record_pair_distances) {
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = i + 1; j < n; ++j) rec.robot_distances.push_back((positions[i] - positions[j]).norm());
    }
  }
  for (size_t i = 0; i < n; ++i) {
    for (const ObstacleConfig& o : scenario_.obstacles) {
      rec.obstacle_distances.push_back(std::sqrt(weighted_norm_sq(positions[i] - o.position_m, o.weight_matrix)));
    }
  }
  // Every pair within its R̂_ij (the proximity share) means every robot links to every other.
  if (!links_now) links(positions, own_links_);
  const std::vector<std::vector<int>>& graph = links_now ? *links_now : own_links_;
  nearest_robot_distances(positions, graph);
  size_t linked = 0;
  for (const auto& neighbours : graph) linked += neighbours.size();
  const bool all_within_range = n < 2 || linked == n * (n - 1);
  bool connected = all_within_range;  // every robot linked to every other: one component
  if (!connected) {
    std::vector<std::vector<int>>& components = graph_.components;
    connected_components(graph, components, graph_);
    connected = components.size() <= 1;
  }
  rec.connected.push_back(connected);
  rec.all_within_range.push_back(all_within_range);
  rec.samples += 1;
}

void RunRecorder::nearest_robot_distances(const std::vector<Vector2d>& positions,
                                          const std::vector<std::vector<int>>& links) {
  // Each robot's nearest other robot, among candidates that surely hold it. A small team: every robot. With
  // one R̂ for every robot a linked robot is nearer than any other, so the links (every robot for one without
  // links). Otherwise robots within R̂/4 and then the largest R̂, from an index (a robot found within a radius
  // is nearer than any outside it), every robot for one with none there. The cost grows with nearby pairs,
  // not robots².
  const size_t n = positions.size();
  std::vector<int>& everybody = everybody_;
  everybody.resize(n);
  std::iota(everybody.begin(), everybody.end(), 0);
  const bool small = n <= kAllPairsRobots;
  const bool from_index = !small && !one_link_radius_;
  const double close = 0.25 * longest_link_m_;
  NeighbourIndex& index = graph_.index;
  if (from_index) index.rebuild(positions, std::max(close, 1e-3));
  std::vector<int>& near = graph_.near;
  for (size_t i = 0; i < n; ++i) {
    const std::vector<int>* candidates = &everybody;
    if (from_index) {
      index.within(positions[i], close, near, graph_.seen);
      if (near.size() < 2) index.within(positions[i], longest_link_m_, near, graph_.seen);
      if (near.size() >= 2) candidates = &near;
    } else if (!small && !links[i].empty()) {
      candidates = &links[i];
    }
    double nearest = std::numeric_limits<double>::infinity();
    for (int j : *candidates) {
      if (static_cast<size_t>(j) == i) continue;
      nearest = std::min(nearest, (positions[i] - positions[static_cast<size_t>(j)]).norm());
    }
    record_.nearest_robot_distance.push_back(nearest);
  }
}

SimulationRecord RunRecorder::finish(double coverage_time_s, std::int64_t steps, double simulated_s,
                                     std::vector<GridValues> final_maps, GridValues final_union) {
  SimulationRecord rec = std::move(record_);
  rec.final_maps = std::move(final_maps);
  rec.final_union = std::move(final_union);
  rec.coverage_time_s = coverage_time_s;
  rec.covered_fraction_final = rec.covered_fraction.empty() ? 0.0 : rec.covered_fraction.back();
  auto share = [](const std::vector<std::uint8_t>& flags) {
    return flags.empty()
               ? 0.0
               : static_cast<double>(std::count(flags.begin(), flags.end(), 1)) / static_cast<double>(flags.size());
  };
  rec.proximity_fraction = share(rec.all_within_range);
  rec.connected_fraction = share(rec.connected);
  rec.collisions = static_cast<int>(rec.entries.size());
  // The last sample's commands are never applied.
  const size_t applied = rec.samples > 0 ? static_cast<size_t>(rec.samples - 1) * static_cast<size_t>(rec.robots) : 0;
  rec.safety_interventions = std::count(rec.safety_intervened.begin(),
                                        rec.safety_intervened.begin() + static_cast<std::ptrdiff_t>(applied), 1);
  if (!rec.acting.empty()) {
    rec.stale_estimate_steps =
        std::count(rec.acting.begin(), rec.acting.begin() + static_cast<std::ptrdiff_t>(applied), 0);
  }
  rec.progress_changes =
      std::count(rec.progress_changed.begin(), rec.progress_changed.begin() + static_cast<std::ptrdiff_t>(applied), 1);
  rec.min_robot_distance_m = min_robot_distance_m_;
  rec.min_obstacle_distance_m = min_obstacle_distance_m_;
  rec.simulated_s = simulated_s;
  rec.steps = steps;
  record_ = SimulationRecord{};
  return rec;
}

Simulator::Simulator(const Scenario& scenario)
    : scenario_(scenario),
      safety_(scenario),
      maps_(Indirect<TeamMaps>::make(scenario.domain.grid, robots_domain(scenario).c_star,
                                     credited_sensor_models(scenario))),
      recorder_(scenario) {
  const size_t n = scenario_.robots.size();
  controllers_.reserve(n);
  const DomainConfig domain = robots_domain(scenario_);
  for (const RobotConfig& robot : scenario_.robots) {
    controllers_.emplace_back(robot, domain, scenario_.controller);
    poses_.push_back({robot.position_m, wrap_to_two_pi(robot.heading_rad)});
  }
  if (scenario_.uncertainty.active(scenario_.simulation.dt_s)) {
    testbed_ = std::make_unique<Testbed>(scenario_);
    estimates_ = std::make_unique<PoseEstimates>(testbed_->measure());
    acting_.assign(n, 1);
    tracked_.assign(n, 1);
    estimate_timeout_frames_ = estimate_timeout_frames(scenario_);
  }
  positions_.resize(n);
  for (size_t i = 0; i < n; ++i) positions_[i] = believed_poses()[i].position_m;
  common_link_radius_m_ = common_link_radius(scenario_);
  evaluate_controls(nullptr);
}

Simulator::Simulator(Simulator&&) noexcept = default;
Simulator& Simulator::operator=(Simulator&&) noexcept = default;
Simulator::~Simulator() = default;

GridValues Simulator::map_values(int i) const { return maps_->robot_map(i).values(); }

GridValues Simulator::union_values() const { return maps_->union_values(); }

bool Simulator::fully_covered() const {
  return testbed_ ? testbed_->fully_covered() : maps_->union_uncovered_cells() == 0;
}

double Simulator::covered_fraction() const {
  return testbed_ ? testbed_->covered_fraction() : sensed_covered_fraction();
}

double Simulator::sensed_covered_fraction() const { return maps_->union_covered_fraction(); }

void Simulator::evaluate_controls(const std::vector<std::vector<int>>* links) {
  outputs_.resize(poses_.size());
  disks_.resize(poses_.size());
  make_team_state(scenario_, positions_, team_);
  // The link lists of these positions answer the proximity queries (23) when every robot has one R̂.
  if (links != nullptr && common_link_radius_m_ > 0.0) team_.set_links(links, common_link_radius_m_);
  const std::vector<Pose>& believed = believed_poses();
  for (size_t i = 0; i < poses_.size(); ++i) {
    scenario_.domain.grid.make_disk(positions_[i], scenario_.robots[i].sensing_radius_m, disks_[i]);
    outputs_[i] = controllers_[i].compute(static_cast<int>(i), believed[i], team_, scenario_.obstacles,
                                          maps_->robot_map(static_cast<int>(i)), &disks_[i], workspace_);
    const double allowance = estimates_ ? uncertainty_allowance_m(scenario_, static_cast<int>(i),
                                                                  estimates_->age_frames(static_cast<int>(i)))
                                        : 0.0;
    safety_.apply(static_cast<int>(i), believed[i], positions_, &outputs_[i], &team_.index(), allowance, &workspace_);
  }
  if (estimates_) {
    // A robot whose own estimate is stale stops (docs/uncertainty.md), as a robot node does.
    for (size_t i = 0; i < poses_.size(); ++i) {
      acting_[i] = estimates_->fresh(static_cast<int>(i), estimate_timeout_frames_);
      if (!acting_[i]) {
        outputs_[i].u1_mps = 0.0;
        outputs_[i].u2_radps = 0.0;
        outputs_[i].safety_intervened = false;
        outputs_[i].progress_changed = false;
      }
    }
  }
}

void Simulator::step_testbed() {
  // [R8] with the testbed in between: controls (evaluated at the estimates of frame k·m) are handed to the
  // drives; the world runs m frames, truly sensing and moving, and motion capture measures each. In every
  // frame that tracks it, a robot credits itself h·S at the pose measured in that frame (the credited model,
  // docs/uncertainty.md); an untracked robot holds its estimate and credits nothing. Maps are shared over the
  // links of the estimates at the end of the step.
  const double h = testbed_->frame_period_s();
  for (size_t i = 0; i < poses_.size(); ++i) {
    testbed_->command(static_cast<int>(i), outputs_[i].u1_mps, outputs_[i].u2_radps);
  }
  for (int f = 0; f < testbed_->frames_per_step(); ++f) {
    for (size_t i = 0; i < poses_.size(); ++i) {
      tracked_[i] = estimates_->age_frames(static_cast<int>(i)) == 0 ? 1 : 0;
      positions_[i] = estimates_->poses()[i].position_m;
    }
    maps_->sense(positions_, h, nullptr, &tracked_);  // applied by the next sense() or share()
    before_ = testbed_->true_poses();
    testbed_->advance();
    recorder_.step(time_s() + f * h, before_, testbed_->true_poses());
    estimates_->update(testbed_->measure());
  }
  ++steps_;
  poses_ = testbed_->true_poses();
  for (size_t i = 0; i < poses_.size(); ++i) positions_[i] = estimates_->poses()[i].position_m;
  recorder_.links(positions_, links_);
  sharing_groups(links_, scenario_.simulation.map_sharing, groups_, graph_);
  maps_->share(groups_);
  if (coverage_time_s_ < 0.0 && fully_covered()) coverage_time_s_ = time_s();
  evaluate_controls(&links_);
}

void Simulator::sample() {
  if (!testbed_) {
    recorder_.sample(time_s(), poses_, outputs_, covered_fraction(), &links_);
    return;
  }
  // The metrics of the true poses (their own links); the robots' beliefs beside them.
  const RunRecorder::Belief belief{&estimates_->poses(), &acting_, sensed_covered_fraction()};
  recorder_.sample(time_s(), poses_, outputs_, covered_fraction(), nullptr, &belief);
}

void Simulator::step() {
  if (testbed_) {
    step_testbed();
    return;
  }
  const double dt = scenario_.simulation.dt_s;
  // [R8]: controls (already evaluated at t), coverage with positions at t, motion, sharing at t + dt.
  maps_->sense(positions_, dt, &disks_);
  before_ = poses_;
  for (size_t i = 0; i < poses_.size(); ++i) {
    poses_[i] = unicycle_step(poses_[i], outputs_[i].u1_mps, outputs_[i].u2_radps, dt, workspace_.headings);
    positions_[i] = poses_[i].position_m;
  }
  recorder_.step(time_s(), before_, poses_);
  ++steps_;
  recorder_.links(positions_, links_);
  sharing_groups(links_, scenario_.simulation.map_sharing, groups_, graph_);
  maps_->share(groups_);  // applies the sensing
  if (coverage_time_s_ < 0.0 && fully_covered()) coverage_time_s_ = time_s();
  evaluate_controls(&links_);
}

SimulationRecord Simulator::run(double t_max_s) {
  const double dt = scenario_.simulation.dt_s;
  if (!(t_max_s >= 0.0) || t_max_s / dt > kMaxSimulationSteps) {
    throw InputError("t_max = " + std::to_string(t_max_s) + " s is more than " +
                     std::to_string(static_cast<long long>(kMaxSimulationSteps)) +
                     " steps of dt = " + std::to_string(dt) + " s");
  }
  const auto max_steps = static_cast<std::int64_t>(std::floor(t_max_s / dt + 1e-9));
  recorder_.reserve(std::max<std::int64_t>(0, max_steps - steps_) + 1);
  links_ = recorder_.links(positions_);
  sample();
  while (steps_ < max_steps && !(scenario_.simulation.stop_at_full_coverage && fully_covered())) {
    step();
    sample();
  }
  std::vector<GridValues> final_maps;
  if (scenario_.simulation.record_robot_maps) {
    for (size_t i = 0; i < poses_.size(); ++i) final_maps.push_back(map_values(static_cast<int>(i)));
  }
  return recorder_.finish(coverage_time_s_, steps_, time_s(), std::move(final_maps),
                          testbed_ ? testbed_->truth().union_values() : union_values());
}

SimulationRecord simulate(const Scenario& scenario, double t_max_s) { return Simulator(scenario).run(t_max_s); }

SimulationRecord evaluate_run(const Scenario& scenario, const std::vector<std::vector<Pose>>& poses,
                              const std::vector<std::vector<ControlOutput>>& outputs) {
  if (poses.empty() || poses.size() != outputs.size()) {
    throw InputError("evaluate_run: need one set of controller outputs per sample and at least one sample");
  }
  const size_t n = scenario.robots.size();
  for (size_t s = 0; s < poses.size(); ++s) {
    if (poses[s].size() != n || outputs[s].size() != n) {
      throw InputError("evaluate_run: sample " + std::to_string(s) + " does not have " + std::to_string(n) + " robots");
    }
  }
  const double dt = scenario.simulation.dt_s;
  RunRecorder recorder(scenario);
  TeamMaps world(scenario.domain.grid, scenario.domain.c_star, sensor_models(scenario));  // the union only
  std::vector<std::vector<int>> everybody(1);
  for (size_t i = 0; i < n; ++i) everybody[0].push_back(static_cast<int>(i));
  double coverage_time = -1.0;
  const auto steps = static_cast<std::int64_t>(poses.size()) - 1;
  for (std::int64_t s = 0; s <= steps; ++s) {
    const double t = static_cast<double>(s) * dt;
    recorder.sample(t, poses[static_cast<size_t>(s)], outputs[static_cast<size_t>(s)], world.union_covered_fraction());
    if (s == steps) break;
    std::vector<Vector2d> positions;
    for (const Pose& p : poses[static_cast<size_t>(s)]) positions.push_back(p.position_m);
    world.sense(positions, dt);
    world.share({everybody});  // one view: only the union is used
    recorder.step(t, poses[static_cast<size_t>(s)], poses[static_cast<size_t>(s + 1)]);
    if (coverage_time < 0.0 && world.union_uncovered_cells() == 0) coverage_time = static_cast<double>(s + 1) * dt;
  }
  return recorder.finish(coverage_time, steps, static_cast<double>(steps) * dt, {}, world.union_values());
}

SimulationRecord evaluate_run(const Scenario& scenario, const RunSamples& samples) {
  const double dt = scenario.simulation.dt_s;
  if (!scenario.uncertainty.active(dt)) return evaluate_run(scenario, samples.true_poses, samples.outputs);
  const size_t n = scenario.robots.size();
  const int m = Testbed(scenario).frames_per_step();  // checks dt against the frame rate
  const size_t count = samples.outputs.size();
  if (count == 0 || samples.true_poses.size() != (count - 1) * static_cast<size_t>(m) + 1 ||
      samples.measured_poses.size() != count || samples.acting.size() != count) {
    throw InputError("evaluate_run: need (S - 1)·" + std::to_string(m) + " + 1 true frames and S outputs, " +
                     "estimates and acting flags, S >= 1");
  }
  auto check_robots = [&](size_t size, const char* what, size_t k) {
    if (size != n) {
      throw InputError(std::string("evaluate_run: ") + what + " " + std::to_string(k) + " does not have " +
                       std::to_string(n) + " robots");
    }
  };
  for (size_t f = 0; f < samples.true_poses.size(); ++f) check_robots(samples.true_poses[f].size(), "frame", f);
  for (size_t s = 0; s < count; ++s) {
    check_robots(samples.outputs[s].size(), "sample", s);
    check_robots(samples.measured_poses[s].size(), "sample", s);
    check_robots(samples.acting[s].size(), "sample", s);
  }
  const double h = dt / m;
  RunRecorder recorder(scenario);
  std::vector<std::vector<int>> everybody(1);
  for (size_t i = 0; i < n; ++i) everybody[0].push_back(static_cast<int>(i));
  TeamMaps truth(scenario.domain.grid, scenario.domain.c_star, sensor_models(scenario));
  TeamMaps sensed(scenario.domain.grid, robots_domain(scenario).c_star,
                  credited_sensor_models(scenario));  // the union only
  auto positions_of = [](const std::vector<Pose>& poses) {
    std::vector<Vector2d> p;
    p.reserve(poses.size());
    for (const Pose& pose : poses) p.push_back(pose.position_m);
    return p;
  };
  double coverage_time = -1.0;
  const auto steps = static_cast<std::int64_t>(count) - 1;
  for (std::int64_t s = 0; s <= steps; ++s) {
    const auto k = static_cast<size_t>(s);
    const double t = static_cast<double>(s) * dt;
    const RunRecorder::Belief belief{&samples.measured_poses[k], &samples.acting[k], sensed.union_covered_fraction()};
    recorder.sample(t, samples.true_poses[k * static_cast<size_t>(m)], samples.outputs[k],
                    truth.union_covered_fraction(), nullptr, &belief);
    if (s == steps) break;
    for (int f = 0; f < m; ++f) {
      const size_t frame = k * static_cast<size_t>(m) + static_cast<size_t>(f);
      // The robots' credit: motion capture's frame of these true poses (a pure function of the seed), each
      // tracked robot at its measured position (the simulator's rule).
      const MocapFrame measured =
          measure_poses(scenario.uncertainty, static_cast<std::int64_t>(frame), samples.true_poses[frame]);
      sensed.sense(positions_of(measured.poses), h, nullptr, &measured.tracked);
      sensed.share(everybody);
      truth.sense(positions_of(samples.true_poses[frame]), h);
      truth.share(everybody);
      recorder.step(t + f * h, samples.true_poses[frame], samples.true_poses[frame + 1]);
    }
    if (coverage_time < 0.0 && truth.union_uncovered_cells() == 0) coverage_time = static_cast<double>(s + 1) * dt;
  }
  return recorder.finish(coverage_time, steps, static_cast<double>(steps) * dt, {}, truth.union_values());
}

}  // namespace copulacov
