#include "copulacov/kernels/team_maps.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <unordered_set>

#include "copulacov/errors.hpp"
#include "copulacov/neighbours.hpp"

namespace copulacov {

std::vector<SensorModel> sensor_models(const Scenario& scenario) {
  std::vector<SensorModel> sensors;
  sensors.reserve(scenario.robots.size());
  for (const RobotConfig& r : scenario.robots) sensors.push_back({r.sensing_peak, r.sensing_radius_m});
  return sensors;
}

double sensing_credit_allowance_m(const Scenario& scenario) {
  const UncertaintyConfig& u = scenario.uncertainty;
  if (!u.active(scenario.simulation.dt_s) || u.sensing_credit == SensingCredit::kMeasured) return 0.0;
  return 3.0 * std::sqrt(2.0) * u.position_noise_m;
}

std::vector<SensorModel> credited_sensor_models(const Scenario& scenario) {
  std::vector<SensorModel> sensors = sensor_models(scenario);
  const double delta = sensing_credit_allowance_m(scenario);
  if (delta <= 0.0) return sensors;
  for (SensorModel& s : sensors) {
    // (M/R̃⁴)(R′² − d²)² written as a model of radius R′ = R̃ − δ: its peak M′ with M′/R′⁴ = M/R̃⁴.
    // A noise as large as the disk leaves nothing certain: a small disk of peak 0 credits nothing.
    const double shrunk = s.radius_m - delta;
    const double ratio = shrunk > 0.0 ? shrunk / s.radius_m : 0.0;
    s.peak *= ratio * ratio * ratio * ratio;
    s.radius_m = shrunk > 0.0 ? shrunk : 1e-3 * s.radius_m;
  }
  return sensors;
}

std::vector<std::vector<int>> link_graph(const Scenario& scenario, const std::vector<Vector2d>& positions) {
  std::vector<std::vector<int>> neighbours;
  GraphWorkspace workspace;
  link_graph(scenario, positions, neighbours, workspace);
  return neighbours;
}

void link_graph(const Scenario& scenario, const std::vector<Vector2d>& positions,
                std::vector<std::vector<int>>& neighbours, GraphWorkspace& workspace) {
  const int n = static_cast<int>(positions.size());
  neighbours.resize(static_cast<size_t>(n));
  for (auto& list : neighbours) list.clear();  // keeps each list's storage
  double longest = 0.0;
  for (const RobotConfig& r : scenario.robots) longest = std::max(longest, r.communication_radius_m);
  NeighbourIndex& index = workspace.index;
  index.rebuild(positions, 0.5 * longest);
  std::vector<int>& near = workspace.near;
  for (int i = 0; i < n; ++i) {
    index.within(positions[static_cast<size_t>(i)], longest, near, workspace.seen);
    for (int j : near) {  // ascending, so every list is sorted
      if (j == i) continue;
      const double range =
          link_radius(scenario.robots[static_cast<size_t>(i)], scenario.robots[static_cast<size_t>(j)]);
      if ((positions[static_cast<size_t>(i)] - positions[static_cast<size_t>(j)]).squaredNorm() <= range * range) {
        neighbours[static_cast<size_t>(i)].push_back(j);
      }
    }
  }
}

std::vector<std::vector<int>> connected_components(const std::vector<std::vector<int>>& neighbours) {
  std::vector<std::vector<int>> components;
  GraphWorkspace workspace;
  connected_components(neighbours, components, workspace);
  return components;
}

void connected_components(const std::vector<std::vector<int>>& neighbours, std::vector<std::vector<int>>& components,
                          GraphWorkspace& workspace) {
  const int n = static_cast<int>(neighbours.size());
  std::vector<int>& label = workspace.label;
  std::vector<int>& stack = workspace.stack;
  label.assign(static_cast<size_t>(n), -1);
  size_t used = 0;  // components filled so far (the lists keep their storage)
  for (int start = 0; start < n; ++start) {
    if (label[static_cast<size_t>(start)] >= 0) continue;
    if (used == components.size()) components.emplace_back();
    std::vector<int>& component = components[used];
    component.clear();
    const int id = static_cast<int>(used++);
    stack.assign(1, start);
    label[static_cast<size_t>(start)] = id;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      component.push_back(u);
      for (int w : neighbours[static_cast<size_t>(u)]) {
        if (label[static_cast<size_t>(w)] < 0) {
          label[static_cast<size_t>(w)] = id;
          stack.push_back(w);
        }
      }
    }
    std::sort(component.begin(), component.end());
  }
  components.resize(used);
}

