// Scenario loader: the shipped scenarios match SPEC §6; bad scenarios raise one InputError naming the
// source and the offending key; --set style overrides.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov/scenario_loader.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::kPi;

std::string scenario_path(const std::string& file) { return std::string(COPULACOV_SOURCE_DIR) + "/scenarios/" + file; }

Matrix2d diag(double a, double b) {
  Matrix2d P = Matrix2d::Zero();
  P(0, 0) = a;
  P(1, 1) = b;
  return P;
}

TEST(ScenarioLoader, PaperSimulationMatchesSpec) {
  const Scenario s = load_scenario_file(scenario_path("paper_simulation.toml"));
  EXPECT_EQ(s.source, scenario_path("paper_simulation.toml"));
  EXPECT_EQ(s.domain.grid.nx, 101);
  EXPECT_EQ(s.domain.grid.ny, 101);
  EXPECT_NEAR(s.domain.grid.spacing, 0.1, 1e-12);
  EXPECT_EQ(s.domain.grid.origin, Vector2d(0.0, 0.0));
  EXPECT_EQ(s.domain.c_star, 1.0);
  EXPECT_NEAR(s.domain.d_max_m, 10.0 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(s.domain.centroid_m, Vector2d(5.0, 5.0));
  EXPECT_NEAR(s.simulation.dt_s, 0.1, 1e-15);
  EXPECT_EQ(s.simulation.t_max_s, 500.0);
  EXPECT_EQ(s.simulation.map_sharing, MapSharing::kComponent);
  EXPECT_EQ(s.controller.heading_error, HeadingError::kWrap);
  EXPECT_EQ(s.controller.coverage_scaling, CoverageScaling::kNormalized);
  EXPECT_EQ(s.controller.nearest_uncovered, NearestUncoveredMethod::kDiamond);
  ASSERT_EQ(s.robots.size(), 3u);
  const std::vector<Vector2d> starts{{8.0, 10.0}, {10.0, 8.0}, {10.0, 10.0}};
  for (size_t i = 0; i < 3; ++i) {
    const RobotConfig& r = s.robots[i];
    EXPECT_EQ(r.position_m, starts[i]);
    EXPECT_NEAR(r.heading_rad, 3.0 * kPi / 4.0, 1e-15);
    EXPECT_EQ(r.indifference, (std::vector<double>{0.3, 0.65, 0.01, 0.01}));
    EXPECT_EQ(r.objectives, (std::vector<Objective>{Objective::kAvoidance, Objective::kProximity, Objective::kCoverage,
                                                    Objective::kGlobalCoverage}));
    EXPECT_EQ(r.copula_family, "frank");
    EXPECT_EQ(r.copula_parameter, 1.0);
    EXPECT_EQ(r.speed_gain_mps, 1.0);
    EXPECT_EQ(r.turn_gain_radps, 1.0);
    EXPECT_EQ(r.sensing_radius_m, 1.0);
    EXPECT_EQ(r.sensing_peak, 1.0);
    EXPECT_EQ(r.avoidance_radius_m, 0.1);
    EXPECT_EQ(r.detection_radius_m, 0.6);
    EXPECT_EQ(r.communication_radius_m, 8.0);
    EXPECT_EQ(r.weight_matrix, Matrix2d::Identity());
  }
  ASSERT_EQ(s.obstacles.size(), 2u);
  EXPECT_EQ(s.obstacles[0].position_m, Vector2d(3.0, 5.0));
  EXPECT_EQ(s.obstacles[1].position_m, Vector2d(7.0, 2.0));
  for (const ObstacleConfig& o : s.obstacles) {
    EXPECT_EQ(o.weight_matrix, diag(1.0, 0.5));
    EXPECT_EQ(o.avoidance_radius_m, 0.1);
    EXPECT_EQ(o.detection_radius_m, 0.6);
  }
}

TEST(ScenarioLoader, ExperimentsMatchSpec) {
  const Scenario e1 = load_scenario_file(scenario_path("experiment1.toml"));
  const Scenario e2 = load_scenario_file(scenario_path("experiment2.toml"));
  for (const Scenario* s : {&e1, &e2}) {
    EXPECT_EQ(s->domain.grid.nx, 160);
    EXPECT_EQ(s->domain.grid.ny, 160);
    EXPECT_NEAR(s->domain.grid.spacing, 4.5 / 159.0, 1e-12);
    EXPECT_EQ(s->domain.grid.origin, Vector2d(0.25, 0.25));
    EXPECT_NEAR(s->domain.d_max_m, 6.364, 1e-12);
    EXPECT_EQ(s->domain.centroid_m, Vector2d(2.5, 2.5));
    for (const RobotConfig& r : s->robots) {
      EXPECT_EQ(r.indifference, (std::vector<double>{0.01, 0.97, 0.001, 0.01}));
      EXPECT_EQ(r.speed_gain_mps, 0.7);
      EXPECT_EQ(r.turn_gain_radps, 1.0);
      EXPECT_EQ(r.sensing_radius_m, 0.65);
      EXPECT_EQ(r.avoidance_radius_m, 0.25);
      EXPECT_EQ(r.detection_radius_m, 0.65);
      EXPECT_EQ(r.communication_radius_m, 3.0);
      EXPECT_EQ(r.copula_parameter, 1.0);
    }
    ASSERT_EQ(s->obstacles.size(), 2u);  // Experiment 2 takes Experiment 1's obstacle positions (SPEC §6)
    EXPECT_EQ(s->obstacles[0].position_m, Vector2d(2.0, 3.25));
    EXPECT_EQ(s->obstacles[1].position_m, Vector2d(1.5, 1.25));
    for (const ObstacleConfig& o : s->obstacles) {
      EXPECT_EQ(o.avoidance_radius_m, 0.25);
      EXPECT_EQ(o.detection_radius_m, 0.5);
      EXPECT_EQ(o.weight_matrix, Matrix2d::Identity());
    }
  }
  ASSERT_EQ(e1.robots.size(), 3u);
  const std::vector<Vector2d> starts1{{2.0, 4.5}, {3.0, 4.25}, {3.5, 4.5}};
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(e1.robots[i].position_m, starts1[i]);
    EXPECT_NEAR(e1.robots[i].heading_rad, 3.0 * kPi / 4.0, 1e-15);
  }
  ASSERT_EQ(e2.robots.size(), 4u);
  const std::vector<Vector2d> starts2{{1.25, 4.5}, {2.5, 4.25}, {4.0, 3.0}, {4.0, 2.0}};
  const std::vector<double> headings2{3.0 * kPi / 4.0, 3.0 * kPi / 4.0, kPi, kPi};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(e2.robots[i].position_m, starts2[i]);
    EXPECT_NEAR(e2.robots[i].heading_rad, headings2[i], 1e-15);
  }
}

