// Team maps and map fusion (SPEC §4 [R11]): Q_i = Σ_k L[i,k], merging as element-wise max of copies, checked
// against an independent model that keeps every robot's own layer per step (accumulated in plain doubles with
// add_sensing) and, per robot i and layer k, the number of robot k's steps robot i has heard of; and, exactly,
// against a node's layered RobotMaps fed the same steps.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <random>
#include <unordered_set>
#include <vector>

#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/kernels/team_maps.hpp"
#include "test_helpers.hpp"

namespace copulacov {
namespace {

using testing::uniform;
using testing::uniform_int;
using Groups = std::vector<std::vector<int>>;

GridGeometry test_grid() {
  GridGeometry g;
  g.origin = {0.0, 0.0};
  g.spacing = 0.1;
  g.nx = 30;
  g.ny = 28;
  return g;
}

const std::vector<SensorModel> kSensors{{1.0, 0.3}, {1.5, 0.45}, {0.7, 0.25}, {1.0, 0.6}};
constexpr double kCStar = 1.0;
constexpr double kDt = 0.1;

// Independent model: snapshots[k][s] = robot k's own cumulative sensing after s steps; heard[i][k] = s.
class Model {
 public:
  Model(const GridGeometry& grid, int n)
      : grid_(grid),
        snapshots_(static_cast<size_t>(n), {GridValues::Zero(grid.nx, grid.ny)}),
        heard_(static_cast<size_t>(n), std::vector<std::int64_t>(static_cast<size_t>(n), 0)) {}

  void sense(const std::vector<Vector2d>& positions) {
    history_.push_back(positions);
    for (size_t k = 0; k < snapshots_.size(); ++k) {
      GridValues next = snapshots_[k].back();
      add_sensing(grid_, next, positions[k], kSensors[k].peak, kSensors[k].radius_m, kDt);
      snapshots_[k].push_back(next);
      heard_[k][k] = static_cast<std::int64_t>(snapshots_[k].size()) - 1;
    }
  }
  void share(const Groups& groups) {
    for (const auto& group : groups) {
      for (size_t k = 0; k < snapshots_.size(); ++k) {
        std::int64_t freshest = 0;
        for (int i : group) freshest = std::max(freshest, heard_[static_cast<size_t>(i)][k]);
        for (int i : group) heard_[static_cast<size_t>(i)][k] = freshest;
      }
    }
  }
  const GridValues& layer(int i, int k) const {
    return snapshots_[static_cast<size_t>(k)]
                     [static_cast<size_t>(heard_[static_cast<size_t>(i)][static_cast<size_t>(k)])];
  }
  std::int64_t heard(int i, int k) const { return heard_[static_cast<size_t>(i)][static_cast<size_t>(k)]; }
  GridValues map(int i) const {
    GridValues q = GridValues::Zero(grid_.nx, grid_.ny);
    for (int k = 0; k < robots(); ++k) q += layer(i, k);
    return q;
  }
  GridValues own(int k) const { return snapshots_[static_cast<size_t>(k)].back(); }
  GridValues union_values() const {
    GridValues q = GridValues::Zero(grid_.nx, grid_.ny);
    for (int k = 0; k < robots(); ++k) q += own(k);
    return q;
  }
  int robots() const { return static_cast<int>(snapshots_.size()); }
  // Robot i's map as a robot node would hold it: a RobotMaps whose layer k got robot k's first heard(i, k)
  // steps through add_sensing, layer by layer.
  RobotMaps node_maps(int i) const {
    RobotMaps maps(grid_, kCStar, robots());
    for (int k = 0; k < robots(); ++k) {
      for (std::int64_t s = 0; s < heard(i, k); ++s) {
        maps.add_sensing(k, history_[static_cast<size_t>(s)][static_cast<size_t>(k)], kSensors[static_cast<size_t>(k)],
                         kDt);
      }
    }
    return maps;
  }

