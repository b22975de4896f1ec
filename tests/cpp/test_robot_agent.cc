// The distributed robot (RobotAgent) against the in-process simulator: with lockstep relay rounds and no
// loss, a team of agents exchanging MapSync messages must take exactly the simulator's steps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/robot_agent.hpp"
#include "copulacov/scenario_loader.hpp"
#include "copulacov/simulator.hpp"

namespace copulacov {
namespace {

Scenario load(const std::string& name, std::vector<std::string> overrides = {}) {
  return load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/" + name, overrides);
}

// Runs agents the way the lockstep nodes do: control and own sensing at t, motion, then the relay rounds
// of map sync over the link graph at t + dt. `drop` loses that share of messages (then extra rounds repair).
std::vector<std::vector<Pose>> run_agents(const Scenario& scenario, int steps, double drop = 0.0, int extra_rounds = 0,
                                          std::vector<RobotAgent>* out = nullptr, int* most_rounds = nullptr) {
  const int n = static_cast<int>(scenario.robots.size());
  std::vector<RobotAgent> agents;
  std::vector<Pose> poses;
  for (int i = 0; i < n; ++i) {
    agents.emplace_back(scenario, i);
    poses.push_back({scenario.robots[static_cast<size_t>(i)].position_m,
                     wrap_to_two_pi(scenario.robots[static_cast<size_t>(i)].heading_rad)});
  }
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  std::vector<std::vector<Pose>> trajectory{poses};
  for (int s = 0; s < steps; ++s) {
    std::vector<ControlOutput> outputs;
    for (int i = 0; i < n; ++i) outputs.push_back(agents[static_cast<size_t>(i)].control(poses));
    for (int i = 0; i < n; ++i)
      agents[static_cast<size_t>(i)].sense(poses[static_cast<size_t>(i)].position_m, scenario.simulation.dt_s);
    for (int i = 0; i < n; ++i) {
      poses[static_cast<size_t>(i)] =
          unicycle_step(poses[static_cast<size_t>(i)], outputs[static_cast<size_t>(i)].u1_mps,
                        outputs[static_cast<size_t>(i)].u2_radps, scenario.simulation.dt_s);
    }
    std::vector<Vector2d> positions;
    for (const Pose& p : poses) positions.push_back(p.position_m);
    std::vector<SharingView> views;
    int rounds = 0;
    for (int i = 0; i < n; ++i) {
      views.push_back(agents[static_cast<size_t>(i)].sharing(positions));
      rounds = std::max(rounds, views.back().rounds);
    }
    if (most_rounds) *most_rounds = std::max(*most_rounds, rounds);
    for (int r = 1; r <= rounds + extra_rounds; ++r) {
      std::vector<MapSync> messages;
      for (int i = 0; i < n; ++i)
        messages.push_back(agents[static_cast<size_t>(i)].make_sync(views[static_cast<size_t>(i)].neighbours, s, r));
      for (int i = 0; i < n; ++i) {
        for (int j : views[static_cast<size_t>(i)].neighbours) {
          if (drop > 0.0 && coin(rng) < drop) continue;
          agents[static_cast<size_t>(i)].merge(messages[static_cast<size_t>(j)]);
        }
      }
    }
    trajectory.push_back(poses);
  }
  if (out) *out = agents;
  return trajectory;
}

// Returns the most relay rounds any step needed.
int expect_same_trajectory(const Scenario& scenario, int steps) {
  Simulator dut(scenario);
  std::vector<std::vector<Pose>> expected{dut.poses()};
  for (int s = 0; s < steps; ++s) {
    dut.step();
    expected.push_back(dut.poses());
  }
  int most_rounds = 0;
  const auto got = run_agents(scenario, steps, 0.0, 0, nullptr, &most_rounds);
  for (int s = 0; s <= steps; ++s) {
    for (size_t i = 0; i < got[static_cast<size_t>(s)].size(); ++i) {
      const Pose& a = got[static_cast<size_t>(s)][i];
      const Pose& b = expected[static_cast<size_t>(s)][i];
      EXPECT_TRUE(a.position_m == b.position_m && a.heading_rad == b.heading_rad) << "step " << s << " robot " << i;
      if (!(a.position_m == b.position_m && a.heading_rad == b.heading_rad)) return most_rounds;
    }
  }
  return most_rounds;
}

TEST(RobotAgent, LockstepAgentsReproduceTheSimulatorExactly) {
  expect_same_trajectory(load("paper_simulation.toml"), 1500);
}

TEST(RobotAgent, MultiHopRelayReproducesTheSimulator) {
  // A short communication radius makes chains: merges need several relay rounds.
  EXPECT_GE(expect_same_trajectory(load("experiment2.toml", {"robot_defaults.communication_radius_m=1.6"}), 1500), 2);
}

TEST(RobotAgent, ProximityFromMomentsReproducesTheSimulator) {
  // The moments change the last bits of (23); nodes and simulator build the same TeamState, so they agree.
  expect_same_trajectory(
      load("experiment2.toml", {"controller.proximity_sum=moments", "robot_defaults.communication_radius_m=1.6"}), 600);
}

TEST(RobotAgent, OtherSharingOptionsReproduceTheSimulator) {
  for (const char* option : {"all", "global", "none"}) {
    SCOPED_TRACE(option);
    expect_same_trajectory(load("paper_simulation.toml", {std::string("simulation.map_sharing=") + option}), 400);
  }
}

TEST(RobotAgent, LostMessagesAreRepairedByLaterRounds) {
  const Scenario scenario = load("paper_simulation.toml", {"simulation.map_sharing=all"});
  std::vector<RobotAgent> agents;
  run_agents(scenario, 300, /*drop=*/0.3, /*extra_rounds=*/8, &agents);
  // Everybody ends with everybody's layers (the team stays in one group here).
  for (const RobotAgent& a : agents) {
    for (const RobotAgent& b : agents) {
      for (int k = 0; k < a.maps().robots(); ++k) {
        EXPECT_EQ(a.maps().layer(k), b.maps().layer(k));
      }
    }
  }
}

TEST(RobotAgent, OverheardPartialUpdateKeepsAskingForTheRest) {
  // Robot 0 updates robot 1 (who already holds most of layer 0) and robot 2 overhears it although robot 0
  // sent only what robot 1 lacked: robot 2 must not take the new version, or it would never get the rest.
  const Scenario scenario = load("paper_simulation.toml", {"simulation.map_sharing=all"});
  RobotAgent sender(scenario, 0), partner(scenario, 1), bystander(scenario, 2);
  Vector2d at = scenario.robots[0].position_m;
  for (int step = 0; step < 20; ++step) {
    sender.sense(at, 0.1);
    at += Vector2d(0.05, 0.0);
    if (step == 9) partner.merge(sender.make_sync({1}, -1, -1));  // partner holds version 10
    if (step == 9) sender.merge(partner.make_sync({}, -1, -1));   // and sender hears partner's digest
  }
  const MapSync partial = sender.make_sync({1}, -1, -1);  // steps 11..20 only, for the partner
  ASSERT_EQ(partial.layers.size(), 1u);
  EXPECT_EQ(partial.layers[0].base_version, 10);
  partner.merge(partial);
  bystander.merge(partial);
  EXPECT_EQ(partner.maps().version(0), 20);
  EXPECT_EQ(partner.maps().layer(0), sender.maps().layer(0));
  EXPECT_EQ(bystander.maps().version(0), 0) << "took the version of an update it could not complete";
  // The bystander's digest shows version 0, so the next message for it carries everything.
  sender.merge(bystander.make_sync({}, -1, -1));
  bystander.merge(sender.make_sync({2}, -1, -1));
  EXPECT_EQ(bystander.maps().version(0), 20);
  EXPECT_EQ(bystander.maps().layer(0), sender.maps().layer(0));
}

TEST(RobotAgent, MalformedMessagesAreRejectedWithoutChangingTheMaps) {
  const Scenario scenario = load("paper_simulation.toml");
  RobotAgent dut(scenario, 0);
  RobotAgent peer(scenario, 1);
  peer.sense({5.0, 5.0}, 0.1);
  const MapSync good = peer.make_sync({0}, -1, -1);
  ASSERT_EQ(good.layers.size(), 1u);
  auto mutate = [&](auto change) {
    MapSync m = good;
    change(m);
    EXPECT_THROW(dut.merge(m), InputError);
    EXPECT_EQ(dut.maps().map().uncovered_cells(), scenario.domain.grid.cells());
  };
  mutate([](MapSync& m) { m.sender = 7; });
  mutate([](MapSync& m) { m.grid_nx = 5; });
  mutate([](MapSync& m) { m.versions.pop_back(); });
  mutate([](MapSync& m) { m.layers[0].id = -1; });
  mutate([](MapSync& m) { m.layers[0].cells.back() = 1 << 30; });
  mutate([](MapSync& m) { m.layers[0].values.back() = std::nan(""); });
  mutate([](MapSync& m) { m.layers[0].values.pop_back(); });
  EXPECT_GT(dut.merge(good), 0);
  EXPECT_EQ(dut.maps().layer(1), peer.maps().layer(1));
  EXPECT_EQ(dut.merge(good), 0);  // idempotent
}

TEST(RobotAgent, RestartedRobotRecoversItsLayerFromPeers) {
  const Scenario scenario = load("paper_simulation.toml", {"simulation.map_sharing=all"});
  RobotAgent original(scenario, 0);
  RobotAgent peer(scenario, 1);
  for (int s = 0; s < 20; ++s) original.sense({5.0 + 0.1 * s, 5.0}, 0.1);
  peer.merge(original.make_sync({1}, -1, -1));
  RobotAgent restarted(scenario, 0);             // a new process: empty maps
  peer.merge(restarted.make_sync({1}, -1, -1));  // its digest shows the loss
  restarted.merge(peer.make_sync({0}, -1, -1));
  EXPECT_EQ(restarted.maps().layer(0), original.maps().layer(0));
}

// Agents are values: a copy (a checkpoint, a branch of a what-if run) owns its maps, so sensing in one leaves
// the other's maps as they were, and assigning a copy back restores them.
TEST(RobotAgent, ACopyHasMapsOfItsOwn) {
  const Scenario scenario = load("paper_simulation.toml");
  RobotAgent agent(scenario, 0);
  agent.sense({5.0, 5.0}, 0.1);
  const RobotAgent checkpoint = agent;
  const GridValues before = checkpoint.maps().layer(0);
  agent.sense({5.2, 5.0}, 0.1);
  EXPECT_EQ(checkpoint.maps().layer(0), before);
  EXPECT_NE(agent.maps().layer(0), before);
  EXPECT_EQ(checkpoint.maps().version(0), 1);
  EXPECT_EQ(agent.maps().version(0), 2);
  agent = checkpoint;
  EXPECT_EQ(agent.maps().layer(0), before);
  RobotAgent moved = std::move(agent);
  EXPECT_EQ(moved.maps().layer(0), before);
}

// The ROS bridge's fused map: an observer fed every robot's sensing reports in order holds the robots' fused
// map to the last bit; after a lost report it follows map-sync cells and still ends exact.
TEST(UnionObserver, InOrderReportsRebuildTheFusedMapExactly) {
  const Scenario scenario = load("experiment1.toml", {"simulation.map_sharing=all"});
  const int steps = 40;
  std::vector<RobotAgent> agents;
  const auto trajectory = run_agents(scenario, steps, 0.0, 0, &agents);
  UnionObserver dut(scenario);
  for (int s = 0; s < steps; ++s) {
    for (int k = 0; k < dut.robots(); ++k) {
      EXPECT_EQ(dut.observe_sensing(k, s, trajectory[static_cast<size_t>(s)][static_cast<size_t>(k)].position_m,
                                    scenario.simulation.dt_s),
                UnionObserver::Step::kApplied);
    }
  }
  // Every agent merged everything (map_sharing = all): its Q is the union, and so is the observer's.
  EXPECT_EQ(dut.map().values(), agents[0].maps().map().values());
  EXPECT_GT(dut.map().values().maxCoeff(), 0.0);
  EXPECT_EQ(dut.map().uncovered_cells(), agents[2].maps().map().uncovered_cells());
  // A repeated report changes nothing.
  EXPECT_EQ(dut.observe_sensing(1, 3, {2.0, 2.0}, 0.1), UnionObserver::Step::kRepeated);
  EXPECT_EQ(dut.map().values(), agents[0].maps().map().values());
}

TEST(UnionObserver, AMissedReportSwitchesTheLayerToMapSyncCells) {
  const Scenario scenario = load("experiment1.toml", {"simulation.map_sharing=all"});
  RobotAgent robot(scenario, 1);
  UnionObserver dut(scenario);
  const double dt = scenario.simulation.dt_s;
  for (int s = 0; s < 10; ++s) {
    const Vector2d at(1.0 + 0.05 * s, 2.0);
    robot.sense(at, dt);
    if (s == 4) continue;  // lost
    const auto step = dut.observe_sensing(1, s, at, dt);
    EXPECT_EQ(step, s < 4    ? UnionObserver::Step::kApplied
                    : s == 5 ? UnionObserver::Step::kMissed
                             : UnionObserver::Step::kInexact);
  }
  EXPECT_TRUE(dut.exact(0));
  EXPECT_FALSE(dut.exact(1));
  EXPECT_NE(dut.map().values(), robot.maps().map().values());  // only steps 0..3 so far
  // The robot's next sync to a peer that never heard from it carries its whole layer.
  EXPECT_GT(dut.observe_sync(robot.make_sync({0}, -1, -1)), 0);
  EXPECT_EQ(dut.map().values(), robot.maps().map().values());
  EXPECT_EQ(dut.observe_sync(robot.make_sync({0}, -1, -1)), 0);  // idempotent
}

// With uncertainty.coverage_margin the robots cover to (1 + margin)·C*: the observer holds their sums, above C*.
TEST(UnionObserver, HoldsTheRobotsSumsAboveCStarUnderACoverageMargin) {
  const Scenario scenario =
      load("experiment1.toml", {"simulation.map_sharing=all", "uncertainty.coverage_margin=0.02"});
  RobotAgent robot(scenario, 1);
  UnionObserver exact(scenario);
  UnionObserver missed(scenario);
  const double dt = scenario.simulation.dt_s;
  for (int s = 0; s < 300; ++s) {  // 3 s in one place: the cells under the robot pass C*
    robot.sense({2.0, 2.0}, dt);
    exact.observe_sensing(1, s, {2.0, 2.0}, dt);
    if (s != 7) missed.observe_sensing(1, s, {2.0, 2.0}, dt);
  }
  ASSERT_GT(robot.maps().map().values().maxCoeff(), scenario.domain.c_star);
  EXPECT_EQ(exact.map().values(), robot.maps().map().values());
  EXPECT_GT(missed.observe_sync(robot.make_sync({0}, -1, -1)), 0);
  EXPECT_EQ(missed.map().values(), robot.maps().map().values());
}

TEST(UnionObserver, MalformedInputIsRejectedWithoutChangingTheMap) {
  const Scenario scenario = load("experiment1.toml");
  RobotAgent robot(scenario, 0);
  robot.sense({2.0, 4.5}, 0.1);
  UnionObserver dut(scenario);
  EXPECT_THROW(dut.observe_sensing(3, 0, {1.0, 1.0}, 0.1), InputError);
  EXPECT_THROW(dut.observe_sensing(-1, 0, {1.0, 1.0}, 0.1), InputError);
  EXPECT_THROW(dut.observe_sensing(0, -2, {1.0, 1.0}, 0.1), InputError);
  EXPECT_THROW(dut.observe_sensing(0, 0, {std::nan(""), 1.0}, 0.1), InputError);
  MapSync bad = robot.make_sync({1}, -1, -1);
  ASSERT_FALSE(bad.layers.empty());
  bad.layers[0].values[0] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(dut.observe_sync(bad), InputError);
  bad = robot.make_sync({1}, -1, -1);
  bad.grid_nx += 1;
  EXPECT_THROW(dut.observe_sync(bad), InputError);
  EXPECT_EQ(dut.map().uncovered_cells(), scenario.domain.grid.cells());
}

}  // namespace
}  // namespace copulacov