// ---- A small valid scenario and variations of it. ----
const std::string kSource = "unit_test_scenario.toml";

const std::string kBase = R"(name = "base"
[simulation]
dt_s = 0.1
t_max_s = 10.0
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
grid_points = [41, 41]
[robot_defaults]
objectives = ["avoidance", "proximity", "coverage", "global_coverage"]
indifference = [0.3, 0.65, 0.01, 0.01]
delta = 1.0
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 8.0
[[robots]]
name = "a"
position_m = [1.0, 1.0]
heading_rad = 0.0
[[robots]]
name = "b"
position_m = [3.0, 3.0]
heading_rad = 1.0
[obstacle_defaults]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
[[obstacles]]
position_m = [2.0, 1.0]
weight_matrix = [[1.0, 0.0], [0.0, 0.5]]
)";

// kBase with one piece of text replaced (which must be there).
std::string with(const std::string& from, const std::string& to, std::string text = kBase) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test setup: '" << from << "' not in the scenario";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse_scenario(text, kSource, overrides);
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG EXCEPTION TYPE: ") + e.what();
  }
  return "NO ERROR";
}

void expect_error(const std::string& text, std::initializer_list<const char*> fragments,
                  const std::vector<std::string>& overrides = {}) {
  const std::string message = error_of(text, overrides);
  EXPECT_NE(message.find(kSource), std::string::npos) << "no source name in: " << message;
  for (const char* fragment : fragments) {
    EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' missing from: " << message;
  }
}

