// Property tests of map fusion over messages (SPEC §4 [R11]): RobotAgent::merge of MapSync messages that are
// lost, duplicated, reordered and relayed over several paths. Against the definitions: every layer L[i,k] a
// robot holds must be exactly robot k's own cumulative sensing after some number of its steps (a version it
// was sent, never a sum of copies), Q_i = Σ_k L[i,k], and merging must be commutative, associative and
// idempotent. Robot k's own layer per step is accumulated here independently with add_sensing (28).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "copulacov/robot_agent.hpp"
#include "copulacov/scenario_loader.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::uniform;
using testing::uniform_int;

const std::vector<unsigned> kSeeds{5u, 6u, 7u};
constexpr double kDt = 0.1;

Scenario team_scenario() {
  // The paper's three robots on a smaller grid with a larger sensing radius, so layers overlap a lot.
  return load_scenario_file(std::string(COPULACOV_SOURCE_DIR) + "/scenarios/paper_simulation.toml",
                            {"domain.grid_points=[41, 41]", "robot_defaults.sensing_radius_m=1.5"});
}

// Robot k's own layer after s steps: snapshots[k][s].
struct OwnHistory {
  std::vector<std::vector<GridValues>> snapshots;
  OwnHistory(const Scenario& scenario) {
    const GridGeometry& g = scenario.domain.grid;
    snapshots.assign(scenario.robots.size(), {GridValues::Zero(g.nx, g.ny)});
  }
  void sense(const Scenario& scenario, int k, const Vector2d& position) {
    GridValues next = snapshots[static_cast<size_t>(k)].back();
    const RobotConfig& r = scenario.robots[static_cast<size_t>(k)];
    add_sensing(scenario.domain.grid, next, position, r.sensing_peak, r.sensing_radius_m, kDt);
    snapshots[static_cast<size_t>(k)].push_back(next);
  }
};

int count_uncovered(const GridValues& q, double c_star) {
  int n = 0;
  for (Eigen::Index c = 0; c < q.size(); ++c) n += q.data()[c] < c_star;
  return n;
}

// The definitions of SPEC §4 for one robot: each layer is its owner's layer at the held version, Q is the
// sum of the layers, and the map's error and uncovered count are those of Q.
void expect_matches_definitions(const RobotAgent& dut, const OwnHistory& history, const Scenario& scenario,
                                const std::string& when) {
  const RobotMaps& maps = dut.maps();
  const GridGeometry& g = scenario.domain.grid;
  GridValues q = GridValues::Zero(g.nx, g.ny);
  for (int k = 0; k < maps.robots(); ++k) {
    const std::int64_t version = maps.version(k);
    const auto& own = history.snapshots[static_cast<size_t>(k)];
    ASSERT_GE(version, 0) << when;
    ASSERT_LT(version, static_cast<std::int64_t>(own.size())) << when << ": layer " << k << " from the future";
    // Stored values are rounded to multiples of q ≈ 2⁻⁴⁰ C* and saturate at C* (CoverageArithmetic): compare
    // with the plain sums saturated alike, within the rounding of a few hundred increments.
    const double cap = maps.arithmetic().cap();
    const double gap = (maps.layer(k) - own[static_cast<size_t>(version)].cwiseMin(cap)).cwiseAbs().maxCoeff();
    EXPECT_LT(gap, 1e-9) << when << ": robot " << dut.self() << " layer " << k << " is not robot " << k
                         << "'s own layer at version " << version;
    q += own[static_cast<size_t>(version)];
  }
  EXPECT_LT((maps.map().values() - q.cwiseMin(maps.arithmetic().cap())).cwiseAbs().maxCoeff(), 1e-9)
      << when << ": Q_" << dut.self();
  EXPECT_EQ(maps.map().uncovered_cells(), count_uncovered(maps.map().values(), scenario.domain.c_star)) << when;
  const double e = coverage_error(g, maps.map().values(), scenario.domain.c_star);
  EXPECT_NEAR(maps.map().error(), e, 1e-9 * initial_coverage_error(g, scenario.domain.c_star)) << when;
}