std::vector<std::vector<int>> sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option) {
  std::vector<std::vector<int>> groups;
  GraphWorkspace workspace;
  sharing_groups(neighbours, option, groups, workspace);
  return groups;
}

void sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option,
                    std::vector<std::vector<int>>& groups, GraphWorkspace& workspace) {
  const int n = static_cast<int>(neighbours.size());
  size_t used = 0;  // groups filled so far (the lists keep their storage)
  auto add = [&](const std::vector<int>* members) {
    if (used == groups.size()) groups.emplace_back();
    std::vector<int>& group = groups[used++];
    if (members != nullptr) {
      group.assign(members->begin(), members->end());
      return;
    }
    group.resize(static_cast<size_t>(n));  // everybody
    for (int i = 0; i < n; ++i) group[static_cast<size_t>(i)] = i;
  };
  std::vector<std::vector<int>>& components = workspace.components;
  // Every robot's list is every other robot, ascending (a small team in range): one component, everybody. The
  // check stops at the first list of another length, so it costs O(n) otherwise.
  auto everybody_linked = [&] {
    for (int i = 0; i < n; ++i) {
      const std::vector<int>& list = neighbours[static_cast<size_t>(i)];
      if (list.size() != static_cast<size_t>(n - 1)) return false;
      int expected = 0;
      for (int j : list) {
        if (expected == i) ++expected;
        if (j != expected++) return false;
      }
    }
    return true;
  };
  switch (option) {
    case MapSharing::kNone:
      break;
    case MapSharing::kAll:
      if (n >= 2) add(nullptr);
      break;
    case MapSharing::kGlobal:
      if (n >= 2) {
        if (everybody_linked()) {
          add(nullptr);
          break;
        }
        connected_components(neighbours, components, workspace);
        if (components.size() == 1) add(nullptr);
      }
      break;
    case MapSharing::kComponent:
      if (n >= 2 && everybody_linked()) {
        add(nullptr);
        break;
      }
      connected_components(neighbours, components, workspace);
      for (const auto& component : components) {
        if (component.size() >= 2) add(&component);
      }
      break;
  }
  groups.resize(used);
}

RobotMaps::RobotMaps(const GridGeometry& grid, double c_star, int robots)
    : arithmetic_(c_star),
      layers_(static_cast<size_t>(robots), GridValues::Zero(grid.nx, grid.ny)),
      versions_(static_cast<size_t>(robots), 0),
      sum_(GridValues::Zero(grid.nx, grid.ny)),
      map_(grid, c_star) {}

TeamMaps::TeamMaps(const GridGeometry& grid, double c_star, std::vector<SensorModel> sensors)
    : grid_(grid),
      arithmetic_(c_star),
      sensors_(std::move(sensors)),
      union_(grid.nx, grid.ny, 0.0),
      union_uncovered_(grid.cells()) {
  const int n = robots();
  // Everybody starts with the same empty view; the first share() gives robots outside a common group copies.
  const auto empty =
      std::make_shared<View>(View{CoverageMap(grid, c_star), std::vector<std::int64_t>(static_cast<size_t>(n), 0)});
  views_.assign(static_cast<size_t>(n), empty);
  sensed_.resize(static_cast<size_t>(n));
}

TeamMaps::TeamMaps(const TeamMaps& other)
    : grid_(other.grid_),
      arithmetic_(other.arithmetic_),
      sensors_(other.sensors_),
      union_(other.union_),
      union_uncovered_(other.union_uncovered_),
      sensed_(other.sensed_),
      pending_(other.pending_),
      pending_dt_s_(other.pending_dt_s_),
      steps_(other.steps_) {
  for (size_t i = 0; i < other.views_.size(); ++i) {
    size_t first = 0;
    while (other.views_[first] != other.views_[i]) ++first;  // robots that share a view keep sharing it
    views_.push_back(first < i ? views_[first] : std::make_shared<View>(*other.views_[i]));
  }
}

TeamMaps& TeamMaps::operator=(const TeamMaps& other) {
  if (this != &other) *this = TeamMaps(other);
  return *this;
}