TEST(ScenarioLoader, BaseScenarioLoadsWithDefaults) {
  const Scenario s = parse_scenario(kBase, kSource);
  EXPECT_EQ(s.source, kSource);
  EXPECT_EQ(s.name, "base");
  EXPECT_NEAR(s.domain.grid.spacing, 0.1, 1e-12);
  EXPECT_NEAR(s.domain.d_max_m, 4.0 * std::sqrt(2.0), 1e-12);  // default: the diagonal
  EXPECT_EQ(s.domain.centroid_m, Vector2d(2.0, 2.0));          // default: the centre
  ASSERT_EQ(s.robots.size(), 2u);
  EXPECT_EQ(s.robots[1].name, "b");
  EXPECT_EQ(s.robots[1].heading_rad, 1.0);
  EXPECT_EQ(s.robots[0].indifference, (std::vector<double>{0.3, 0.65, 0.01, 0.01}));
  ASSERT_EQ(s.obstacles.size(), 1u);
  EXPECT_EQ(s.obstacles[0].weight_matrix, diag(1.0, 0.5));
  EXPECT_EQ(s.obstacles[0].avoidance_radius_m, 0.1);
  // An obstacle at Euclidean distance 0.13 but P-distance √0.5·0.13 ≈ 0.092 < r only in y, fine in x.
  EXPECT_NO_THROW(parse_scenario(with("position_m = [2.0, 1.0]", "position_m = [1.13, 1.0]"), kSource));
}

TEST(ScenarioLoader, BadScenariosNameSourceAndKey) {
  // Unknown key: named, and the table's known keys listed.
  expect_error(with("dt_s = 0.1", "dt_s = 0.1\nspeed = 2.0"), {"simulation.speed", "dt_s", "t_max_s", "map_sharing"});
  expect_error(with("heading_rad = 0.0", "heading_rad = 0.0\nhedaing = 1.0"), {"hedaing", "heading_rad", "position_m"});
  // Wrong types.
  expect_error(with("dt_s = 0.1", "dt_s = \"fast\""), {"simulation.dt_s"});
  expect_error(with("position_m = [1.0, 1.0]", "position_m = \"here\""), {"robots[0].position_m"});
  expect_error(with("grid_points = [41, 41]", "grid_points = [41.5, 41]"), {"domain.grid_points"});
  // Negative radius.
  expect_error(with("heading_rad = 0.0", "heading_rad = 0.0\nsensing_radius_m = -1.0"), {"robots[0].sensing_radius_m"});
  expect_error(with("[obstacle_defaults]\navoidance_radius_m = 0.1", "[obstacle_defaults]\navoidance_radius_m = -0.1"),
               {"avoidance_radius_m"});
  // Detection radius not above the avoidance radius.
  expect_error(with("detection_radius_m = 0.6\ncommunication", "detection_radius_m = 0.1\ncommunication"),
               {"detection_radius_m"});
  // δ = 0, and δ < 0 with four objectives.
  expect_error(with("delta = 1.0", "delta = 0.0"), {"delta"});
  expect_error(with("delta = 1.0", "delta = -1.0"), {"delta"});
  // No robots.
  expect_error(kBase.substr(0, kBase.find("[[robots]]")) + kBase.substr(kBase.find("[obstacle_defaults]")), {"robots"});
  // dt ≤ 0.
  expect_error(with("dt_s = 0.1", "dt_s = 0.0"), {"simulation.dt_s"});
  expect_error(with("dt_s = 0.1", "dt_s = -0.1"), {"simulation.dt_s"});
  // Unsolvable indifference probabilities (Σ U ≥ n − 1).
  expect_error(with("indifference = [0.3, 0.65, 0.01, 0.01]", "indifference = [0.9, 0.9, 0.9, 0.9]"), {"indifference"});
  expect_error(with("indifference = [0.3, 0.65, 0.01, 0.01]",
                    "indifference = [0.5, 0.5]\nobjectives = [\"coverage\", \"proximity\"]",
                    with("objectives = [\"avoidance\", \"proximity\", \"coverage\", \"global_coverage\"]\n", "")),
               {"indifference"});
  // Starting inside another robot's avoidance region.
  expect_error(with("position_m = [3.0, 3.0]", "position_m = [1.05, 1.0]"), {"robots[1].position_m"});
  // Starting inside an obstacle's P-weighted avoidance region (Euclidean 0.13 > r, P-distance 0.092 < r).
  expect_error(with("position_m = [2.0, 1.0]", "position_m = [1.0, 1.13]"), {"robots[0].position_m", "obstacles[0]"});
  // A grid too large for memory.
  expect_error(with("grid_points = [41, 41]", "grid_points = [200000, 200000]"), {"domain.grid_points"});
  // Not TOML at all.
  expect_error("this is = = not toml", {});
}