 private:
  std::vector<std::vector<Vector2d>> history_;
  GridGeometry grid_;
  std::vector<std::vector<GridValues>> snapshots_;
  std::vector<std::vector<std::int64_t>> heard_;
};

double max_abs_diff(const GridValues& a, const GridValues& b) { return (a - b).cwiseAbs().maxCoeff(); }

// The model's plain sums saturated like stored maps (values ≥ C* only ever matter as "covered").
GridValues saturated(const GridValues& q) { return q.cwiseMin(CoverageArithmetic(kCStar).cap()); }
// Rounding of the increments to multiples of q ≈ 9e−13: a few hundred steps stay far below this.
constexpr double kQuantization = 1e-9;

int count_uncovered(const GridValues& q) {
  int n = 0;
  for (Eigen::Index c = 0; c < q.size(); ++c) n += q.data()[c] < kCStar;
  return n;
}

// Robots wander over the grid (and a little beyond its edges).
class Walkers {
 public:
  explicit Walkers(std::mt19937& rng) : rng_(rng) {
    for (int k = 0; k < 4; ++k) positions_.emplace_back(uniform(rng, 0.0, 3.0), uniform(rng, 0.0, 2.8));
  }
  const std::vector<Vector2d>& step() {
    for (auto& p : positions_) {
      p += Vector2d(uniform(rng_, -0.12, 0.12), uniform(rng_, -0.12, 0.12));
      p = p.cwiseMax(Vector2d(-0.4, -0.4)).cwiseMin(Vector2d(3.3, 3.1));
    }
    return positions_;
  }

 private:
  std::mt19937& rng_;
  std::vector<Vector2d> positions_;
};

// A random partition of the robots into groups of two or more.
Groups random_groups(std::mt19937& rng, int n) {
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  Groups groups;
  size_t at = 0;
  while (at < order.size()) {
    const size_t size = static_cast<size_t>(uniform_int(rng, 1, n));
    std::vector<int> group(order.begin() + static_cast<long>(at),
                           order.begin() + static_cast<long>(std::min(order.size(), at + size)));
    at += size;
    if (group.size() >= 2) groups.push_back(group);
  }
  return groups;
}

void expect_matches_model(const TeamMaps& dut, const Model& model, const char* when, bool against_nodes) {
  const int n = model.robots();
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(dut.version(i, k), model.heard(i, k)) << when << ": version of L[" << i << "," << k << "]";
    }
    const CoverageMap& q = dut.robot_map(i);
    EXPECT_LT(max_abs_diff(q.values(), saturated(model.map(i))), kQuantization) << when << ": Q_" << i;
    if (against_nodes) {  // the compact views give a node's Q_i to the last bit
      EXPECT_EQ(q.values(), model.node_maps(i).map().values()) << when << ": Q_" << i << " against RobotMaps";
    }
    const double e = coverage_error(dut.grid(), q.values(), kCStar);
    EXPECT_NEAR(q.error(), e, 1e-9 * e + 1e-15) << when << ": error of Q_" << i;
    EXPECT_EQ(q.uncovered_cells(), count_uncovered(q.values())) << when;
  }
  EXPECT_LT(max_abs_diff(dut.union_values(), model.union_values()), kQuantization) << when << ": union";
  EXPECT_EQ(dut.union_uncovered_cells(), count_uncovered(dut.union_values())) << when;
}

TEST(TeamMaps, RandomSharingMatchesFreshestCopyModel) {
  for (unsigned seed : {31u, 32u, 33u}) {
    std::mt19937 rng(seed);
    TeamMaps dut(test_grid(), kCStar, kSensors);
    Model model(test_grid(), 4);
    Walkers walkers(rng);
    for (int step = 0; step < 120; ++step) {
      const auto& positions = walkers.step();
      dut.sense(positions, kDt);
      model.sense(positions);
      // Long isolations (robot 3 alone for steps 20–69) as well as frequent regrouping.
      const int calls = uniform_int(rng, 0, 3);
      if (calls == 0) dut.share({});
      for (int c = 0; c < calls; ++c) {
        Groups groups = random_groups(rng, 4);
        if (step >= 20 && step < 70) {
          for (auto& g : groups) g.erase(std::remove(g.begin(), g.end(), 3), g.end());
          groups.erase(std::remove_if(groups.begin(), groups.end(), [](const auto& g) { return g.size() < 2; }),
                       groups.end());
        }
        dut.share(groups);
        model.share(groups);
      }
      EXPECT_EQ(dut.steps(), step + 1);
      expect_matches_model(dut, model, ("seed " + std::to_string(seed) + " step " + std::to_string(step)).c_str(),
                           step % 10 == 9);
      if (::testing::Test::HasFailure()) return;
    }
  }
}