GridValues TeamMaps::union_values() const { return union_.values(); }

int TeamMaps::distinct_views() const {
  std::unordered_set<const View*> views;
  for (const auto& view : views_) views.insert(view.get());
  return static_cast<int>(views.size());
}

std::size_t TeamMaps::map_bytes() const {
  std::unordered_set<const void*> tiles;
  for (const auto& view : views_) view->map.chunks().collect(tiles);
  return tiles.size() * ChunkedValues::kChunkBytes;
}

void TeamMaps::sense(const std::vector<Vector2d>& positions, double dt_s, const std::vector<GridGeometry::Disk>* disks,
                     const std::vector<std::uint8_t>* sensing) {
  COPULACOV_DEMAND(static_cast<int>(positions.size()) == robots(),
                   std::to_string(positions.size()) + " positions for " + std::to_string(robots()) + " robots");
  COPULACOV_DEMAND(sensing == nullptr || sensing->size() == positions.size(),
                   std::to_string(sensing->size()) + " sensing flags for " + std::to_string(robots()) + " robots");
  if (!pending_.empty()) share({});
  pending_ = positions;
  pending_disks_ = disks != nullptr && disks->size() == positions.size() ? disks : nullptr;
  pending_dt_s_.assign(positions.size(), dt_s);
  if (sensing != nullptr) {
    for (size_t k = 0; k < pending_dt_s_.size() && k < sensing->size(); ++k) {
      if (!(*sensing)[k]) pending_dt_s_[k] = 0.0;
    }
  }
  for (int k = 0; k < robots(); ++k) {
    sensed_[static_cast<size_t>(k)].push_back(
        {positions[static_cast<size_t>(k)], pending_dt_s_[static_cast<size_t>(k)]});
  }
  ++steps_;
}

void TeamMaps::replay(View& destination, int k, std::int64_t from, std::int64_t to) {
  // Consecutive sensing disks overlap (a robot moves a fraction of R̃ a step), so the steps' increments are
  // first summed per cell in a window around a stretch of the path, and the view gains each cell once. The
  // same numbers as step by step: the increments are multiples of q, so the partial sums are exact, and for
  // values ≥ 0, min(min(Q + a, cap) + b, cap) = min(Q + a + b, cap) (the window saturates at cap the same way).
  // Rows where the view has no uncovered cell are skipped: a covered cell stays covered.
  const auto& history = sensed_[static_cast<size_t>(k)];
  const SensorModel& sensor = sensors_[static_cast<size_t>(k)];
  const double r2 = sensor.radius_m * sensor.radius_m;
  const double cap = arithmetic_.cap();
  constexpr int kWindowCells = 1 << 15;  // 256 KB of sums: a stretch of path stays in the L2 cache
  std::vector<double>& sums = replay_sums_;
  std::vector<int>& row_lo = replay_row_lo_;
  std::vector<int>& row_hi = replay_row_hi_;
  const ChunkedValues& view = destination.map.chunks();
  std::int64_t s = from;
  while (s < to) {
    // The stretch [s, e): the disks whose boxes together span at most kWindowCells (always at least one).
    GridGeometry::CellBox box = grid_.disk_box(history[static_cast<size_t>(s)].position, sensor.radius_m);
    std::int64_t e = s + 1;
    for (; e < to; ++e) {
      const GridGeometry::CellBox next = grid_.disk_box(history[static_cast<size_t>(e)].position, sensor.radius_m);
      if (next.empty()) continue;
      if (box.empty()) {
        box = next;
        continue;
      }
      const GridGeometry::CellBox both{std::min(box.i_lo, next.i_lo), std::max(box.i_hi, next.i_hi),
                                       std::min(box.j_lo, next.j_lo), std::max(box.j_hi, next.j_hi)};
      if (static_cast<std::int64_t>(both.width()) * both.height() > kWindowCells) break;
      box = both;
    }
    if (!box.empty()) {
      const int w = box.width();
      const int h = box.height();
      if (sums.size() < static_cast<size_t>(w) * h) sums.resize(static_cast<size_t>(w) * h, 0.0);
      if (row_lo.size() < static_cast<size_t>(h)) {
        row_lo.resize(static_cast<size_t>(h), std::numeric_limits<int>::max());
        row_hi.resize(static_cast<size_t>(h), -1);
      }
      for (std::int64_t t = s; t < e; ++t) {
        const Sensed& step = history[static_cast<size_t>(t)];
        const double scale = CoverageArithmetic::increment_scale(sensor, step.dt_s);
        grid_.for_each_row_in_disk(step.position, sensor.radius_m, [&](const GridGeometry::DiskRow& r) {
          if (view.none_below(r.i_lo, r.j, r.i_hi - r.i_lo + 1)) return;
          const int y = r.j - box.j_lo;
          double* row = sums.data() + static_cast<size_t>(y) * w - box.i_lo;
          arithmetic_.add_increments(r, r.i_lo, r.i_hi - r.i_lo + 1, r2, scale, row + r.i_lo);
          row_lo[static_cast<size_t>(y)] = std::min(row_lo[static_cast<size_t>(y)], r.i_lo);
          row_hi[static_cast<size_t>(y)] = std::max(row_hi[static_cast<size_t>(y)], r.i_hi);
        });
      }
      for (int y = 0; y < h; ++y) {
        int& lo = row_lo[static_cast<size_t>(y)];
        int& hi = row_hi[static_cast<size_t>(y)];
        if (lo > hi) continue;
        double* row = sums.data() + static_cast<size_t>(y) * w - box.i_lo;
        destination.map.add_run(lo, box.j_lo + y, hi - lo + 1, row + lo, cap);
        std::fill(row + lo, row + hi + 1, 0.0);
        lo = std::numeric_limits<int>::max();
        hi = -1;
      }
    }
    s = e;
  }
}