void expect_same_maps(const RobotAgent& a, const RobotAgent& b, const std::string& what) {
  for (int k = 0; k < a.maps().robots(); ++k) {
    EXPECT_EQ(a.maps().version(k), b.maps().version(k)) << what << ": version of layer " << k;
    EXPECT_TRUE(a.maps().layer(k) == b.maps().layer(k)) << what << ": layer " << k;
  }
  EXPECT_TRUE(a.maps().map().values() == b.maps().map().values()) << what << ": Q";
  EXPECT_EQ(a.maps().map().error(), b.maps().map().error()) << what << ": error";
  EXPECT_EQ(a.maps().map().uncovered_cells(), b.maps().map().uncovered_cells()) << what;
}

Vector2d random_position(std::mt19937& rng) { return {uniform(rng, -0.5, 10.5), uniform(rng, -0.5, 10.5)}; }

TEST(FusionProperties, LossyDuplicatingReorderingNetworkKeepsEveryLayerAVersionOfItsOwner) {
  const Scenario scenario = team_scenario();
  const int n = static_cast<int>(scenario.robots.size());
  for (unsigned seed : kSeeds) {
    std::mt19937 rng(seed);
    std::vector<RobotAgent> agents;
    for (int i = 0; i < n; ++i) agents.emplace_back(scenario, i);
    OwnHistory history(scenario);
    // Old messages that may still arrive, late and repeated, with the robots each was addressed to. A message
    // carries the cells its addressees lack by their digests, and anybody may overhear it: a receiver that
    // holds less than a layer's base version merges the cells but keeps its version.
    std::vector<std::pair<MapSync, std::vector<int>>> in_flight;
    long changed_cells = 0;
    int merges = 0;
    for (int step = 0; step < 60; ++step) {
      for (int k = 0; k < n; ++k) {
        if (uniform_int(rng, 0, 4) == 0) continue;  // a robot that skipped a step
        const Vector2d p = random_position(rng);
        agents[static_cast<size_t>(k)].sense(p, kDt);
        history.sense(scenario, k, p);
      }
      for (int i = 0; i < n; ++i) {
        std::vector<int> neighbours;
        for (int j = 0; j < n; ++j) {
          if (j != i && uniform_int(rng, 0, 2) != 0) neighbours.push_back(j);
        }
        in_flight.emplace_back(agents[static_cast<size_t>(i)].make_sync(neighbours, step, 0), neighbours);
      }
      // Deliver a random selection of everything ever sent: new and stale, some twice.
      const int deliveries = uniform_int(rng, 0, 3 * n);
      for (int d = 0; d < deliveries; ++d) {
        const size_t pick =
            uniform_int(rng, 0, 2) == 0
                ? static_cast<size_t>(uniform_int(rng, 0, static_cast<int>(in_flight.size()) - 1))
                : in_flight.size() - 1 -
                      static_cast<size_t>(uniform_int(rng, 0, std::min(n, static_cast<int>(in_flight.size())) - 1));
        const auto& [message, addressees] = in_flight[pick];
        if (addressees.empty()) continue;
        int receiver = addressees[static_cast<size_t>(uniform_int(rng, 0, static_cast<int>(addressees.size()) - 1))];
        if (uniform_int(rng, 0, 2) == 0) {  // overheard by a robot it was not meant for
          receiver = (message.sender + uniform_int(rng, 1, n - 1)) % n;
        }
        RobotAgent& dut = agents[static_cast<size_t>(receiver)];
        const GridValues before = dut.maps().map().values();
        changed_cells += dut.merge(message);
        ++merges;
        EXPECT_TRUE((dut.maps().map().values().array() >= before.array()).all()) << "a merge lowered Q";
        const RobotAgent once = dut;
        EXPECT_EQ(dut.merge(message), 0) << "merging the same message again changed cells";
        expect_same_maps(dut, once, "idempotence");
      }
      for (int i = 0; i < n; ++i) {
        expect_matches_definitions(agents[static_cast<size_t>(i)], history, scenario,
                                   "seed " + std::to_string(seed) + " step " + std::to_string(step));
      }
      if (::testing::Test::HasFailure()) return;
      if (in_flight.size() > 40) in_flight.erase(in_flight.begin(), in_flight.begin() + 10);
    }
    EXPECT_GT(merges, 150) << "seed " << seed;
    EXPECT_GT(changed_cells, 1000) << "seed " << seed;
  }
}