TEST(TeamMaps, OneGroupGivesEveryRobotTheUnion) {
  std::mt19937 rng(34);
  TeamMaps dut(test_grid(), kCStar, kSensors);
  Model model(test_grid(), 4);
  Walkers walkers(rng);
  for (int step = 0; step < 60; ++step) {
    const auto& positions = walkers.step();
    dut.sense(positions, kDt);
    model.sense(positions);
    dut.share({{0, 1, 2, 3}});
    const GridValues expected = model.union_values();  // Σ of own layers, accumulated independently
    EXPECT_LT(max_abs_diff(dut.union_values(), expected), kQuantization);
    for (int i = 0; i < 4; ++i) {
      EXPECT_LT(max_abs_diff(dut.robot_map(i).values(), saturated(expected)), kQuantization)
          << "robot " << i << " step " << step;
      EXPECT_EQ(dut.robot_map(i).values(), saturated(dut.union_values()));  // the same exact sum
      EXPECT_EQ(dut.robot_map(i).uncovered_cells(), dut.union_uncovered_cells());
    }
  }
}

TEST(TeamMaps, NoSharingLeavesOwnSensingOnly) {
  std::mt19937 rng(35);
  TeamMaps dut(test_grid(), kCStar, kSensors);
  Model model(test_grid(), 4);
  Walkers walkers(rng);
  for (int step = 0; step < 60; ++step) {
    const auto& positions = walkers.step();
    dut.sense(positions, kDt);
    model.sense(positions);
    dut.share(sharing_groups({{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}}, MapSharing::kNone));
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(max_abs_diff(dut.robot_map(i).values(), saturated(model.own(i))), kQuantization) << "robot " << i;
    for (int k = 0; k < 4; ++k) EXPECT_EQ(dut.version(i, k), k == i ? 60 : 0);
  }
  EXPECT_EQ(dut.distinct_views(), 4);
  EXPECT_LT(max_abs_diff(dut.union_values(), model.union_values()), kQuantization);
}

// Everything one TeamMaps holds, for exact comparisons.
struct Snapshot {
  std::vector<GridValues> maps;
  std::vector<std::int64_t> versions;
  bool operator==(const Snapshot& o) const { return maps == o.maps && versions == o.versions; }
};

Snapshot snapshot(const TeamMaps& t) {
  Snapshot s;
  for (int i = 0; i < t.robots(); ++i) {
    s.maps.push_back(t.robot_map(i).values());
    for (int k = 0; k < t.robots(); ++k) {
      s.versions.push_back(t.version(i, k));
    }
  }
  return s;
}

TEST(TeamMaps, MergingIsIdempotentAndOrderIndependent) {
  std::mt19937 rng(36);
  // Four teams with identical sensing; per step they merge the same information in different ways.
  std::vector<TeamMaps> teams;
  for (int t = 0; t < 4; ++t) teams.emplace_back(test_grid(), kCStar, kSensors);
  Walkers walkers(rng);
  for (int step = 0; step < 50; ++step) {
    const auto& positions = walkers.step();
    for (auto& t : teams) t.sense(positions, kDt);
    std::vector<Groups> calls[4];  // the share() calls of each team this step
    if (step % 7 == 3) {           // now and then nobody talks
      for (auto& c : calls) c = {{}};
    } else if (step % 2 == 0) {  // two disjoint pairs, listed in either order or one after the other
      calls[0] = {{{0, 1}, {2, 3}}};
      calls[1] = {{{3, 2}, {1, 0}}};
      calls[2] = {{{2, 3}}, {{1, 0}}};
      calls[3] = {{{0, 1}, {2, 3}}, {{0, 1}, {2, 3}}};  // twice: idempotent
    } else {  // everybody, as one group or as gossip sequences with the same closure
      calls[0] = {{{0, 1, 2, 3}}};
      calls[1] = {{{3, 1, 0, 2}}};
      calls[2] = {{{3, 1}, {2, 0}}, {{0, 3}}, {{1, 2}}};
      calls[3] = {{{0, 1}}, {{1, 2}}, {{2, 3}}, {{3, 0}}, {{0, 1}}, {{0, 1, 2, 3}}, {{2, 1, 3, 0}}};
    }
    for (int t = 0; t < 4; ++t) {
      for (const Groups& g : calls[t]) teams[static_cast<size_t>(t)].share(g);
    }
    const Snapshot reference = snapshot(teams[0]);
    for (size_t t = 1; t < teams.size(); ++t) {
      EXPECT_TRUE(snapshot(teams[t]) == reference) << "team " << t << " differs at step " << step;
    }
    // Sharing the same groups again right away changes nothing.
    for (const Groups& g : calls[0]) teams[0].share(g);
    EXPECT_TRUE(snapshot(teams[0]) == reference) << "second share changed team 0 at step " << step;
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(teams[1].robot_map(i).error(), teams[0].robot_map(i).error(), 1e-12 * teams[0].robot_map(i).error());
    }
  }
}