// The shape check before the TOML parser counts dots in keys only: a long array of numbers on one line, with a
// dot in every value, is not a key of many dotted parts (the loader then reports what is really wrong).
TEST(ScenarioLoader, LongArraysOfNumbersAreNotDottedKeys) {
  std::string values;
  for (int k = 0; k < 200; ++k) values += (k ? ", " : "") + std::to_string(k) + ".5";
  expect_error(with("dt_s = 0.1", "dt_s = 0.1\nfoo = [" + values + "]"), {"simulation.foo"});
  expect_error(with("dt_s = 0.1", "dt_s = 0.1\nfoo = [[" + values + "], {a = 1.5, b = 2.5}]"), {"simulation.foo"});
  try {
    parse_scenario(with("dt_s = 0.1", "dt_s = 0.1\nfoo = [" + values + "]"), kSource);
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find("dotted"), std::string::npos) << e.what();
  }
}

TEST(ScenarioLoader, RosNamesDefaultToRobotIdAndAreChecked) {
  const Scenario defaults = parse_scenario(kBase, kSource);
  EXPECT_EQ(defaults.robots[0].ros_name, "robot0");  // the 0-based id of the LCM channels, not the name
  EXPECT_EQ(defaults.robots[1].ros_name, "robot1");
  const Scenario named = parse_scenario(with("name = \"b\"", "name = \"b\"\nros_name = \"lab/tb3_1\""), kSource);
  EXPECT_EQ(named.robots[0].ros_name, "robot0");
  EXPECT_EQ(named.robots[1].ros_name, "lab/tb3_1");
  EXPECT_EQ(parse_scenario(kBase, kSource, {"robots[0].ros_name=tb3_0"}).robots[0].ros_name, "tb3_0");
  for (const char* bad :
       {"\"\"", "\"0robot\"", "\"/tb3_0\"", "\"tb3 0\"", "\"lab//tb3\"", "\"tb3/\"", "\"tb3-0\"", "3"}) {
    expect_error(with("name = \"b\"", std::string("name = \"b\"\nros_name = ") + bad), {"robots[1].ros_name"});
  }
  // Two robots on the same topics; the same name for everybody through the defaults.
  expect_error(with("name = \"b\"", "name = \"b\"\nros_name = \"robot0\""), {"robots[1].ros_name", "robots[0]"});
  expect_error(with("[robot_defaults]", "[robot_defaults]\nros_name = \"tb3\""), {"robots[1].ros_name", "ROS name"});
}