void TeamMaps::share(const std::vector<std::vector<int>>& groups) {
  const int n = robots();
  // The group of every robot this step (robots in no group are alone).
  std::vector<int>& group_of = group_of_;  // storage reused from step to step
  group_of.assign(static_cast<size_t>(n), -1);
  for (size_t g = 0; g < groups.size(); ++g) {
    for (int i : groups[g]) {
      COPULACOV_DEMAND(i >= 0 && i < n,
                       "group " + std::to_string(g) + " names robot " + std::to_string(i) + " of " + std::to_string(n));
      group_of[static_cast<size_t>(i)] = static_cast<int>(g);
    }
  }
  auto same_group = [&](int i, int j) {
    return i == j || (group_of[static_cast<size_t>(i)] >= 0 &&
                      group_of[static_cast<size_t>(i)] == group_of[static_cast<size_t>(j)]);
  };
  // 1. Split every shared view along the new groups, then add each robot's pending sensing to its view.
  //    Members of a view that stay in one group keep sharing it.
  std::vector<std::shared_ptr<View>>& next = next_;
  next = views_;
  for (int i = 0; i < n; ++i) {
    if (next[static_cast<size_t>(i)] != views_[static_cast<size_t>(i)]) continue;  // already re-homed
    const std::shared_ptr<View>& old = views_[static_cast<size_t>(i)];
    // Robots sharing `old` that leave i's group get their own copy (grouped with their new partners).
    for (int j = i + 1; j < n; ++j) {
      if (views_[static_cast<size_t>(j)] != old || same_group(i, j) || next[static_cast<size_t>(j)] != old) continue;
      auto copy = std::make_shared<View>(*old);  // shares every tile of Q until one side writes it
      for (int m = j; m < n; ++m) {
        if (views_[static_cast<size_t>(m)] == old && next[static_cast<size_t>(m)] == old && same_group(j, m)) {
          next[static_cast<size_t>(m)] = copy;
        }
      }
    }
  }
  views_.swap(next);
  next.clear();  // drops the old references (a tile is copied on write only while really shared)
  // With every robot in one group (or a team of one), the group's merged view holds every robot's every step,
  // so its uncovered cells are the union's: Q = min(Σ_k own_k, cap) with cap ≥ C*, so Q < C* exactly when
  // Σ_k own_k < C*. The union then adds its increments without counting the cells that reach C*.
  const bool everyone = n == 1 || (group_of[0] >= 0 && std::all_of(group_of.begin(), group_of.end(),
                                                                   [&](int g) { return g == group_of[0]; }));
  const bool sensed = !pending_.empty();
  if (sensed) {
    // Own sensing and the union, in robot order: per disk row and tile, the increments (28) are computed and
    // added to the union in one pass, then added to the view (tiled like the union).
    const double cap = arithmetic_.cap();
    for (int k = 0; k < n; ++k) {
      View& v = *views_[static_cast<size_t>(k)];
      const SensorModel& sensor = sensors_[static_cast<size_t>(k)];
      const double r2 = sensor.radius_m * sensor.radius_m;
      const double scale = CoverageArithmetic::increment_scale(sensor, pending_dt_s_[static_cast<size_t>(k)]);
      const GridGeometry::Disk* disk = pending_disks_ != nullptr ? &(*pending_disks_)[static_cast<size_t>(k)] : nullptr;
      // Per run, the increments go to the union, counted as union cells reach C* unless everyone is in one
      // group, and then to the view's uncovered cells. Once k's view and the union hold no uncovered cell (the
      // paper run's last 150 s) the union alone gains them: it is reported unsaturated, so it still sums, but
      // nothing is counted and the view is not visited.
      auto sense_disk = [&](auto counted, auto to_view) {
        grid_.for_each_row_in_disk(
            disk, pending_[static_cast<size_t>(k)], sensor.radius_m, [&](const GridGeometry::DiskRow& r) {
              union_.for_each_run(r.i_lo, r.j, r.i_hi - r.i_lo + 1, [&](int i, int cells, double* row) {
                if constexpr (!decltype(to_view)::value) {
                  arithmetic_.add_unsaturated(r, i, cells, r2, scale, row);
                } else {
                  double increments[ChunkedValues::kTile];
                  if constexpr (decltype(counted)::value) {
                    union_uncovered_ -= arithmetic_.increments_adding(r, i, cells, r2, scale, increments, row);
                  } else {
                    arithmetic_.increments_added(r, i, cells, r2, scale, increments, row);
                  }
                  v.map.add_tile_run(i, r.j, cells, increments, cap);
                }
              });
            });
      };
      if (v.map.uncovered_cells() == 0 && union_uncovered_ == 0) {
        sense_disk(std::false_type{}, std::false_type{});
      } else if (everyone) {
        sense_disk(std::false_type{}, std::true_type{});
      } else {
        sense_disk(std::true_type{}, std::true_type{});
      }
      v.versions[static_cast<size_t>(k)] += 1;
    }
    pending_.clear();
    pending_disks_ = nullptr;
  }
  // 2. Merge the distinct views within each group into one, which every member then shares. The base is the
  //    view that lacks the fewest robot steps, so a robot rejoining its group replays only its own absence.
  std::vector<std::shared_ptr<View>>& distinct = distinct_;
  for (const auto& group : groups) {
    distinct.clear();
    for (int i : group) {
      const std::shared_ptr<View>& v = views_[static_cast<size_t>(i)];
      if (std::find(distinct.begin(), distinct.end(), v) == distinct.end()) distinct.push_back(v);
    }
    if (distinct.size() < 2) continue;  // the group stayed together: its members already share one view
    std::vector<std::int64_t>& freshest = freshest_;
    freshest.assign(static_cast<size_t>(n), 0);
    for (const auto& v : distinct) {
      for (int k = 0; k < n; ++k) {
        freshest[static_cast<size_t>(k)] =
            std::max(freshest[static_cast<size_t>(k)], v->versions[static_cast<size_t>(k)]);
      }
    }
    std::shared_ptr<View> base;
    double least = 0.0;
    for (const auto& v : distinct) {
      double lacking = 0.0;  // the steps v lacks, weighted by the size of their sensing disks
      for (int k = 0; k < n; ++k) {
        const double r = sensors_[static_cast<size_t>(k)].radius_m;
        lacking += static_cast<double>(freshest[static_cast<size_t>(k)] - v->versions[static_cast<size_t>(k)]) * r * r;
      }
      if (!base || lacking < least) {
        base = v;
        least = lacking;
      }
    }
    for (int k = 0; k < n; ++k) {
      std::int64_t& have = base->versions[static_cast<size_t>(k)];
      if (have < freshest[static_cast<size_t>(k)]) replay(*base, k, have, freshest[static_cast<size_t>(k)]);
      have = freshest[static_cast<size_t>(k)];
    }
    for (int i : group) views_[static_cast<size_t>(i)] = base;
  }
  distinct.clear();
  if (sensed && everyone) union_uncovered_ = views_[0]->map.uncovered_cells();
}

}  // namespace copulacov