TEST(TeamMaps, SensingFromKeptDisksIsTheSameAndStaleDisksAreNotUsed) {
  // sense() with the robots' disks (GridGeometry::make_disk, as the simulator keeps them for the coverage
  // direction) gives bit for bit the maps and union of sense() without them; a disk of another position or
  // radius, or a list of the wrong length, is not used.
  std::mt19937 rng(37);
  const GridGeometry grid = test_grid();
  TeamMaps plain(grid, kCStar, kSensors);
  TeamMaps kept(grid, kCStar, kSensors);
  std::vector<GridGeometry::Disk> disks(4);
  Walkers walkers(rng);
  for (int step = 0; step < 60; ++step) {
    const std::vector<Vector2d> positions = walkers.step();
    for (int k = 0; k < 4; ++k) {
      Vector2d at = positions[static_cast<size_t>(k)];
      double radius = kSensors[static_cast<size_t>(k)].radius_m;
      if (k == step % 5) at.x() += 0.05;       // stale: another position
      if (k == (step + 2) % 5) radius *= 1.5;  // stale: another radius
      grid.make_disk(at, radius, disks[static_cast<size_t>(k)]);
    }
    const std::vector<GridGeometry::Disk> short_list(disks.begin(), disks.begin() + 3);
    plain.sense(positions, kDt);
    kept.sense(positions, kDt, step % 9 == 4 ? &short_list : &disks);
    const Groups groups = random_groups(rng, 4);
    plain.share(groups);
    kept.share(groups);
    ASSERT_TRUE(snapshot(kept) == snapshot(plain)) << "step " << step;
    ASSERT_EQ(kept.union_values(), plain.union_values()) << "step " << step;
    ASSERT_EQ(kept.union_uncovered_cells(), plain.union_uncovered_cells()) << "step " << step;
  }
}

TEST(TeamMaps, TheUnionKeepsSummingExactlyOnceEverythingIsCovered) {
  // Past full coverage the union is still reported unsaturated (Σ_k own_k, SPEC §5), so every later step must
  // go on adding to it; views that are fully covered early (a merged group) or late (a robot alone) meet
  // unsaturated union values. Checked against plain exact sums of the same quantized increments, every step.
  GridGeometry grid;
  grid.spacing = 0.1;
  grid.nx = 13;
  grid.ny = 11;
  const CoverageArithmetic arithmetic(kCStar);
  TeamMaps dut(grid, kCStar, kSensors);
  GridValues expected = GridValues::Zero(grid.nx, grid.ny);
  std::mt19937 rng(39);
  std::vector<Vector2d> positions;
  for (int k = 0; k < 4; ++k) positions.emplace_back(uniform(rng, 0.0, 1.2), uniform(rng, 0.0, 1.0));
  int steps_with_a_covered_view = 0;
  int steps_with_every_view_covered = 0;
  for (int step = 0; step < 400; ++step) {
    for (auto& p : positions) {
      p += Vector2d(uniform(rng, -0.15, 0.15), uniform(rng, -0.15, 0.15));
      p = p.cwiseMax(Vector2d(-0.3, -0.3)).cwiseMin(Vector2d(1.5, 1.3));
    }
    dut.sense(positions, kDt);
    for (int k = 0; k < 4; ++k) {
      arithmetic.for_each_increment(grid, positions[static_cast<size_t>(k)], kSensors[static_cast<size_t>(k)], kDt,
                                    [&](int cell, double increment) { expected.data()[cell] += increment; });
    }
    // Robots 0–2 mostly together, robot 3 alone for long stretches (its view is covered last).
    if (step % 50 < 35) {
      dut.share({{0, 1, 2}});
    } else {
      dut.share({{0, 1, 2, 3}});
    }
    ASSERT_EQ(dut.union_values(), expected) << "step " << step;
    ASSERT_EQ(dut.union_uncovered_cells(), count_uncovered(expected)) << "step " << step;
    int covered_views = 0;
    for (int i = 0; i < 4; ++i) covered_views += dut.robot_map(i).uncovered_cells() == 0;
    steps_with_a_covered_view += covered_views > 0;
    steps_with_every_view_covered += covered_views == 4;
  }
  EXPECT_GT(steps_with_a_covered_view, steps_with_every_view_covered);  // some views were covered before others
  EXPECT_GE(steps_with_every_view_covered, 100);
}