// Every field of two scenarios, compared exactly (source aside: it names the file, not the scenario).
void expect_same_scenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.description, b.description);
  EXPECT_EQ(a.domain.min_m, b.domain.min_m);
  EXPECT_EQ(a.domain.max_m, b.domain.max_m);
  EXPECT_EQ(a.domain.grid.origin, b.domain.grid.origin);
  EXPECT_EQ(a.domain.grid.spacing, b.domain.grid.spacing);
  EXPECT_EQ(a.domain.grid.nx, b.domain.grid.nx);
  EXPECT_EQ(a.domain.grid.ny, b.domain.grid.ny);
  EXPECT_EQ(a.domain.c_star, b.domain.c_star);
  EXPECT_EQ(a.domain.d_max_m, b.domain.d_max_m);
  EXPECT_EQ(a.domain.centroid_m, b.domain.centroid_m);
  EXPECT_EQ(a.simulation.dt_s, b.simulation.dt_s);
  EXPECT_EQ(a.simulation.t_max_s, b.simulation.t_max_s);
  EXPECT_EQ(a.simulation.stop_at_full_coverage, b.simulation.stop_at_full_coverage);
  EXPECT_EQ(a.simulation.map_sharing, b.simulation.map_sharing);
  EXPECT_EQ(a.simulation.record_robot_maps, b.simulation.record_robot_maps);
  EXPECT_EQ(a.simulation.record_pair_distances, b.simulation.record_pair_distances);
  EXPECT_EQ(a.simulation.memory_limit_gib, b.simulation.memory_limit_gib);
  EXPECT_EQ(a.controller.heading_error, b.controller.heading_error);
  EXPECT_EQ(a.controller.coverage_scaling, b.controller.coverage_scaling);
  EXPECT_EQ(a.controller.nearest_uncovered, b.controller.nearest_uncovered);
  EXPECT_EQ(a.controller.proximity_sum, b.controller.proximity_sum);
  EXPECT_EQ(a.controller.progress, b.controller.progress);
  EXPECT_EQ(a.controller.progress_reach_fraction, b.controller.progress_reach_fraction);
  EXPECT_EQ(a.controller.progress_min_cosine, b.controller.progress_min_cosine);
  EXPECT_EQ(a.controller.progress_clearance_m, b.controller.progress_clearance_m);
  EXPECT_EQ(a.safety.enabled, b.safety.enabled);
  EXPECT_EQ(a.safety.margin_m, b.safety.margin_m);
  const UncertaintyConfig& u = a.uncertainty;
  const UncertaintyConfig& v = b.uncertainty;
  EXPECT_EQ(u.seed, v.seed);
  EXPECT_EQ(u.mocap_rate_hz, v.mocap_rate_hz);
  EXPECT_EQ(u.position_noise_m, v.position_noise_m);
  EXPECT_EQ(u.heading_noise_rad, v.heading_noise_rad);
  EXPECT_EQ(u.dropout_probability, v.dropout_probability);
  EXPECT_EQ(u.estimate_timeout_s, v.estimate_timeout_s);
  EXPECT_EQ(u.latency_frames, v.latency_frames);
  EXPECT_EQ(u.speed_scale_noise, v.speed_scale_noise);
  EXPECT_EQ(u.speed_noise_mps, v.speed_noise_mps);
  EXPECT_EQ(u.turn_scale_noise, v.turn_scale_noise);
  EXPECT_EQ(u.turn_noise_radps, v.turn_noise_radps);
  EXPECT_EQ(u.speed_limit_mps, v.speed_limit_mps);
  EXPECT_EQ(u.turn_limit_radps, v.turn_limit_radps);
  EXPECT_EQ(u.coverage_margin, v.coverage_margin);
  EXPECT_EQ(u.sensing_credit, v.sensing_credit);
  ASSERT_EQ(a.robots.size(), b.robots.size());
  for (size_t i = 0; i < a.robots.size(); ++i) {
    const RobotConfig& r = a.robots[i];
    const RobotConfig& q = b.robots[i];
    EXPECT_EQ(r.name, q.name);
    EXPECT_EQ(r.ros_name, q.ros_name);
    EXPECT_EQ(r.position_m, q.position_m);
    EXPECT_EQ(r.heading_rad, q.heading_rad);
    EXPECT_EQ(r.objectives, q.objectives);
    EXPECT_EQ(r.indifference, q.indifference);
    EXPECT_EQ(r.copula_family, q.copula_family);
    EXPECT_EQ(r.copula_parameter, q.copula_parameter);
    EXPECT_EQ(r.speed_gain_mps, q.speed_gain_mps);
    EXPECT_EQ(r.turn_gain_radps, q.turn_gain_radps);
    EXPECT_EQ(r.sensing_radius_m, q.sensing_radius_m);
    EXPECT_EQ(r.sensing_peak, q.sensing_peak);
    EXPECT_EQ(r.avoidance_radius_m, q.avoidance_radius_m);
    EXPECT_EQ(r.detection_radius_m, q.detection_radius_m);
    EXPECT_EQ(r.communication_radius_m, q.communication_radius_m);
    EXPECT_EQ(r.weight_matrix, q.weight_matrix);
  }
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (size_t k = 0; k < a.obstacles.size(); ++k) {
    EXPECT_EQ(a.obstacles[k].position_m, b.obstacles[k].position_m);
    EXPECT_EQ(a.obstacles[k].avoidance_radius_m, b.obstacles[k].avoidance_radius_m);
    EXPECT_EQ(a.obstacles[k].detection_radius_m, b.obstacles[k].detection_radius_m);
    EXPECT_EQ(a.obstacles[k].weight_matrix, b.obstacles[k].weight_matrix);
  }
}

