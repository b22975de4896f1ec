#include "copulacov/scenario_loader.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <toml++/toml.h>
#include <Eigen/Eigenvalues>

#include "copulacov/controller.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/objectives.hpp"
#include "copulacov/option_names.hpp"
#include "copulacov/simulator.hpp"
#include "copulacov/uncertainty.hpp"
#include "table_reader.hpp"

namespace copulacov {
namespace {

using namespace table_reading;  // the reader of tables, whose one user this file is

const toml::table* subtable(const Context& ctx, const toml::table& root, const std::string& key) {
  const toml::node* node = root.get(key);
  if (!node) return nullptr;
  if (!node->is_table()) ctx.fail(key, node, "expected a table [" + key + "]");
  return node->as_table();
}

DomainConfig read_domain(const Context& ctx, const toml::table& root) {
  TableReader r(ctx, subtable(ctx, root, "domain"), "domain");
  DomainConfig d;
  d.min_m = r.vector2("min_m", kCoordinate, kRequired, "lower-left corner, also grid point (0, 0)");
  d.max_m = r.vector2("max_m", kCoordinate, kRequired, "upper-right corner, above and right of min_m");
  if (!(d.max_m.x() > d.min_m.x() && d.max_m.y() > d.min_m.y())) {
    ctx.fail("domain.max_m", r.node_of("max_m"), "must be above and right of domain.min_m");
  }
  const Vector2d size = d.max_m - d.min_m;
  const auto points = r.optional_integers("grid_points", 2, 2, "give spacing_m",
                                          "grid points per side [nx, ny], giving square cells; or spacing_m");
  const auto spacing = r.optional_number("spacing_m", kPositive, "give grid_points",
                                         "grid spacing h, which divides the domain's size; or grid_points");
  if (points.has_value() == spacing.has_value()) {
    ctx.fail("domain", nullptr, "give exactly one of grid_points = [nx, ny] and spacing_m");
  }
  long long nx = 0;
  long long ny = 0;
  double h = 0.0;
  if (points) {
    nx = (*points)[0];
    ny = (*points)[1];
    h = size.x() / static_cast<double>(nx - 1);
    const double hy = size.y() / static_cast<double>(ny - 1);
    if (std::abs(h - hy) > 1e-9 * h) {
      ctx.fail("domain.grid_points", r.node_of("grid_points"),
               "gives spacing " + render_number(h) + " m in x but " + render_number(hy) +
                   " m in y; the grid needs square cells");
    }
  } else {
    h = *spacing;
    const double fx = size.x() / h;
    const double fy = size.y() / h;
    if (std::abs(fx - std::round(fx)) > 1e-6 || std::abs(fy - std::round(fy)) > 1e-6) {
      ctx.fail("domain.spacing_m", r.node_of("spacing_m"), "does not divide the domain size evenly");
    }
    nx = std::llround(fx) + 1;
    ny = std::llround(fy) + 1;
    if (nx < 2 || ny < 2)
      ctx.fail("domain.spacing_m", r.node_of("spacing_m"), "leaves fewer than 2 grid points per side");
  }
  if (static_cast<double>(nx) * static_cast<double>(ny) > 2.0e9) {
    ctx.fail(points ? "domain.grid_points" : "domain.spacing_m", r.node_of(points ? "grid_points" : "spacing_m"),
             "gives " + render_number(static_cast<double>(nx) * static_cast<double>(ny)) +
                 " grid points; at most 2e9 are supported");
  }
  d.grid.origin = d.min_m;
  d.grid.spacing = h;
  d.grid.nx = static_cast<int>(nx);
  d.grid.ny = static_cast<int>(ny);
  d.c_star = r.number("c_star", kPositive, d.c_star, "satisfactory coverage level C* (29)");
  d.d_max_m = r.number("d_max_m", kPositive, {size.norm(), "the domain's diagonal"},
                       "search radius of Algorithm 1 and scale of (37)");
  d.centroid_m = r.vector2("centroid_m", kAny, {Vector2d(0.5 * (d.min_m + d.max_m)), "the domain's centre"},
                           "target of Algorithm 1 when no uncovered point lies within d_max_m");
  r.finish();
  return d;
}

// A relative ROS 1 graph resource name: base names [A-Za-z][A-Za-z0-9_]* joined by '/'.
bool is_ros_graph_name(const std::string& name) {
  bool at_start = true;
  for (const char c : name) {
    if (c == '/') {
      if (at_start) return false;  // empty segment, or a leading '/'
      at_start = true;
    } else if (std::isalpha(static_cast<unsigned char>(c))) {
      at_start = false;
    } else if (std::isdigit(static_cast<unsigned char>(c)) || c == '_') {
      if (at_start) return false;
    } else {
      return false;
    }
  }
  return !at_start;
}

std::string join_indices(const std::string& array, size_t i) { return array + "[" + std::to_string(i) + "]"; }

RobotConfig read_robot(const Context& ctx, const toml::table* table, const std::string& path,
                       const toml::table* defaults, size_t index) {
  TableReader r(ctx, table, path, defaults, "robot_defaults");
  RobotConfig robot;
  robot.name = r.string("name", {"robot" + std::to_string(index + 1), "robot1, robot2, ... in the order of [[robots]]"},
                        "the robot's name in records and plots; unique");
  robot.ros_name =
      r.string("ros_name", {"robot" + std::to_string(index), "robot0, robot1, ... (the LCM channels' robot id)"},
               "ROS 1 graph name: the robot's topics are /<ros_name>/pose and /<ros_name>/cmd_vel; unique");
  if (!is_ros_graph_name(robot.ros_name)) {
    const auto [node, p] = r.locate("ros_name");
    ctx.fail(p, node,
             "not a ROS graph name: letters, digits and '_', starting with a letter, optionally in namespaces "
             "separated by '/' (e.g. \"tb3_0\" or \"lab/tb3_0\")");
  }
  robot.position_m = r.vector2("position_m", kAny, kRequired,
                               "start position; not inside another robot's or an obstacle's avoidance region");
  robot.heading_rad = r.number("heading_rad", kAny, kRequired, "start heading θ");
  robot.objectives = r.choice_list<Objective>("objectives", "objective", robot.objectives,
                                              "the objectives used, each once, in the order of indifference");
  robot.indifference = r.number_list(
      "indifference", Bounds{0.0, 1.0, false, true}, Required{"one indifference probability per objective"},
      "indifference probabilities U_j of (16), one per objective; the copula must exist for them");
  if (robot.indifference.size() != robot.objectives.size()) {
    const auto [u_node, u_path] = r.locate("indifference");
    ctx.fail(u_path, u_node,
             "has " + std::to_string(robot.indifference.size()) + " entries for " +
                 std::to_string(robot.objectives.size()) + " objectives");
  }
  robot.copula_family = r.choice("copula", generator_families(), robot.copula_family, "the copula's family (15)");
  robot.copula_parameter =
      r.number("delta", kAny, robot.copula_parameter, "the copula's parameter: Frank's δ of (15), or the family's");
  robot.speed_gain_mps = r.number("speed_gain_mps", kRate, robot.speed_gain_mps, "gain k of (47)");
  robot.turn_gain_radps = r.number("turn_gain_radps", kRate, robot.turn_gain_radps, "gain k_θ of (48)");
  robot.sensing_radius_m = r.number("sensing_radius_m", kLength, robot.sensing_radius_m, "sensing radius R̃_i of (27)");
  robot.sensing_peak = r.number("sensing_peak", kPositive, robot.sensing_peak, "sensing peak M_i of (27)");
  robot.avoidance_radius_m =
      r.number("avoidance_radius_m", kLength, kRequired, "avoidance radius r of (18) for robot-robot pairs");
  robot.detection_radius_m = r.number("detection_radius_m", kLength, kRequired,
                                      "detection radius R of (18) for robot-robot pairs; above avoidance_radius_m");
  if (!(robot.detection_radius_m > robot.avoidance_radius_m)) {
    const auto [node, p] = r.locate("detection_radius_m");
    ctx.fail(p, node, "must be greater than avoidance_radius_m = " + render_number(robot.avoidance_radius_m));
  }
  robot.communication_radius_m =
      r.number("communication_radius_m", kLength, kRequired,
               "R̂_i: range of proximity (23) and of map exchange; a pair links within the smaller of its two");
  robot.weight_matrix = r.weight_matrix("weight_matrix", robot.weight_matrix,
                                        "P of the P-weighted norm for robot-robot pairs, [[a, b], [b, c]]");
  r.finish();
  // The copula must exist for these indifference probabilities (16) and this parameter.
  try {
    UtilityCopula(
        Eigen::Map<const Eigen::VectorXd>(robot.indifference.data(),
                                          static_cast<Eigen::Index>(robot.indifference.size())),
        make_generator(robot.copula_family, robot.copula_parameter, static_cast<int>(robot.objectives.size())));
  } catch (const InputError& e) {
    const bool about_parameter = std::string(e.what()).find("parameter") != std::string::npos;
    const auto [node, p] = r.locate(about_parameter ? "delta" : "indifference");
    ctx.fail(p, node, e.what());
  }
  return robot;
}

ObstacleConfig read_obstacle(const Context& ctx, const toml::table* table, const std::string& path,
                             const toml::table* defaults) {
  TableReader r(ctx, table, path, defaults, "obstacle_defaults");
  ObstacleConfig o;
  o.position_m = r.vector2("position_m", kAny, kRequired, "the obstacle's position x_k");
  o.avoidance_radius_m = r.number("avoidance_radius_m", kLength, kRequired,
                                  "avoidance radius r of (18), P-weighted; no robot starts within it");
  o.detection_radius_m = r.number("detection_radius_m", kLength, kRequired,
                                  "detection radius R of (18), P-weighted; above avoidance_radius_m");
  if (!(o.detection_radius_m > o.avoidance_radius_m)) {
    const auto [node, p] = r.locate("detection_radius_m");
    ctx.fail(p, node, "must be greater than avoidance_radius_m = " + render_number(o.avoidance_radius_m));
  }
  o.weight_matrix =
      r.weight_matrix("weight_matrix", o.weight_matrix, "P of the obstacle's P-weighted norm, [[a, b], [b, c]]");
  r.finish();
  return o;
}

// The tables of an array of tables, checked.
std::vector<const toml::table*> table_array(const Context& ctx, const toml::table& root, const std::string& key) {
  std::vector<const toml::table*> out;
  const toml::node* node = root.get(key);
  if (!node) return out;
  const toml::array* arr = node->as_array();
  if (!arr) ctx.fail(key, node, "expected an array of tables [[" + key + "]]");
  for (size_t i = 0; i < arr->size(); ++i) {
    const toml::table* t = arr->get(i)->as_table();
    if (!t) ctx.fail(join_indices(key, i), arr->get(i), "expected a table");
    out.push_back(t);
  }
  return out;
}

// [uncertainty] (docs/uncertainty.md): everything off unless set.
UncertaintyConfig read_uncertainty(const Context& ctx, const toml::table& root, double dt_s) {
  TableReader r(ctx, subtable(ctx, root, "uncertainty"), "uncertainty");
  UncertaintyConfig u;
  // A profile fills every key first; the keys given override it, then noise_scale scales its spreads.
  std::vector<std::string> names;
  for (const UncertaintyProfile& p : uncertainty_profiles()) names.push_back(p.name);
  const std::string profile = r.choice("profile", names, {"", "none: every key starts from its default here"},
                                       "a testbed's values, which every key starts from; the keys given override it");
  for (const UncertaintyProfile& p : uncertainty_profiles()) {
    if (p.name == profile) u = p.config;
  }
  u.seed = static_cast<std::uint64_t>(
      r.integer("seed", 0, std::numeric_limits<std::int64_t>::max(), static_cast<std::int64_t>(u.seed), nullptr,
                "seed of every random draw (counter-based: a run depends on it alone)"));
  // Beyond these a model stops meaning anything (a 10 m noise on a lab, a drive limit of 1e300).
  const Bounds spread{0.0, 10.0, false, false};
  const Bounds limit{0.0, 1e6, true, false};
  u.mocap_rate_hz = r.number("mocap_rate_hz", Bounds{0.0, 1e6, false, false}, u.mocap_rate_hz,
                             "motion-capture frames per second; 0: one per control step. dt_s must be a whole "
                             "number of frame periods");
  if (u.mocap_rate_hz > 0.0) {
    const double ratio = dt_s * u.mocap_rate_hz;
    if (std::round(ratio) < 1.0 || std::abs(ratio - std::round(ratio)) > 1e-9 * std::round(ratio)) {
      ctx.fail("uncertainty.mocap_rate_hz", r.node_of("mocap_rate_hz"),
               "simulation.dt_s = " + render_number(dt_s) + " s must be a whole number of frame periods (" +
                   render_number(ratio) + " frames per step); 0 means one frame per control step");
    }
  }
  u.position_noise_m =
      r.number("position_noise_m", spread, u.position_noise_m, "standard deviation of each measured coordinate");
  u.heading_noise_rad =
      r.number("heading_noise_rad", spread, u.heading_noise_rad, "standard deviation of the measured heading");
  u.dropout_probability = r.number("dropout_probability", Bounds{0.0, 1.0, false, true}, u.dropout_probability,
                                   "per robot and frame (from frame 1 on): the robot is not tracked");
  u.estimate_timeout_s = r.number("estimate_timeout_s", Bounds{0.0, 1e6, false, false}, u.estimate_timeout_s,
                                  "a robot acts on its last tracked pose this long at most, then stops until tracked");
  u.latency_frames = static_cast<int>(r.integer("latency_frames", 0, 100000, u.latency_frames, "frames",
                                                "a command reaches the wheels this many frames after its pose"));
  u.speed_scale_noise =
      r.number("speed_scale_noise", spread, u.speed_scale_noise, "relative standard deviation of u1 (slip), per frame");
  u.speed_noise_mps =
      r.number("speed_noise_mps", spread, u.speed_noise_mps, "additive standard deviation of u1, per frame");
  u.turn_scale_noise =
      r.number("turn_scale_noise", spread, u.turn_scale_noise, "relative standard deviation of u2, per frame");
  u.turn_noise_radps =
      r.number("turn_noise_radps", spread, u.turn_noise_radps, "additive standard deviation of u2, per frame");
  if (auto v = r.optional_number("speed_limit_mps", limit, "no limit", "the largest |u1| the drive applies")) {
    u.speed_limit_mps = *v;
  }
  if (auto v = r.optional_number("turn_limit_radps", limit, "no limit", "the largest |u2| the drive applies")) {
    u.turn_limit_radps = *v;
  }
  u.coverage_margin = r.number("coverage_margin", Bounds{0.0, 1.0, false, true}, u.coverage_margin,
                               "robots cover to (1 + coverage_margin)·C* in their own maps; in no profile, not "
                               "scaled by noise_scale");
  u.sensing_credit = r.choice<SensingCredit>(
      "sensing_credit", u.sensing_credit,
      "what a tracked robot credits itself with: bounded, (27) shrunk by the measurement's 3σ radius (never more "
      "than it sensed); measured, (27) at the measured position");
  const double noise_scale = r.number("noise_scale", Bounds{0.0, 100.0, false, false}, 1.0,
                                      "multiplies every standard deviation and the dropout probability, after "
                                      "the profile and the keys given");
  r.finish();
  return scale_noise(u, noise_scale);
}

Scenario read_scenario(const Context& ctx, const toml::table& root) {
  Scenario s;
  s.source = ctx.source;
  TableReader top(ctx, &root, "");
  s.name =
      top.string("name", s.name,
                 "names the output folder results/<name>: no '/' or '\\', not '.' or '..', at most 200 characters");
  // The name names the output folder (results/<name>): one plain path component, never a path.
  if (s.name == "." || s.name == ".." || s.name.size() > 200 ||
      s.name.find_first_of(std::string("/\\\0", 3)) != std::string::npos) {
    ctx.fail("name", top.node_of("name"),
             "'" + s.name +
                 "' is not a plain name for an output folder (no '/', '\\', '.' or '..', at most 200 characters)");
  }
  s.description = top.string("description", s.description, "what the scenario is, in words");
  // Sub-tables are read by their own readers; the top-level reader only needs to know their names.
  top.table("domain", false, true, "the coverage domain D and its grid: (27)–(29), Algorithm 1");
  top.table("simulation", false, false, "the in-process simulation (copulacov run)");
  top.table("controller", false, false, "options of every robot's controller");
  top.table("safety", false, false,
            "the safety layer (docs/safety.md): no robot enters an avoidance region during a step");
  top.table("uncertainty", false, false,
            "the testbed's uncertainty (docs/uncertainty.md): motion capture and actuation; all off by default");
  top.table("robot_defaults", false, false, "any key of [[robots]], for every robot that does not give it");
  top.table("robots", true, true, "one entry per robot, at least one");
  top.table("obstacle_defaults", false, false, "any key of [[obstacles]], for every obstacle that does not give it");
  top.table("obstacles", true, false, "one entry per point obstacle");
  top.finish();

  s.domain = read_domain(ctx, root);

  {
    TableReader r(ctx, subtable(ctx, root, "simulation"), "simulation");
    s.simulation.dt_s =
        r.number("dt_s", Bounds{1e-6, 10.0, false, false}, s.simulation.dt_s, "Euler step and control period");
    s.simulation.t_max_s = r.number("t_max_s", kPositive, s.simulation.t_max_s, "time limit (the paper's: 500 s)");
    if (s.simulation.t_max_s / s.simulation.dt_s > kMaxSimulationSteps) {
      ctx.fail("simulation.t_max_s", r.node_of("t_max_s"),
               "is " + render_number(s.simulation.t_max_s / s.simulation.dt_s) + " steps of dt_s = " +
                   render_number(s.simulation.dt_s) + " s; at most " + render_number(kMaxSimulationSteps) + " steps");
    }
    s.simulation.stop_at_full_coverage = r.boolean("stop_at_full_coverage", s.simulation.stop_at_full_coverage,
                                                   "end the run once every grid point is covered to C*");
    s.simulation.map_sharing = r.choice<MapSharing>(
        "map_sharing", s.simulation.map_sharing,
        "which robots merge maps: component, each connected component of the link graph; global, everybody while "
        "the whole graph is connected; all, everybody always; none, nobody");
    s.simulation.record_robot_maps =
        r.boolean("record_robot_maps", s.simulation.record_robot_maps,
                  "keep every robot's final map Q_i in run.npz (robots × grid doubles: off for large teams)");
    s.simulation.record_pair_distances =
        r.boolean("record_pair_distances", s.simulation.record_pair_distances,
                  "keep every robot pair's distance at every sample (robots²/2 doubles a sample: off for large teams)");
    s.simulation.memory_limit_gib =
        r.optional_number("memory_limit_gib", kPositive, "no limit",
                          "refuse the scenario if its coverage maps may need more GiB (every robot its own view)");
    r.finish();
  }
  {
    TableReader r(ctx, subtable(ctx, root, "controller"), "controller");
    ControllerOptions& c = s.controller;
    c.heading_error = r.choice<HeadingError>(
        "heading_error", c.heading_error,
        "heading error E of (48): wrap, θ − φ wrapped to (−π, π]; half_turn, turning to the nearer of φ and φ + π; "
        "literal, θ − φ unwrapped");
    c.coverage_scaling = r.choice<CoverageScaling>(
        "coverage_scaling", c.coverage_scaling, "the coverage objective v_i3: normalized, e_i(t)/e_i(0); raw, e_i(t)");
    c.nearest_uncovered = r.choice<NearestUncoveredMethod>(
        "nearest_uncovered", c.nearest_uncovered,
        "the nearest uncovered point: diamond, by Algorithm 1's L1 rings; euclidean, the exact Euclidean nearest "
        "within d_max_m");
    c.proximity_sum = r.choice<ProximitySum>(
        "proximity_sum", c.proximity_sum,
        "the sum (23) over the other robots: direct, as printed; moments, team moments minus the robots within R̂ "
        "(equal up to rounding); auto, moments for large teams");
    // The control law (docs/progress.md): the progress extension unless a scenario asks for the paper's.
    c.progress = r.choice<Progress>("progress", c.progress,
                                    "the control law: paper, (45)–(49) as printed; reach, the progress extension that "
                                    "keeps coverage progressing (docs/progress.md)");
    c.progress_reach_fraction =
        r.number("progress_reach_fraction", Bounds{0.0, 1.0, false, true}, c.progress_reach_fraction,
                 "reach: (37) pulls until the target lies within this fraction of R̃_i (the paper: 1)");
    c.progress_min_cosine = r.number("progress_min_cosine", Bounds{0.0, 1.0, true, false}, c.progress_min_cosine,
                                     "reach: the least cosine of the descent direction with the way to the next "
                                     "waypoint while the target is out of reach");
    c.progress_clearance_m = r.number("progress_clearance_m", kPositive, c.progress_clearance_m,
                                      "reach: clearance beyond the obstacles' avoidance radii (P-weighted) that the "
                                      "path to the target keeps");
    r.finish();
  }

  {
    // The safety layer (docs/safety.md); off reproduces the paper's raw discrete-time dynamics.
    TableReader r(ctx, subtable(ctx, root, "safety"), "safety");
    s.safety.enabled = r.boolean("enabled", s.safety.enabled, "on; false: the paper's raw discrete-time dynamics");
    s.safety.margin_m = r.number("margin_m", kPositive, s.safety.margin_m,
                                 "clearance kept beyond every avoidance radius (a robot pair keeps 2·margin_m)");
    r.finish();
  }

  s.uncertainty = read_uncertainty(ctx, root, s.simulation.dt_s);

  const toml::table* robot_defaults = subtable(ctx, root, "robot_defaults");
  const auto robot_tables = table_array(ctx, root, "robots");
  if (robot_tables.empty()) ctx.fail("robots", root.get("robots"), "the scenario needs at least one [[robots]] entry");
  for (size_t i = 0; i < robot_tables.size(); ++i) {
    s.robots.push_back(read_robot(ctx, robot_tables[i], join_indices("robots", i), robot_defaults, i));
  }
  const toml::table* obstacle_defaults = subtable(ctx, root, "obstacle_defaults");
  const auto obstacle_tables = table_array(ctx, root, "obstacles");
  for (size_t k = 0; k < obstacle_tables.size(); ++k) {
    s.obstacles.push_back(read_obstacle(ctx, obstacle_tables[k], join_indices("obstacles", k), obstacle_defaults));
  }

  // Cross-checks: robots near the domain, unique names, nobody starts inside an avoidance region, the maps fit.
  const Vector2d domain_size = s.domain.max_m - s.domain.min_m;
  for (size_t i = 0; i < s.robots.size(); ++i) {
    const std::string path = join_indices("robots", i);
    // A robot may start outside the domain and drive in, but one more than ten diagonals away is a typo or a
    // unit mistake (millimetres for metres), not a start.
    const Vector2d p = s.robots[i].position_m;
    const Vector2d outside = (s.domain.min_m - p).cwiseMax(p - s.domain.max_m).cwiseMax(0.0);
    if (outside.norm() > 10.0 * domain_size.norm()) {
      ctx.fail(path + ".position_m", robot_tables[i]->get("position_m"),
               "is " + render_number(outside.norm()) + " m outside the domain, more than ten times its diagonal (" +
                   render_number(domain_size.norm()) + " m)");
    }
    for (size_t j = 0; j < i; ++j) {
      if (s.robots[i].name == s.robots[j].name) {
        ctx.fail(path + ".name", robot_tables[i]->get("name"), "robots[" + std::to_string(j) + "] has this name too");
      }
      if (s.robots[i].ros_name == s.robots[j].ros_name) {
        ctx.fail(path + ".ros_name", robot_tables[i]->get("ros_name"),
                 "robots[" + std::to_string(j) + "] has this ROS name too (each robot needs its own topics)");
      }
      const double d = (s.robots[i].position_m - s.robots[j].position_m).norm();
      const double r = std::max(s.robots[i].avoidance_radius_m, s.robots[j].avoidance_radius_m);
      if (d <= r) {
        ctx.fail(path + ".position_m", robot_tables[i]->get("position_m"),
                 "starts inside the avoidance region of robots[" + std::to_string(j) + "] (distance " +
                     render_number(d) + " m <= r = " + render_number(r) + " m)");
      }
    }
    for (size_t k = 0; k < s.obstacles.size(); ++k) {
      const ObstacleConfig& o = s.obstacles[k];
      const double d = std::sqrt(weighted_norm_sq(s.robots[i].position_m - o.position_m, o.weight_matrix));
      if (d <= o.avoidance_radius_m) {
        ctx.fail(path + ".position_m", robot_tables[i]->get("position_m"),
                 "starts inside the avoidance region of obstacles[" + std::to_string(k) + "] (P-distance " +
                     render_number(d) + " m <= r = " + render_number(o.avoidance_radius_m) + " m)");
      }
    }
  }
  const double need = coverage_memory_bytes(static_cast<int>(s.robots.size()), s.domain.grid.cells());
  if (s.simulation.memory_limit_gib && need > *s.simulation.memory_limit_gib * (1 << 30)) {
    ctx.fail("simulation.memory_limit_gib", root.get("simulation")->as_table()->get("memory_limit_gib"),
             "is " + render_number(*s.simulation.memory_limit_gib) + " GiB, but the coverage maps of " +
                 std::to_string(s.robots.size()) + " robots on " + std::to_string(s.domain.grid.nx) + " x " +
                 std::to_string(s.domain.grid.ny) + " points may need " + render_number(need / (1 << 30)) + " GiB");
  }
  return s;
}

// --set key=value: navigate (creating tables as needed) and assign.
void apply_override(Context& ctx, toml::table& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError("--set " + assignment + ": expected key=value, e.g. simulation.dt_s=0.05");
  }
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  // Split "a.b[2].c" (or "a.b.2.c") into segments.
  std::vector<std::string> segments;
  std::string current;
  for (char c : key) {
    if (c == '.' || c == '[' || c == ']') {
      if (!current.empty()) segments.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) segments.push_back(current);
  if (segments.empty()) throw InputError("--set " + assignment + ": empty key");
  if (segments.size() > static_cast<size_t>(kMaxKeyParts)) {
    throw InputError("--set: a key of more than " + std::to_string(kMaxKeyParts) + " dotted parts");
  }
  check_shape("v = " + text, "--set " + segments.front());
  toml::node* value_node = nullptr;
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + text);
    value_node = parsed.get("v");
  } catch (const toml::parse_error&) {
    parsed = toml::table{};
    parsed.insert("v", text);  // a bare word is a string
    value_node = parsed.get("v");
  }
  toml::table* table = &root;
  std::string path;
  for (size_t s = 0; s + 1 < segments.size(); ++s) {
    const std::string& seg = segments[s];
    const bool next_is_index = std::all_of(segments[s + 1].begin(), segments[s + 1].end(),
                                           [](unsigned char c) { return c >= '0' && c <= '9'; });
    path += (path.empty() ? "" : ".") + seg;
    toml::node* node = table->get(seg);
    if (next_is_index) {
      toml::array* arr = node ? node->as_array() : nullptr;
      if (!arr) throw InputError("--set " + assignment + ": " + path + " is not an array in " + ctx.source);
      // An index too large for size_t is out of range like any other (std::stoul would throw out_of_range).
      const size_t index = segments[s + 1].size() > 18 ? arr->size() : std::stoul(segments[s + 1]);
      if (index >= arr->size()) {
        // An override edits an entry that exists; the number of entries changes only with the whole list.
        const std::string range = arr->empty() ? "none" : "indices 0 to " + std::to_string(arr->size() - 1);
        throw InputError("--set " + assignment + ": " + path + " has " + std::to_string(arr->size()) + " entries (" +
                         range + ") in " + ctx.source + "; to add or remove entries, set the whole list: " + path +
                         "=[{...}, ...]");
      }
      table = arr->get(index)->as_table();
      if (!table) throw InputError("--set " + assignment + ": " + path + "[" + segments[s + 1] + "] is not a table");
      path += "[" + segments[s + 1] + "]";
      ++s;
      if (s + 1 >= segments.size()) throw InputError("--set " + assignment + ": name a key inside " + path);
      continue;
    }
    if (!node) {
      table->insert(seg, toml::table{});
      node = table->get(seg);
    }
    table = node->as_table();
    if (!table) throw InputError("--set " + assignment + ": " + path + " is not a table");
  }
  const std::string& last = segments.back();
  path += (path.empty() ? "" : ".") + last;
  value_node->visit([&](auto&& v) { table->insert_or_assign(last, v); });
  ctx.overridden.insert(path);
}