TEST(TeamMaps, ARobotAloneCountsTheUnionsUncoveredCells) {
  // A team of one has no groups: its own view is the union saturated, and the union's count is the view's.
  std::mt19937 rng(40);
  const GridGeometry grid = test_grid();
  TeamMaps dut(grid, kCStar, {kSensors[3]});
  Vector2d p(1.5, 1.4);
  for (int step = 0; step < 300; ++step) {
    p += Vector2d(uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2));
    p = p.cwiseMax(Vector2d(-0.4, -0.4)).cwiseMin(Vector2d(3.3, 3.1));
    dut.sense({p}, kDt);
    dut.share({});
    ASSERT_EQ(dut.union_uncovered_cells(), count_uncovered(dut.union_values())) << "step " << step;
    ASSERT_EQ(dut.robot_map(0).values(), saturated(dut.union_values())) << "step " << step;
  }
}

TEST(TeamMaps, CopiesAreIndependent) {
  std::mt19937 rng(38);
  TeamMaps original(test_grid(), kCStar, kSensors);
  Walkers walkers(rng);
  for (int step = 0; step < 5; ++step) {
    original.sense(walkers.step(), kDt);
    original.share({{0, 1, 2, 3}});
  }
  const Snapshot before = snapshot(original);
  TeamMaps copy = original;
  EXPECT_TRUE(snapshot(copy) == before);
  for (int step = 0; step < 5; ++step) {
    copy.sense(walkers.step(), kDt);
    copy.share({{0, 1}});
  }
  EXPECT_TRUE(snapshot(original) == before) << "changing a copy of TeamMaps changed the original";
  EXPECT_EQ(original.steps(), 5);
}

TEST(TeamMaps, ReconnectionAfterDisconnectionCatchesUp) {
  std::mt19937 rng(37);
  TeamMaps connected(test_grid(), kCStar, kSensors);
  TeamMaps long_gap(test_grid(), kCStar, kSensors);    // silent for 79 steps (long replays)
  TeamMaps short_gaps(test_grid(), kCStar, kSensors);  // talks every third step (short replays)
  Walkers walkers(rng);
  const Groups everybody{{0, 1, 2, 3}};
  for (int step = 0; step < 80; ++step) {
    const auto& positions = walkers.step();
    for (TeamMaps* t : {&connected, &long_gap, &short_gaps}) t->sense(positions, kDt);
    connected.share(everybody);
    long_gap.share(step == 79 ? everybody : Groups{});
    short_gaps.share(step % 3 == 2 || step == 79 ? everybody : Groups{});
    if (step == 40) {  // halfway the silent team only knows its own sensing
      for (int i = 0; i < 4; ++i) {
        for (int k = 0; k < 4; ++k) {
          if (k != i) {
            EXPECT_EQ(long_gap.version(i, k), 0);
          }
        }
        EXPECT_EQ(long_gap.version(i, i), 41);
      }
    }
  }
  const Snapshot want = snapshot(connected);
  EXPECT_TRUE(snapshot(long_gap) == want);
  EXPECT_TRUE(snapshot(short_gaps) == want);
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) EXPECT_EQ(connected.version(i, k), 80);
    EXPECT_EQ(long_gap.robot_map(i).uncovered_cells(), connected.robot_map(i).uncovered_cells());
  }
}