// The loader's defaults are the config structs' own (scenario.hpp), the one place they are written: a scenario of
// the required keys only, given the structs' values where the structs have one, loads as default-constructed
// structs, apart from the grid, the start position and the names that follow from the robot's index.
TEST(ScenarioLoader, KeysLeftOutTakeTheConfigStructsDefaults) {
  const RobotConfig robot_default;
  const ObstacleConfig obstacle_default;
  const DomainConfig domain_default;
  std::ostringstream text;
  text.precision(17);
  const auto vector = [](const Vector2d& v) {
    std::ostringstream os;
    os.precision(17);
    os << "[" << v.x() << ", " << v.y() << "]";
    return os.str();
  };
  text << "[domain]\nmin_m = " << vector(domain_default.min_m) << "\nmax_m = " << vector(domain_default.max_m)
       << "\ngrid_points = [11, 11]\n[[robots]]\nposition_m = [1.0, 2.0]\nheading_rad = " << robot_default.heading_rad
       << "\nindifference = [";
  for (size_t j = 0; j < robot_default.indifference.size(); ++j)
    text << (j ? ", " : "") << robot_default.indifference[j];
  text << "]\navoidance_radius_m = " << robot_default.avoidance_radius_m
       << "\ndetection_radius_m = " << robot_default.detection_radius_m
       << "\ncommunication_radius_m = " << robot_default.communication_radius_m
       << "\n[[obstacles]]\nposition_m = [3.0, 4.0]\navoidance_radius_m = " << obstacle_default.avoidance_radius_m
       << "\ndetection_radius_m = " << obstacle_default.detection_radius_m << "\n";
  const Scenario dut = parse_scenario(text.str(), kSource);

  Scenario expected;
  expected.domain.grid.origin = domain_default.min_m;
  expected.domain.grid.spacing = 1.0;
  expected.domain.grid.nx = expected.domain.grid.ny = 11;
  RobotConfig robot;
  robot.name = "robot1";
  robot.ros_name = "robot0";
  robot.position_m = Vector2d(1.0, 2.0);
  expected.robots = {robot};
  ObstacleConfig obstacle;
  obstacle.position_m = Vector2d(3.0, 4.0);
  expected.obstacles = {obstacle};
  // d_max_m and centroid_m default to the domain's diagonal and centre: the struct's values are those of its
  // default corners, which this scenario gives.
  expect_same_scenario(dut, expected);
}

// scenario_schema() is what the loader reads: each key once, and each default it lists, given explicitly, loads the
// same scenario as leaving the key out (tests/python/test_scenario_schema.py walks ranges and kinds too).
TEST(ScenarioSchema, EachDefaultListedIsWhatLeavingTheKeyOutLoads) {
  const std::vector<ScenarioKey> schema = scenario_schema();
  std::set<std::string> paths;
  int defaults = 0;
  const std::string plain = scenario_to_toml(parse_scenario(kBase, kSource));
  for (const ScenarioKey& key : schema) {
    SCOPED_TRACE(key.path);
    EXPECT_TRUE(paths.insert(key.path).second) << "listed twice";
    EXPECT_FALSE(key.description.empty());
    if (key.default_value.empty()) continue;
    std::string path = key.path;
    if (const size_t at = path.find("[]"); at != std::string::npos) path.replace(at, 2, "[0]");
    // kBase gives some keys itself, in its robots, obstacles or tables of defaults: those keep its value.
    const std::string name = path.substr(path.rfind('.') + 1);
    if (kBase.find("\n" + name + " = ") != std::string::npos) continue;
    EXPECT_EQ(scenario_to_toml(parse_scenario(kBase, kSource, {path + "=" + key.default_value})), plain);
    ++defaults;
  }
  EXPECT_GT(defaults, 30);
}

// scenario_to_toml is the record of what a run ran (summaries, sweeps, logs): read back, it is the same
// scenario to the bit, and writing that again gives the same text.
void expect_round_trip(const Scenario& s) {
  const std::string text = scenario_to_toml(s);
  const Scenario back = parse_scenario(text, "written");
  expect_same_scenario(s, back);
  EXPECT_EQ(scenario_to_toml(back), text);
}

TEST(ScenarioToToml, ShippedScenariosReadBackEqual) {
  for (const char* file : {"paper_simulation.toml", "experiment1.toml", "experiment2.toml"}) {
    SCOPED_TRACE(file);
    expect_round_trip(load_scenario_file(scenario_path(file)));
  }
}