Scenario parse_with_overrides(toml::table root, Context& ctx, const std::vector<std::string>& overrides) {
  for (const std::string& o : overrides) apply_override(ctx, root, o);
  return read_scenario(ctx, root);
}

toml::array toml_vector(const Vector2d& v) { return toml::array{v.x(), v.y()}; }

toml::array toml_matrix(const Matrix2d& m) {
  return toml::array{toml::array{m(0, 0), m(0, 1)}, toml::array{m(1, 0), m(1, 1)}};
}

template <typename T>
toml::array toml_list(const std::vector<T>& values) {
  toml::array out;
  for (const T& v : values) out.push_back(v);
  return out;
}

}  // namespace

std::string scenario_to_toml(const Scenario& s) {
  toml::table root;
  root.insert("name", s.name);
  root.insert("description", s.description);
  const GridGeometry& g = s.domain.grid;
  root.insert("domain", toml::table{{"min_m", toml_vector(s.domain.min_m)},
                                    {"max_m", toml_vector(s.domain.max_m)},
                                    {"spacing_m", g.spacing},  // the exact spacing: grid_points would recompute it
                                    {"c_star", s.domain.c_star},
                                    {"d_max_m", s.domain.d_max_m},
                                    {"centroid_m", toml_vector(s.domain.centroid_m)}});
  root.insert("simulation", toml::table{{"dt_s", s.simulation.dt_s},
                                        {"t_max_s", s.simulation.t_max_s},
                                        {"stop_at_full_coverage", s.simulation.stop_at_full_coverage},
                                        {"map_sharing", std::string(name_of(s.simulation.map_sharing))},
                                        {"record_robot_maps", s.simulation.record_robot_maps},
                                        {"record_pair_distances", s.simulation.record_pair_distances}});
  if (s.simulation.memory_limit_gib) {
    root["simulation"].as_table()->insert("memory_limit_gib", *s.simulation.memory_limit_gib);
  }
  const ControllerOptions& c = s.controller;
  root.insert("controller", toml::table{{"heading_error", std::string(name_of(c.heading_error))},
                                        {"coverage_scaling", std::string(name_of(c.coverage_scaling))},
                                        {"nearest_uncovered", std::string(name_of(c.nearest_uncovered))},
                                        {"proximity_sum", std::string(name_of(c.proximity_sum))},
                                        {"progress", std::string(name_of(c.progress))},
                                        {"progress_reach_fraction", c.progress_reach_fraction},
                                        {"progress_min_cosine", c.progress_min_cosine},
                                        {"progress_clearance_m", c.progress_clearance_m}});
  root.insert("safety", toml::table{{"enabled", s.safety.enabled}, {"margin_m", s.safety.margin_m}});
  const UncertaintyConfig& u = s.uncertainty;
  toml::table uncertainty{{"seed", static_cast<std::int64_t>(u.seed)},
                          {"mocap_rate_hz", u.mocap_rate_hz},
                          {"position_noise_m", u.position_noise_m},
                          {"heading_noise_rad", u.heading_noise_rad},
                          {"dropout_probability", u.dropout_probability},
                          {"estimate_timeout_s", u.estimate_timeout_s},
                          {"latency_frames", u.latency_frames},
                          {"speed_scale_noise", u.speed_scale_noise},
                          {"speed_noise_mps", u.speed_noise_mps},
                          {"turn_scale_noise", u.turn_scale_noise},
                          {"turn_noise_radps", u.turn_noise_radps},
                          {"coverage_margin", u.coverage_margin},
                          {"sensing_credit", std::string(name_of(u.sensing_credit))}};
  // No limit is written as no key: the loader's default is +inf, which its bounds do not take as a value.
  if (std::isfinite(u.speed_limit_mps)) uncertainty.insert("speed_limit_mps", u.speed_limit_mps);
  if (std::isfinite(u.turn_limit_radps)) uncertainty.insert("turn_limit_radps", u.turn_limit_radps);
  root.insert("uncertainty", std::move(uncertainty));
  toml::array robots;
  for (const RobotConfig& r : s.robots) {
    toml::array objectives;
    for (const Objective o : r.objectives) objectives.push_back(std::string(name_of(o)));
    robots.push_back(toml::table{{"name", r.name},
                                 {"ros_name", r.ros_name},
                                 {"position_m", toml_vector(r.position_m)},
                                 {"heading_rad", r.heading_rad},
                                 {"objectives", std::move(objectives)},
                                 {"indifference", toml_list(r.indifference)},
                                 {"copula", r.copula_family},
                                 {"delta", r.copula_parameter},
                                 {"speed_gain_mps", r.speed_gain_mps},
                                 {"turn_gain_radps", r.turn_gain_radps},
                                 {"sensing_radius_m", r.sensing_radius_m},
                                 {"sensing_peak", r.sensing_peak},
                                 {"avoidance_radius_m", r.avoidance_radius_m},
                                 {"detection_radius_m", r.detection_radius_m},
                                 {"communication_radius_m", r.communication_radius_m},
                                 {"weight_matrix", toml_matrix(r.weight_matrix)}});
  }
  root.insert("robots", std::move(robots));
  if (!s.obstacles.empty()) {
    toml::array obstacles;
    for (const ObstacleConfig& o : s.obstacles) {
      obstacles.push_back(toml::table{{"position_m", toml_vector(o.position_m)},
                                      {"avoidance_radius_m", o.avoidance_radius_m},
                                      {"detection_radius_m", o.detection_radius_m},
                                      {"weight_matrix", toml_matrix(o.weight_matrix)}});
    }
    root.insert("obstacles", std::move(obstacles));
  }
  std::ostringstream os;
  os << toml::toml_formatter(root, toml::format_flags::none) << "\n";
  return os.str();
}

