// The testbed's uncertainty (uncertainty.hpp, docs/uncertainty.md): the counter-based generator against
// Random123's known answers, the measurement and actuation models, the robots' pose estimates, and the
// simulator under uncertainty — the ideal loop when nothing perturbs it, determinism, a run that ends on the
// true map, and robots that stop when motion capture loses them; the safety layer's real-time allowance.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/safety.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"
#include "copulacov/uncertainty.hpp"

namespace copulacov {
namespace {

const std::string kPaperScenario = std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml";

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

TEST(Philox, MatchesRandom123KnownAnswers) {
  // kat_vectors of Random123 1.09 (philox4x64, 10 rounds).
  using Block = std::array<std::uint64_t, 4>;
  EXPECT_EQ(philox4x64_10({0, 0, 0, 0}, {0, 0}),
            (Block{0x16554d9eca36314cULL, 0xdb20fe9d672d0fdcULL, 0xd7e772cee186176bULL, 0x7e68b68aec7ba23bULL}));
  const std::uint64_t ones = ~std::uint64_t{0};
  EXPECT_EQ(philox4x64_10({ones, ones, ones, ones}, {ones, ones}),
            (Block{0x87b092c3013fe90bULL, 0x438c3c67be8d0224ULL, 0x9cc7d7c69cd777b6ULL, 0xa09caebf594f0ba0ULL}));
}

TEST(CounterRandom, EachDrawDependsOnlyOnItsKey) {
  const CounterRandom dut(7);
  const double first = dut.normal(12, 3, NoiseQuantity::kHeading);
  // Other draws in between change nothing: there is no state.
  for (int k = 0; k < 100; ++k) (void)dut.normal(k, k % 5, NoiseQuantity::kPositionX);
  EXPECT_EQ(dut.normal(12, 3, NoiseQuantity::kHeading), first);
  EXPECT_EQ(CounterRandom(7).normal(12, 3, NoiseQuantity::kHeading), first);
  // Another seed, frame, robot or quantity gives another number.
  std::set<double> seen{first, CounterRandom(8).normal(12, 3, NoiseQuantity::kHeading),
                        dut.normal(13, 3, NoiseQuantity::kHeading), dut.normal(12, 4, NoiseQuantity::kHeading),
                        dut.normal(12, 3, NoiseQuantity::kPositionX)};
  EXPECT_EQ(seen.size(), 5u);
}

TEST(CounterRandom, UniformAndNormalHaveTheirDistributions) {
  const CounterRandom dut(2024);
  const int n = 200000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0, usum = 0.0;
  int below_quarter = 0;
  for (int k = 0; k < n; ++k) {
    const double z = dut.normal(k, 0, NoiseQuantity::kSpeedScale);
    sum += z;
    sum2 += z * z;
    sum4 += z * z * z * z;
    const double u = dut.uniform(k, 1, NoiseQuantity::kDropout);
    ASSERT_GT(u, 0.0);
    ASSERT_LE(u, 1.0);
    usum += u;
    below_quarter += u <= 0.25;
  }
  // Standard errors: mean 1/√n ≈ 0.0022, variance √(2/n) ≈ 0.0032, fourth moment √(96/n) ≈ 0.022.
  EXPECT_NEAR(sum / n, 0.0, 0.012);
  EXPECT_NEAR(sum2 / n, 1.0, 0.016);
  EXPECT_NEAR(sum4 / n, 3.0, 0.11);
  EXPECT_NEAR(usum / n, 0.5, 0.004);
  EXPECT_NEAR(static_cast<double>(below_quarter) / n, 0.25, 0.005);
}

std::vector<Pose> three_poses() {
  return {{Vector2d(1.0, 2.0), 0.5}, {Vector2d(3.0, 1.0), 6.2}, {Vector2d(0.0, 0.0), 0.0}};
}

TEST(MeasurePoses, WithoutNoiseIsTheTruth) {
  const MocapFrame dut = measure_poses(UncertaintyConfig{}, 5, three_poses());
  ASSERT_EQ(dut.poses.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(dut.poses[k].position_m, three_poses()[k].position_m);
    EXPECT_EQ(dut.poses[k].heading_rad, three_poses()[k].heading_rad);
    EXPECT_TRUE(dut.tracked[k]);
  }
}

TEST(MeasurePoses, NoiseHasTheConfiguredSpreadAndHeadingsStayWrapped) {
  UncertaintyConfig config;
  config.seed = 3;
  config.position_noise_m = 0.01;
  config.heading_noise_rad = 0.5;
  double sx2 = 0.0;
  const int frames = 20000;
  for (int f = 0; f < frames; ++f) {
    const MocapFrame m = measure_poses(config, f, three_poses());
    const double dx = m.poses[0].position_m.x() - 1.0;
    sx2 += dx * dx;
    for (const Pose& p : m.poses) {
      ASSERT_GE(p.heading_rad, 0.0);
      ASSERT_LT(p.heading_rad, 2.0 * M_PI);
    }
  }
  EXPECT_NEAR(std::sqrt(sx2 / frames), 0.01, 0.0003);
}

TEST(MeasurePoses, DropsRobotsWithTheConfiguredProbabilityButNeverInFrameZero) {
  UncertaintyConfig config;
  config.seed = 11;
  config.dropout_probability = 0.2;
  int dropped = 0;
  const int frames = 20000;
  for (int f = 1; f <= frames; ++f) dropped += !measure_poses(config, f, three_poses()).tracked[1];
  EXPECT_NEAR(static_cast<double>(dropped) / frames, 0.2, 0.01);
  config.dropout_probability = 0.999999;
  const MocapFrame first = measure_poses(config, 0, three_poses());
  for (std::uint8_t t : first.tracked) EXPECT_TRUE(t);
}

TEST(PoseEstimates, HoldTheLastTrackedPoseAndAge) {
  MocapFrame f0{0, three_poses(), {1, 1, 1}};
  PoseEstimates dut(f0);
  MocapFrame f1{1, three_poses(), {1, 0, 1}};
  f1.poses[0].position_m = Vector2d(9.0, 9.0);
  f1.poses[1].position_m = Vector2d(-5.0, -5.0);  // meaningless: untracked
  dut.update(f1);
  EXPECT_EQ(dut.poses()[0].position_m, Vector2d(9.0, 9.0));
  EXPECT_EQ(dut.poses()[1].position_m, Vector2d(3.0, 1.0));  // held
  EXPECT_TRUE(dut.fresh(1, 1));
  EXPECT_FALSE(dut.fresh(1, 0));
  MocapFrame f3{3, three_poses(), {1, 0, 1}};
  dut.update(f3);
  EXPECT_TRUE(dut.fresh(1, 3));
  EXPECT_FALSE(dut.fresh(1, 2));
  EXPECT_TRUE(dut.fresh(0, 0));
}

// One robot with one objective on a 4 m square.
const std::string kOneRobot = R"(
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
spacing_m = 0.1
[robot_defaults]
objectives = ["coverage"]
indifference = [0.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 8.0
[[robots]]
position_m = [2.0, 2.0]
heading_rad = 0.0
)";

Scenario one_robot_scenario() { return parse_scenario(kOneRobot, "one_robot.toml"); }

TEST(Testbed, AppliesCommandsLatencyFramesLateWithinTheLimits) {
  Scenario scenario = one_robot_scenario();
  scenario.simulation.dt_s = 0.1;
  scenario.uncertainty.mocap_rate_hz = 100.0;
  scenario.uncertainty.latency_frames = 3;
  scenario.uncertainty.speed_limit_mps = 0.4;
  Testbed dut(scenario);
  ASSERT_EQ(dut.frames_per_step(), 10);
  ASSERT_DOUBLE_EQ(dut.frame_period_s(), 0.01);
  dut.command(0, 1.0, -0.5);
  for (int f = 0; f < 3; ++f) {
    EXPECT_EQ(dut.applied(0).u1_mps, 0.0) << "frame " << f;
    dut.advance();
  }
  EXPECT_EQ(dut.applied(0).u1_mps, 0.4);  // saturated
  EXPECT_EQ(dut.applied(0).u2_radps, -0.5);
  const double x = dut.true_poses()[0].position_m.x();
  dut.advance();
  EXPECT_DOUBLE_EQ(dut.true_poses()[0].position_m.x(), x + 0.4 * 0.01);
  EXPECT_EQ(dut.frame(), 4);
}

TEST(Testbed, ActuationNoiseNeverMovesAStoppedRobot) {
  Scenario scenario = one_robot_scenario();
  scenario.uncertainty.speed_noise_mps = 0.05;
  scenario.uncertainty.turn_noise_radps = 0.05;
  scenario.uncertainty.speed_scale_noise = 0.1;
  Testbed dut(scenario);
  dut.command(0, 0.0, 0.0);
  for (int f = 0; f < 50; ++f) dut.advance();
  EXPECT_EQ(dut.true_poses()[0].position_m, Vector2d(2.0, 2.0));
  dut.command(0, 1.0, 0.0);
  double sum = 0.0;
  for (int f = 0; f < 400; ++f) {
    sum += dut.applied(0).u1_mps;
    dut.advance();
  }
  EXPECT_NE(dut.applied(0).u1_mps, 1.0);
  EXPECT_NEAR(sum / 400, 1.0, 0.03);
}

TEST(Testbed, RefusesARateThatDoesNotDivideTheStep) {
  Scenario scenario = one_robot_scenario();
  scenario.simulation.dt_s = 0.1;
  scenario.uncertainty.mocap_rate_hz = 25.0;  // 2.5 frames a step
  EXPECT_THROW(Testbed{scenario}, InputError);
}

TEST(UncertaintyLoader, ReadsTheTableAndNamesBadValues) {
  const std::string base = kOneRobot;
  const Scenario s = parse_scenario(base +
                                        "[uncertainty]\nseed = 5\nmocap_rate_hz = 100.0\nlatency_frames = 2\n"
                                        "position_noise_m = 0.001\nspeed_limit_mps = 0.5\n",
                                    "u.toml");
  EXPECT_EQ(s.uncertainty.seed, 5u);
  EXPECT_EQ(s.uncertainty.frames_per_step(s.simulation.dt_s), 10);
  EXPECT_EQ(s.uncertainty.latency_frames, 2);
  EXPECT_EQ(s.uncertainty.speed_limit_mps, 0.5);
  EXPECT_TRUE(s.uncertainty.active(s.simulation.dt_s));
  EXPECT_FALSE(parse_scenario(base, "u.toml").uncertainty.active(0.1));
  auto message = [&](const std::string& table) {
    try {
      parse_scenario(base + "[uncertainty]\n" + table, "u.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("mocap_rate_hz = 25.0\n").find("uncertainty.mocap_rate_hz = 25.0: simulation.dt_s"),
            std::string::npos);
  EXPECT_NE(message("dropout_probability = 1.0\n").find("uncertainty.dropout_probability"), std::string::npos);
  EXPECT_NE(message("latency_frames = 1.5\n").find("whole number of frames"), std::string::npos);
  EXPECT_NE(message("seed = -1\n").find("uncertainty.seed"), std::string::npos);
  EXPECT_NE(message("position_noise = 0.1\n").find("unknown key"), std::string::npos);
  EXPECT_NE(message("speed_limit_mps = 0\n").find("uncertainty.speed_limit_mps"), std::string::npos);
  EXPECT_NE(message("coverage_margin = 1.0\n").find("uncertainty.coverage_margin"), std::string::npos);
  EXPECT_NE(message("coverage_margin = -0.01\n").find("uncertainty.coverage_margin"), std::string::npos);
  // A margin alone makes the robots' maps differ from the truth: the run keeps a separate truth map.
  const Scenario margin = parse_scenario(base + "[uncertainty]\ncoverage_margin = 0.02\n", "u.toml");
  EXPECT_EQ(margin.uncertainty.coverage_margin, 0.02);
  EXPECT_EQ(margin.uncertainty.sensing_credit, SensingCredit::kBounded);
  const std::string credit = message("sensing_credit = \"exact\"\n");
  EXPECT_NE(credit.find("uncertainty.sensing_credit"), std::string::npos) << credit;
  EXPECT_NE(credit.find("measured"), std::string::npos) << credit;  // names the choices
  EXPECT_EQ(
      parse_scenario(base + "[uncertainty]\nsensing_credit = \"measured\"\n", "u.toml").uncertainty.sensing_credit,
      SensingCredit::kMeasured);
  EXPECT_TRUE(margin.uncertainty.active(margin.simulation.dt_s));
  EXPECT_EQ(robots_domain(margin).c_star, 1.02 * margin.domain.c_star);
}

// With an uncertainty that never acts (a drive limit far above the gains), the testbed's loop — a separate true
// world, estimates, the truth map — must be the ideal loop to the bit.
TEST(SimulatorUnderUncertainty, IsTheIdealLoopWhenNothingPerturbsIt) {
  const Scenario ideal = load_scenario_file(kPaperScenario);
  Scenario idle = ideal;
  idle.uncertainty.speed_limit_mps = 1e6;
  ASSERT_TRUE(idle.uncertainty.active(idle.simulation.dt_s));
  const SimulationRecord a = simulate(ideal, 60.0);
  const SimulationRecord b = simulate(idle, 60.0);
  EXPECT_TRUE(same_bits(a.poses, b.poses));
  EXPECT_TRUE(same_bits(a.goal, b.goal));
  EXPECT_TRUE(same_bits(a.covered_fraction, b.covered_fraction));
  EXPECT_TRUE(same_bits(b.sensed_covered_fraction, b.covered_fraction));
  EXPECT_TRUE(same_bits(b.measured_poses, b.poses));
  EXPECT_EQ(b.stale_estimate_steps, 0);
  EXPECT_TRUE(a.measured_poses.empty());
}

Scenario noisy_paper_scenario(std::uint64_t seed) {
  Scenario s = load_scenario_file(kPaperScenario);
  s.uncertainty.seed = seed;
  s.uncertainty.mocap_rate_hz = 100.0;
  s.uncertainty.position_noise_m = 0.02;
  s.uncertainty.heading_noise_rad = 0.02;
  s.uncertainty.dropout_probability = 0.05;
  s.uncertainty.latency_frames = 2;
  s.uncertainty.speed_scale_noise = 0.05;
  return s;
}

TEST(SimulatorUnderUncertainty, IsDeterministicPerSeed) {
  const SimulationRecord a = simulate(noisy_paper_scenario(1), 40.0);
  const SimulationRecord b = simulate(noisy_paper_scenario(1), 40.0);
  const SimulationRecord c = simulate(noisy_paper_scenario(2), 40.0);
  EXPECT_TRUE(same_bits(a.poses, b.poses));
  EXPECT_TRUE(same_bits(a.measured_poses, b.measured_poses));
  EXPECT_TRUE(same_bits(a.covered_fraction, b.covered_fraction));
  EXPECT_FALSE(same_bits(a.poses, c.poses));
  // One record per control step; the measurements differ from the truth by about the noise.
  ASSERT_EQ(a.samples, 401);
  ASSERT_EQ(a.measured_poses.size(), a.poses.size());
  double worst = 0.0;
  for (size_t k = 0; k < a.poses.size(); k += 3) {
    worst = std::max(worst, std::hypot(a.poses[k] - a.measured_poses[k], a.poses[k + 1] - a.measured_poses[k + 1]));
  }
  EXPECT_GT(worst, 0.0);
  EXPECT_LT(worst, 0.5);  // a held estimate lags at most the timeout's travel plus a few noise deviations
}

TEST(SimulatorUnderUncertainty, EndsOnTheTrueMap) {
  Scenario s = noisy_paper_scenario(5);
  s.uncertainty.position_noise_m = 0.05;
  s.controller.progress = Progress::kReach;  // a law that finishes (docs/progress.md): the run reaches full coverage
  const SimulationRecord dut = simulate(s, 500.0);
  ASSERT_GE(dut.coverage_time_s, 0.0) << "covered " << dut.covered_fraction_final;
  EXPECT_EQ(dut.covered_fraction.back(), 1.0);
  // Full coverage is taken on the truth, at the first sample where it is complete.
  const auto first_full = std::find(dut.covered_fraction.begin(), dut.covered_fraction.end(), 1.0);
  EXPECT_DOUBLE_EQ(dut.t[static_cast<size_t>(first_full - dut.covered_fraction.begin())], dut.coverage_time_s);
  // What the robots sensed where they believed they were is another map.
  EXPECT_FALSE(same_bits(dut.sensed_covered_fraction, dut.covered_fraction));
}

TEST(SimulatorUnderUncertainty, RobotsStopWhenMotionCaptureLosesThem) {
  Scenario s = load_scenario_file(kPaperScenario);
  s.uncertainty.mocap_rate_hz = 100.0;
  s.uncertainty.dropout_probability = 0.999999;  // lost from frame 1 on
  s.uncertainty.estimate_timeout_s = 0.3;
  s.simulation.record_robot_maps = true;
  const SimulationRecord dut = simulate(s, 5.0);
  const size_t n = 3;
  // Steps 0..3 act on estimates at most 0.3 s old (frames 0..30); from step 4 on every robot is stopped.
  for (int k = 0; k + 1 < dut.samples; ++k) {
    for (size_t i = 0; i < n; ++i) {
      EXPECT_EQ(dut.acting[static_cast<size_t>(k) * n + i], k <= 3) << "step " << k;
    }
  }
  const std::vector<double> at4(dut.poses.begin() + 4 * 9, dut.poses.begin() + 5 * 9);
  const std::vector<double> last(dut.poses.end() - 9, dut.poses.end());
  EXPECT_TRUE(same_bits(at4, last));
  EXPECT_EQ(dut.stale_estimate_steps, static_cast<std::int64_t>(n) * (dut.samples - 1 - 4));
  // Untracked robots credit nothing, stopped or not: the sensed map holds frame 0's credit only; the truth keeps
  // integrating where they are (and covers the cells under them: 1 s of S at the peak M = 1 reaches C* = 1).
  for (const GridValues& map : dut.final_maps) {
    EXPECT_GT(map.maxCoeff(), 0.0);
    EXPECT_LE(map.maxCoeff(), 0.01 * s.robots[0].sensing_peak + 1e-12);  // one frame of h = 0.01 s at the peak
  }
  EXPECT_EQ(dut.sensed_covered_fraction.back(), 0.0);
  EXPECT_GT(dut.covered_fraction.back(), 0.0);
}

// A robot in real time drives straight at an obstacle. Each command is computed from an estimate `age_s` old and
// stays on the wheels for the drive's whole command timeout `hold_s` (the next command is late every time):
// the worst case copulacov-robot allows for. Returns the least true distance to the obstacle's centre.
double least_distance_driving_at_obstacle(const Scenario& scenario, double age_s, double hold_s, double allowance_m) {
  const SafetyFilter filter(scenario);
  const double k = scenario.robots[0].speed_gain_mps;
  const double h = scenario.simulation.dt_s / 20.0;
  const Vector2d obstacle = scenario.obstacles[0].position_m;
  std::vector<Pose> history{Pose{scenario.robots[0].position_m, scenario.robots[0].heading_rad}};  // true, every h
  double least = (history.back().position_m - obstacle).norm();
  const auto steps = [&](double s) { return static_cast<size_t>(std::lround(s / h)); };
  while (static_cast<double>(history.size()) * h < 3.0) {
    const size_t now = history.size() - 1;
    const Pose estimate = history[now >= steps(age_s) ? now - steps(age_s) : 0];
    ControlOutput out;
    out.u1_mps = k;
    filter.apply(0, estimate, {estimate.position_m}, &out, nullptr, allowance_m);
    for (size_t f = 0; f < steps(hold_s); ++f) {
      Pose p = history.back();
      p.position_m += out.u1_mps * h * Vector2d(std::cos(p.heading_rad), std::sin(p.heading_rad));
      p.heading_rad += out.u2_radps * h;
      history.push_back(p);
      least = std::min(least, (p.position_m - obstacle).norm());
    }
  }
  return least;
}

TEST(RealtimeAllowance, KeepsALateCommandFromAStaleEstimateOutOfTheAvoidanceRegion) {
  Scenario scenario = parse_scenario(kOneRobot + R"(
[[obstacles]]
position_m = [3.0, 2.0]
avoidance_radius_m = 0.25
detection_radius_m = 0.5
)",
                                     "one_robot_and_an_obstacle.toml");
  scenario.simulation.dt_s = 0.01;
  scenario.robots[0].speed_gain_mps = 0.7;  // Experiment 1's k: 7 mm a step
  const double r = scenario.obstacles[0].avoidance_radius_m;
  for (const double age_s : {0.0, 0.01, 0.05}) {
    for (const double hold_s : {0.01, 0.02, 0.05}) {
      const double allowance = realtime_allowance_m(scenario, 0, age_s, hold_s);
      EXPECT_GE(least_distance_driving_at_obstacle(scenario, age_s, hold_s, allowance), r)
          << "age " << age_s << " s, hold " << hold_s << " s, allowance " << allowance << " m";
      if (age_s + hold_s > scenario.simulation.dt_s) {
        // Without the allowance the same robot enters: the stale estimate and the late command are real.
        EXPECT_LT(least_distance_driving_at_obstacle(scenario, age_s, hold_s, 0.0), r)
            << "age " << age_s << " s, hold " << hold_s << " s";
      }
    }
  }
  // Fresh estimates and commands replaced every dt need nothing beyond the margin.
  EXPECT_EQ(realtime_allowance_m(scenario, 0, 0.0, scenario.simulation.dt_s), 0.0);
  // The scenario's modelled noise adds to the real-time terms.
  Scenario noisy = scenario;
  noisy.uncertainty.position_noise_m = 0.002;
  EXPECT_GT(realtime_allowance_m(noisy, 0, 0.01, 0.02), realtime_allowance_m(scenario, 0, 0.01, 0.02));
}

// The credited model is a lower bound of the true sensing: for every true position and every measurement within
// δ of it, each cell's credited increment at the measurement is at most the true increment (both quantized as
// every map adds them). The nominal model at the same measurements exceeds the truth somewhere.
TEST(SensingCredit, NeverExceedsWhatTheRobotTrulySensedWithinTheBound) {
  Scenario s = load_scenario_file(kPaperScenario, {"uncertainty.profile=optitrack_lab"});
  s.uncertainty.position_noise_m = 0.02;  // δ = 8.5 cm, larger than a cell, so the bound is exercised
  const double delta = sensing_credit_allowance_m(s);
  ASSERT_NEAR(delta, 3.0 * std::sqrt(2.0) * 0.02, 1e-15);
  const SensorModel truth = sensor_models(s)[0];
  const SensorModel credited = credited_sensor_models(s)[0];
  EXPECT_NEAR(credited.radius_m, truth.radius_m - delta, 1e-12);
  const GridGeometry& grid = s.domain.grid;
  const CoverageArithmetic arithmetic(s.domain.c_star);
  auto increments = [&](const Vector2d& at, const SensorModel& sensor) {
    std::vector<double> v(static_cast<size_t>(grid.cells()), 0.0);
    arithmetic.for_each_increment(grid, at, sensor, 0.01,
                                  [&](int cell, double x) { v[static_cast<size_t>(cell)] = x; });
    return v;
  };
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> where(1.0, 9.0), angle(0.0, 6.283185307179586), unit(0.0, 1.0);
  int nominal_ahead = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Vector2d at(where(rng), where(rng));
    const double a = angle(rng);
    const Vector2d measured = at + delta * std::sqrt(unit(rng)) * Vector2d(std::cos(a), std::sin(a));
    const std::vector<double> sensed = increments(at, truth);
    const std::vector<double> bound = increments(measured, credited);
    const std::vector<double> nominal = increments(measured, truth);
    for (size_t c = 0; c < sensed.size(); ++c) {
      ASSERT_LE(bound[c], sensed[c]) << "trial " << trial << " cell " << c;
      if (nominal[c] > sensed[c]) ++nominal_ahead;
    }
  }
  EXPECT_GT(nominal_ahead, 0);
}

// A Table 3 run under the optitrack_lab profile (trial 11 of sweeps/paper_table3_testbed.toml, run 0) that ended
// a cell short of C* on the true map while every robot's map was complete, when the robots credited dt·S once
// per control step at the step's estimate, held through dropouts. Crediting each tracked frame with the bounded
// model, the union of the robots' maps never exceeds the truth, the cells the robots call covered are truly
// covered at any moment, and the run finishes.
TEST(SensingCredit, CellsTheRobotsCallCoveredAreTrulyCovered) {
  const std::vector<std::string> run = {"uncertainty.profile=optitrack_lab",
                                        "uncertainty.seed=8226819957092644655",
                                        "robot_defaults.indifference=[0.01, 0.01, 0.01, 0.9]",
                                        "robot_defaults.delta=1.0",
                                        "controller.progress=reach",
                                        "simulation.t_max_s=500"};
  const SimulationRecord bounded = simulate(load_scenario_file(kPaperScenario, run), 500.0);
  EXPECT_GT(bounded.coverage_time_s, 0.0);
  EXPECT_EQ(bounded.covered_fraction.back(), 1.0);
  for (size_t k = 0; k < bounded.covered_fraction.size(); ++k) {
    ASSERT_LE(bounded.sensed_covered_fraction[k], bounded.covered_fraction[k]) << "sample " << k;
  }
  // Cell by cell, midway: every cell some robot's map calls covered is truly covered.
  Scenario midway = load_scenario_file(kPaperScenario, run);
  midway.simulation.record_robot_maps = true;
  const SimulationRecord mid = simulate(midway, 60.0);
  ASSERT_LT(mid.covered_fraction.back(), 1.0);
  const double c_star = midway.domain.c_star;
  int called_covered = 0;
  for (const GridValues& map : mid.final_maps) {
    for (Eigen::Index c = 0; c < map.size(); ++c) {
      if (map.data()[c] < c_star) continue;
      ++called_covered;
      ASSERT_GE(mid.final_union.data()[c], c_star) << "cell " << c;
    }
  }
  EXPECT_GT(called_covered, 1000);
}

}  // namespace
}  // namespace copulacov