TEST(ScenarioToToml, EveryOptionAwayFromItsDefaultReadsBackEqual) {
  // A profile with noise_scale, grid_points (the spacing is computed), an awkward spacing, limits, every enum
  // away from its default, a rotated weight matrix and a description needing escapes.
  const std::vector<std::string> set{
      "description=\"two \\\"quoted\\\" words\\nand a line\"",
      "domain.max_m=[3.3, 2.2]",
      "domain.grid_points=[34, 23]",
      "domain.c_star=0.7",
      "domain.d_max_m=2.5",
      "domain.centroid_m=[1.1, 0.3]",
      "simulation.dt_s=0.01",
      "simulation.t_max_s=12.5",
      "simulation.stop_at_full_coverage=false",
      "simulation.map_sharing=global",
      "simulation.record_robot_maps=false",
      "simulation.record_pair_distances=false",
      "simulation.memory_limit_gib=7.5",
      "controller.heading_error=literal",
      "controller.coverage_scaling=raw",
      "controller.nearest_uncovered=euclidean",
      "controller.proximity_sum=moments",
      "controller.progress=paper",
      "controller.progress_reach_fraction=0.25",
      "controller.progress_min_cosine=0.75",
      "controller.progress_clearance_m=0.125",
      "safety.enabled=false",
      "safety.margin_m=0.003",
      "uncertainty.profile=optitrack_lab",
      "uncertainty.noise_scale=0.3",
      "uncertainty.seed=9007199254740993",
      "uncertainty.speed_limit_mps=0.21",
      "uncertainty.coverage_margin=0.02",
      "uncertainty.sensing_credit=measured",
      "robots[0].position_m=[0.1, 0.2]",
      "robots[0].heading_rad=-3.0000000000000004",
      "robots[0].objectives=[\"coverage\", \"avoidance\"]",
      "robots[0].indifference=[0.1, 0.2]",
      "robots[0].copula=clayton",
      "robots[0].delta=2.5",
      "robots[0].ros_name=lab/tb3_7",
      "robots[0].weight_matrix=[[2.0, 0.30000000000000004], [0.30000000000000004, 1.0]]",
      "obstacles[0].position_m=[1.5, 1.5]",
      "obstacles[0].detection_radius_m=0.7",
  };
  const std::string base = R"(name = "every"
[domain]
min_m = [0.0, 0.0]
max_m = [1.0, 1.0]
[[robots]]
position_m = [0.5, 0.5]
heading_rad = 0.0
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 8.0
indifference = [0.3, 0.65, 0.01, 0.01]
[[robots]]
position_m = [0.9, 0.9]
heading_rad = 1.0
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 8.0
indifference = [0.3, 0.65, 0.01, 0.01]
[[obstacles]]
position_m = [0.2, 0.8]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
)";
  const Scenario s = parse_scenario(base, kSource, set);
  // The overrides did take effect, so the round trip below covers them.
  ASSERT_EQ(s.domain.grid.nx, 34);
  ASSERT_EQ(s.uncertainty.seed, 9007199254740993u);
  ASSERT_EQ(s.controller.proximity_sum, ProximitySum::kMoments);
  ASSERT_GT(s.uncertainty.position_noise_m, 0.0);
  ASSERT_EQ(s.robots[0].copula_family, "clayton");
  expect_round_trip(s);
}

TEST(ScenarioLoader, WeightMatrixSymmetricUpToRoundingIsAcceptedAndMadeSymmetric) {
  // R·D·Rᵀ in doubles: off-diagonal entries one ulp apart.
  const double b = 0.30000000000000004;
  const double c = 0.3;
  ASSERT_NE(b, c);
  const Scenario s =
      parse_scenario(kBase, kSource, {"robots[0].weight_matrix=[[2.0, 0.30000000000000004], [0.3, 1.0]]"});
  const Matrix2d& P = s.robots[0].weight_matrix;
  EXPECT_EQ(P(0, 1), P(1, 0));
  EXPECT_NEAR(P(0, 1), 0.3, 1e-15);
  // Beyond a relative 1e-12 of the largest entry it is not symmetric.
  expect_error(kBase, {"robots[0].weight_matrix", "symmetric"},
               {"robots[0].weight_matrix=[[2.0, 0.3], [0.30000001, 1.0]]"});
}

TEST(ScenarioLoader, OverridesTakeEffect) {
  const Scenario s =
      load_scenario_file(scenario_path("paper_simulation.toml"), {"simulation.dt_s=0.05", "robots[1].heading_rad=1.5"});
  EXPECT_EQ(s.simulation.dt_s, 0.05);
  EXPECT_EQ(s.robots[1].heading_rad, 1.5);
  EXPECT_NEAR(s.robots[0].heading_rad, 3.0 * kPi / 4.0, 1e-15);
  EXPECT_NEAR(s.robots[2].heading_rad, 3.0 * kPi / 4.0, 1e-15);
  // Bare words are strings.
  EXPECT_EQ(parse_scenario(kBase, kSource, {"controller.heading_error=half_turn"}).controller.heading_error,
            HeadingError::kHalfTurn);
  EXPECT_EQ(parse_scenario(kBase, kSource, {"simulation.map_sharing=none"}).simulation.map_sharing, MapSharing::kNone);
}