TEST(FusionProperties, MergingIsCommutativeAssociativeAndNeverDoubleCounts) {
  const Scenario scenario = team_scenario();
  const int n = static_cast<int>(scenario.robots.size());
  ASSERT_EQ(n, 3);
  for (unsigned seed : kSeeds) {
    std::mt19937 rng(seed + 50);
    for (int trial = 0; trial < 8; ++trial) {
      // Three robots with independent, overlapping histories; A and B have also heard of each other.
      std::vector<RobotAgent> agents;
      OwnHistory history(scenario);
      for (int i = 0; i < n; ++i) agents.emplace_back(scenario, i);
      for (int s = 0; s < 12; ++s) {
        for (int k = 0; k < n; ++k) {
          const Vector2d p = s == 0 ? Vector2d(5.0, 5.0) : random_position(rng);  // all sense (5, 5) once
          agents[static_cast<size_t>(k)].sense(p, kDt);
          history.sense(scenario, k, p);
        }
        if (s == 6) agents[1].merge(agents[0].make_sync({1}, -1, -1));  // B holds an older copy of A's layer
      }
      RobotAgent& a = agents[0];
      RobotAgent& b = agents[1];
      const RobotAgent c = agents[2];
      const MapSync from_a = a.make_sync({1, 2}, -1, -1);
      const MapSync from_b = b.make_sync({0, 2}, -1, -1);
      SCOPED_TRACE(::testing::Message() << "seed " << seed << " trial " << trial);

      // Commutative: C ⊔ A ⊔ B = C ⊔ B ⊔ A, with repeats anywhere.
      RobotAgent ab = c, ba = c;
      ab.merge(from_a);
      ab.merge(from_b);
      ba.merge(from_b);
      ba.merge(from_a);
      ba.merge(from_b);
      expect_same_maps(ab, ba, "commutativity");

      // Associative: (C ⊔ A) ⊔ B = C ⊔ (B ⊔ A): B relays A's layer, so C gets it directly and via B.
      RobotAgent relay = b;
      relay.merge(from_a);
      const MapSync from_relay = relay.make_sync({2}, -1, -1);
      RobotAgent via_relay = c;
      via_relay.merge(from_relay);
      expect_same_maps(ab, via_relay, "associativity");
      RobotAgent both_paths = c;
      both_paths.merge(from_a);
      both_paths.merge(from_relay);
      both_paths.merge(from_a);
      expect_same_maps(ab, both_paths, "direct and relayed copies of the same layer");

      // Never double counts: every layer is a version of its owner's layer and Q is their sum.
      for (const RobotAgent* dut : {&ab, &ba, &via_relay, &both_paths, &relay}) {
        expect_matches_definitions(*dut, history, scenario, "after merging");
      }
      // C ends with everybody's current layer: Q_C is the team's union.
      GridValues union_values = GridValues::Zero(scenario.domain.grid.nx, scenario.domain.grid.ny);
      for (int k = 0; k < n; ++k) union_values += history.snapshots[static_cast<size_t>(k)].back();
      const double cap = ab.maps().arithmetic().cap();
      EXPECT_LT((ab.maps().map().values() - union_values.cwiseMin(cap)).cwiseAbs().maxCoeff(), 1e-9);
      if (::testing::Test::HasFailure()) return;
    }
  }
}

}  // namespace
}  // namespace copulacov