double coverage_memory_bytes(int robots, long long cells) {
  const double n = robots;
  return (n + 2.0) * static_cast<double>(cells) * sizeof(double);  // worst case: every robot its own view
}

Scenario parse_scenario(const std::string& text, const std::string& source_name,
                        const std::vector<std::string>& overrides) {
  Context ctx;
  ctx.source = source_name;
  if (text.size() > kMaxScenarioBytes) {
    throw InputError(source_name + ": " + std::to_string(text.size()) + " bytes is not a scenario (at most " +
                     std::to_string(kMaxScenarioBytes >> 20) + " MiB)");
  }
  check_shape(text, source_name);
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    throw InputError(source_name + ":" + std::to_string(e.source().begin.line) +
                     ": not valid TOML: " + std::string(e.description()));
  }
  return parse_with_overrides(std::move(root), ctx, overrides);
}

Scenario load_scenario_file(const std::string& path, const std::vector<std::string>& overrides) {
  // Only a regular file of bounded size: a directory, a FIFO (which blocks) or /dev/zero (which never ends) is
  // refused before anything is read.
  struct stat info{};
  if (::stat(path.c_str(), &info) != 0) {
    throw InputError(path + ": cannot read the scenario file (" + std::strerror(errno) + ")");
  }
  if (S_ISDIR(info.st_mode)) throw InputError(path + ": is a directory, not a scenario file");
  if (!S_ISREG(info.st_mode)) throw InputError(path + ": is not a regular file (a FIFO or a device?)");
  if (static_cast<std::size_t>(info.st_size) > kMaxScenarioBytes) {
    throw InputError(path + ": " + std::to_string(info.st_size) + " bytes is not a scenario (at most " +
                     std::to_string(kMaxScenarioBytes >> 20) + " MiB)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the scenario file (" + std::strerror(errno) + ")");
  // Read in chunks up to one byte past the limit, so a file that grew since stat is still refused (by
  // parse_scenario) without reading all of it, and without allocating the limit for a small file.
  std::string text;
  text.reserve(static_cast<std::size_t>(info.st_size) + 1);
  std::array<char, 1 << 16> chunk{};
  while (text.size() <= kMaxScenarioBytes) {
    const std::size_t room = std::min(chunk.size(), kMaxScenarioBytes + 1 - text.size());
    in.read(chunk.data(), static_cast<std::streamsize>(room));
    if (in.gcount() <= 0) break;
    text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
  }
  return parse_scenario(text, path, overrides);
}

std::vector<ScenarioKey> scenario_schema() {
  // Only the keys without a default, and one entry of each array of tables: the readers record every key they
  // are asked for, and no read depends on what the file holds.
  static const std::string kMinimal = R"(
[domain]
min_m = [0.0, 0.0]
max_m = [1.0, 1.0]
grid_points = [2, 2]
[[robots]]
position_m = [0.0, 0.0]
heading_rad = 0.0
indifference = [0.3, 0.65, 0.01, 0.01]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 1.0
[[obstacles]]
position_m = [1.0, 1.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
)";
  SchemaRecorder recorder;
  Context ctx;
  ctx.source = "scenario_schema";
  ctx.schema = &recorder;
  read_scenario(ctx, toml::parse(kMinimal, std::string("scenario_schema")));
  return recorder.keys();
}

}  // namespace copulacov