TEST(ScenarioLoader, BadOverridesThrow) {
  EXPECT_THROW(load_scenario_file(scenario_path("paper_simulation.toml"), {"robots[9].heading_rad=1.0"}), InputError);
  expect_error(kBase, {"robots"}, {"robots[9].heading_rad=1.0"});
  expect_error(kBase, {"simulation.dt_s"}, {"simulation.dt_s=-1"});
  expect_error(kBase, {"simulation.bogus"}, {"simulation.bogus=1"});
  EXPECT_THROW(parse_scenario(kBase, kSource, {"no_equals_sign"}), InputError);
  EXPECT_THROW(load_scenario_file(scenario_path("does_not_exist.toml")), InputError);
}

// A file is read whole however long (here longer than one read's chunk), and one past the size limit (16 MiB)
// is refused with its path and size, not parsed.
TEST(ScenarioLoader, ReadsALongFileWholeAndRefusesOnePastTheLimit) {
  const std::string source = scenario_path("paper_simulation.toml");
  std::ifstream in(source);
  const std::string paper((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string padded = ::testing::TempDir() + "copulacov_padded.toml";
  {
    std::ofstream out(padded);
    out << std::string(300000, '#') << "\n" << paper;  // a comment longer than several chunks, then the scenario
  }
  const Scenario expected = load_scenario_file(source);
  const Scenario loaded = load_scenario_file(padded);
  EXPECT_EQ(scenario_to_toml(loaded), scenario_to_toml(expected));

  const std::string big = ::testing::TempDir() + "copulacov_too_big.toml";
  {
    std::ofstream out(big);
    out << paper << std::string((16u << 20) + 1 - paper.size(), '\n');
  }
  try {
    load_scenario_file(big);
    ADD_FAILURE() << "a file of 16 MiB + 1 byte loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(big + ": 16777217 bytes is not a scenario (at most 16 MiB)"),
              std::string::npos)
        << e.what();
  }
  std::remove(padded.c_str());
  std::remove(big.c_str());
}

}  // namespace
}  // namespace copulacov

namespace copulacov {
namespace {

// 1000 robots on 3001 x 3001 points: coverage maps of up to 1002 grids, about 67 GiB.
std::string huge_team(const std::string& simulation_extra) {
  std::string text = "[simulation]\n" + simulation_extra +
                     "\n[domain]\nmin_m = [0.0, 0.0]\nmax_m = [300.0, 300.0]\nspacing_m = 0.1\n"
                     "[robot_defaults]\nindifference = [0.01, 0.97, 0.001, 0.01]\ndelta = 1.0\nspeed_gain_mps = 0.5\n"
                     "turn_gain_radps = 2.0\nsensing_radius_m = 0.6\nsensing_peak = 100.0\n"
                     "avoidance_radius_m = 0.1\ndetection_radius_m = 0.2\ncommunication_radius_m = 1.5\n";
  for (int k = 0; k < 1000; ++k) {
    text += "[[robots]]\nposition_m = [" + std::to_string(1.0 + 0.29 * k) + ", 150.0]\nheading_rad = 0.0\n";
  }
  return text;
}

TEST(ScenarioLoader, WhetherAScenarioLoadsDoesNotDependOnTheMachinesMemory) {
  // Its maps may need more than this machine has (24 GiB or less here): it loads all the same, since the loader
  // allocates no grid; Python's scenario_warnings says so.
  const Scenario s = parse_scenario(huge_team(""), "huge.toml");
  EXPECT_GT(coverage_memory_bytes(static_cast<int>(s.robots.size()), s.domain.grid.cells()), 60.0 * (1 << 30));
  EXPECT_FALSE(s.simulation.memory_limit_gib.has_value());
  // A limit the scenario states is a refusal, naming the key, the limit and the need.
  try {
    parse_scenario(huge_team("memory_limit_gib = 8"), "huge.toml");
    FAIL() << "a scenario over its memory limit loaded";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("simulation.memory_limit_gib"), std::string::npos) << what;
    EXPECT_NE(what.find("is 8 GiB"), std::string::npos) << what;
    EXPECT_NE(what.find("1000 robots on 3001 x 3001 points may need 67."), std::string::npos) << what;
  }
  EXPECT_EQ(parse_scenario(huge_team("memory_limit_gib = 100"), "huge.toml").simulation.memory_limit_gib, 100.0);
}

}  // namespace
}  // namespace copulacov