TEST(TeamMaps, ALongWideAbsenceIsCaughtUpExactly) {
  // A rejoining robot's steps are summed in windows of bounded size along its path. Here one robot walks a
  // zigzag over a 40 m × 40 m grid (many windows), leaves the grid for a while and comes back, another stands
  // still until its cells saturate; after they merge, both views equal a node's RobotMaps fed every step, to
  // the last bit, with the same error and uncovered count.
  GridGeometry grid;
  grid.spacing = 0.1;
  grid.nx = 401;
  grid.ny = 381;
  const std::vector<SensorModel> sensors{{1.0, 1.0}, {0.6, 0.8}, {2.0, 1.4}};
  TeamMaps dut(grid, kCStar, sensors);
  TeamMaps connected(grid, kCStar, sensors);  // the same steps, always merged
  RobotMaps node(grid, kCStar, 3);
  std::mt19937 rng(38);
  Vector2d walker(2.0, 2.0);
  Vector2d heading(0.25, 0.05);
  const Vector2d sitter(20.0, 30.0);
  Vector2d third(35.0, 5.0);
  for (int step = 0; step < 900; ++step) {
    walker += heading;
    if (walker.x() > 38.0 || walker.x() < 1.0) heading.x() = -heading.x();
    if (step == 500) walker = Vector2d(-9.0, 20.0);  // far off the grid for 40 steps
    if (step == 540) walker = Vector2d(10.0, 20.0);
    third += Vector2d(uniform(rng, -0.3, 0.3), uniform(rng, -0.1, 0.3));
    const std::vector<Vector2d> positions{walker, sitter, third};
    for (TeamMaps* t : {&dut, &connected}) t->sense(positions, kDt);
    for (int k = 0; k < 3; ++k)
      node.add_sensing(k, positions[static_cast<size_t>(k)], sensors[static_cast<size_t>(k)], kDt);
    connected.share({{0, 1, 2}});
    // Robots 1 and 2 talk now and then; robot 0 is alone until the end.
    dut.share(step == 899 ? Groups{{0, 1, 2}} : step % 97 == 0 ? Groups{{1, 2}} : Groups{});
  }
  const CoverageMap& want = node.map();
  EXPECT_LT(want.value(grid.index(200, 300)), kCStar * 2.0);
  EXPECT_EQ(want.value(grid.index(200, 300)), CoverageArithmetic(kCStar).cap()) << "the sitter's cell saturates";
  for (const TeamMaps* t : {&dut, &connected}) {
    for (int i = 0; i < 3; ++i) {
      const CoverageMap& q = t->robot_map(i);
      EXPECT_TRUE(q.values() == want.values()) << "Q_" << i;
      EXPECT_EQ(q.error(), want.error()) << "Q_" << i;
      EXPECT_EQ(q.uncovered_cells(), want.uncovered_cells()) << "Q_" << i;
    }
  }
}

Groups sorted(Groups groups) {
  for (auto& g : groups) std::sort(g.begin(), g.end());
  std::sort(groups.begin(), groups.end());
  return groups;
}

TEST(TeamMaps, SharingGroupsAndConnectedComponents) {
  // Components {0, 1}, {2}, {3, 4, 5} (a path 3–4–5).
  const Groups split{{1}, {0}, {}, {4}, {3, 5}, {4}};
  EXPECT_EQ(sorted(connected_components(split)), sorted({{0, 1}, {2}, {3, 4, 5}}));
  EXPECT_EQ(sorted(sharing_groups(split, MapSharing::kComponent)), sorted({{0, 1}, {3, 4, 5}}));
  EXPECT_TRUE(sharing_groups(split, MapSharing::kGlobal).empty());
  EXPECT_EQ(sorted(sharing_groups(split, MapSharing::kAll)), Groups({{0, 1, 2, 3, 4, 5}}));
  EXPECT_TRUE(sharing_groups(split, MapSharing::kNone).empty());

  // Connected (a star around 2).
  const Groups star{{2}, {2}, {0, 1, 3}, {2}};
  EXPECT_EQ(sorted(connected_components(star)), Groups({{0, 1, 2, 3}}));
  for (MapSharing option : {MapSharing::kComponent, MapSharing::kGlobal, MapSharing::kAll}) {
    EXPECT_EQ(sorted(sharing_groups(star, option)), Groups({{0, 1, 2, 3}})) << static_cast<int>(option);
  }
  EXPECT_TRUE(sharing_groups(star, MapSharing::kNone).empty());

  // Everybody linked to everybody (a small team in range), and lists as long as that which are not: repeated
  // entries ({0, 1} and {2, 3} apart), or a robot listing itself.
  const Groups complete{{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
  for (MapSharing option : {MapSharing::kComponent, MapSharing::kGlobal, MapSharing::kAll}) {
    EXPECT_EQ(sharing_groups(complete, option), Groups({{0, 1, 2, 3}})) << static_cast<int>(option);
  }
  const Groups repeated{{1, 1, 1}, {0, 0, 0}, {3, 3, 3}, {2, 2, 2}};
  EXPECT_EQ(sorted(sharing_groups(repeated, MapSharing::kComponent)), sorted({{0, 1}, {2, 3}}));
  EXPECT_TRUE(sharing_groups(repeated, MapSharing::kGlobal).empty());
  const Groups with_self{{0, 1}, {0, 1}, {2, 3}, {2, 3}};
  EXPECT_EQ(sorted(sharing_groups(with_self, MapSharing::kComponent)), sorted({{0, 1}, {2, 3}}));

  // No links: only singletons, so nothing to share except under `all`.
  const Groups isolated{{}, {}, {}};
  EXPECT_EQ(sorted(connected_components(isolated)), sorted({{0}, {1}, {2}}));
  EXPECT_TRUE(sharing_groups(isolated, MapSharing::kComponent).empty());
  EXPECT_TRUE(sharing_groups(isolated, MapSharing::kGlobal).empty());
  EXPECT_EQ(sharing_groups(isolated, MapSharing::kAll), Groups({{0, 1, 2}}));
  // One robot and no robots.
  EXPECT_EQ(connected_components(Groups(1)), Groups({{0}}));
  EXPECT_TRUE(sharing_groups(Groups(1), MapSharing::kAll).empty());
  EXPECT_TRUE(connected_components(Groups{}).empty());
}

}  // namespace
}  // namespace copulacov

namespace copulacov {
namespace {

TEST(CoverageMap, CopiesShareChunksUntilWritten) {
  GridGeometry grid = test_grid();
  grid.nx = grid.ny = 200;  // 7 × 7 tiles of 32 × 32 cells
  CoverageMap original(grid, kCStar);
  for (int cell = 0; cell < grid.cells(); cell += 7) original.set(cell, 0.25);
  const GridValues before = original.values();
  CoverageMap copy = original;
  copy.set(5, 0.75);
  copy.set(grid.cells() - 1, 2.0);
  EXPECT_EQ(original.values(), before) << "writing a copy changed the original";
  original.set(6, 0.5);
  EXPECT_EQ(copy.value(6), before(6));
  EXPECT_EQ(copy.value(5), 0.75);
  EXPECT_EQ(copy.uncovered_cells(), original.uncovered_cells() - 1);
  std::unordered_set<const void*> chunks;
  original.chunks().collect(chunks);
  copy.chunks().collect(chunks);
  // The original wrote all 49 tiles; the copy then duplicated the two it wrote (the first and the last),
  // after which the original's first tile was its own again and cell 6 was written in place.
  EXPECT_EQ(chunks.size(), 49u + 2u);
}

TEST(TeamMaps, SeparatedViewsHoldOnlyWhatTheySensedApart) {
  GridGeometry grid = test_grid();
  grid.nx = grid.ny = 400;  // 160 000 cells, 13 × 13 tiles a map
  const std::vector<SensorModel> sensors(4, SensorModel{1.0, 0.3});
  TeamMaps dut(grid, kCStar, sensors);
  const std::vector<Vector2d> positions{{5.0, 5.0}, {5.2, 5.0}, {30.0, 30.0}, {30.2, 30.0}};
  for (int step = 0; step < 10; ++step) {
    dut.sense(positions, kDt);
    dut.share({{0, 1, 2, 3}});
  }
  EXPECT_EQ(dut.distinct_views(), 1);
  for (int step = 0; step < 10; ++step) {
    dut.sense(positions, kDt);
    dut.share({{0, 1}, {2, 3}});  // two groups apart: two views
  }
  EXPECT_EQ(dut.distinct_views(), 2);
  // Two full grids would be 2 × 169 tiles. Unsensed tiles are one shared zero tile, and each group's view
  // holds only the tiles around the cells sensed (at most four per robot site), plus those they still share:
  // both sites' tiles as sensed together, and each group's own copies of its site's tiles.
  EXPECT_LE(dut.map_bytes(), (1 + 2 * 4 + 2 * 4) * ChunkedValues::kChunkBytes);
  EXPECT_GT(dut.map_bytes(), 2 * ChunkedValues::kChunkBytes);
}

}  // namespace
}  // namespace copulacov
