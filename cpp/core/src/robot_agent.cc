#include "copulacov/robot_agent.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <string>

#include "copulacov/errors.hpp"
#include "copulacov/kernels/team_maps.hpp"

namespace copulacov {
namespace {

const RobotConfig& checked_robot(const Scenario& scenario, int self) {
  if (self < 0 || self >= static_cast<int>(scenario.robots.size())) {
    throw InputError("robot " + std::to_string(self) + ": the scenario has robots 0 to " +
                     std::to_string(static_cast<int>(scenario.robots.size()) - 1));
  }
  return scenario.robots[static_cast<size_t>(self)];
}

// Longest shortest path (in hops) between members of `group` over `neighbours`.
int diameter(const std::vector<int>& group, const std::vector<std::vector<int>>& neighbours) {
  int longest = 0;
  std::vector<int> depth(neighbours.size());
  for (int start : group) {
    std::fill(depth.begin(), depth.end(), -1);
    std::deque<int> queue{start};
    depth[static_cast<size_t>(start)] = 0;
    while (!queue.empty()) {
      const int u = queue.front();
      queue.pop_front();
      longest = std::max(longest, depth[static_cast<size_t>(u)]);
      for (int w : neighbours[static_cast<size_t>(u)]) {
        if (depth[static_cast<size_t>(w)] < 0) {
          depth[static_cast<size_t>(w)] = depth[static_cast<size_t>(u)] + 1;
          queue.push_back(w);
        }
      }
    }
  }
  return longest;
}

}  // namespace

void check_map_sync(const MapSync& message, int robots, const GridGeometry& grid) {
  const int n = robots;
  const int cells = grid.cells();
  auto reject = [&](const std::string& why) {
    throw InputError("map sync from robot " + std::to_string(message.sender) + ": " + why);
  };
  if (message.sender < 0 || message.sender >= n) reject("unknown sender id");
  if (message.grid_nx != grid.nx || message.grid_ny != grid.ny) {
    reject("grid " + std::to_string(message.grid_nx) + " x " + std::to_string(message.grid_ny) +
           " differs from the scenario's");
  }
  if (static_cast<int>(message.versions.size()) != n)
    reject("digest has " + std::to_string(message.versions.size()) + " versions");
  for (std::int64_t v : message.versions) {
    if (v < 0) reject("negative version");
  }
  for (const MapSync::Layer& layer : message.layers) {
    if (layer.id < 0 || layer.id >= n) reject("unknown layer id " + std::to_string(layer.id));
    if (layer.version < 0) reject("negative layer version");
    if (layer.base_version < 0 || layer.base_version > layer.version) {
      reject("layer " + std::to_string(layer.id) + " base version " + std::to_string(layer.base_version) +
             " is not between 0 and its version " + std::to_string(layer.version));
    }
    if (layer.cells.size() != layer.values.size()) reject("cell and value counts differ");
    for (size_t i = 0; i < layer.cells.size(); ++i) {
      if (layer.cells[i] < 0 || layer.cells[i] >= cells)
        reject("cell index " + std::to_string(layer.cells[i]) + " outside the grid");
      if (!std::isfinite(layer.values[i]) || layer.values[i] < 0.0)
        reject("coverage value is not a finite number >= 0");
    }
  }
}

RobotAgent::RobotAgent(const Scenario& scenario, int self)
    : scenario_(scenario),
      self_(self),
      controller_(checked_robot(scenario, self), robots_domain(scenario), scenario.controller),
      safety_(scenario),
      maps_(Indirect<RobotMaps>::make(scenario.domain.grid, robots_domain(scenario).c_star,
                                      static_cast<int>(scenario.robots.size()))),
      sensors_(credited_sensor_models(scenario)) {
  const size_t n = scenario.robots.size();
  cell_versions_.assign(n, std::vector<std::int64_t>(static_cast<size_t>(scenario.domain.grid.cells()), 0));
  peer_versions_.assign(n, std::vector<std::int64_t>(n, 0));
}

RobotAgent::RobotAgent(const RobotAgent&) = default;
RobotAgent& RobotAgent::operator=(const RobotAgent&) = default;
RobotAgent::RobotAgent(RobotAgent&&) noexcept = default;
RobotAgent& RobotAgent::operator=(RobotAgent&&) noexcept = default;
RobotAgent::~RobotAgent() = default;

GridValues RobotAgent::map_values() const { return maps_->map().values(); }

std::vector<std::int64_t> RobotAgent::versions() const {
  std::vector<std::int64_t> v;
  v.reserve(static_cast<size_t>(maps_->robots()));
  for (int k = 0; k < maps_->robots(); ++k) v.push_back(maps_->version(k));
  return v;
}

ControlOutput RobotAgent::control(const std::vector<Pose>& poses, double allowance_m) {
  std::vector<Vector2d> positions;
  positions.reserve(poses.size());
  for (const Pose& p : poses) positions.push_back(p.position_m);
  const Pose& pose = poses[static_cast<size_t>(self_)];
  const TeamState team = make_team_state(scenario_, positions);
  ControlOutput out = controller_.compute(self_, pose, team, scenario_.obstacles, maps_->map(), nullptr, workspace_);
  // The simulator's layer (docs/safety.md).
  safety_.apply(self_, pose, positions, &out, &team.index(), allowance_m, &workspace_);
  return out;
}

void RobotAgent::sense(const Vector2d& position, double dt_s) {
  const std::int64_t version = maps_->version(self_) + 1;
  std::vector<std::int64_t>& stamp = cell_versions_[static_cast<size_t>(self_)];
  maps_->add_sensing(self_, position, sensors_[static_cast<size_t>(self_)], dt_s,
                     [&](int cell) { stamp[static_cast<size_t>(cell)] = version; });
}

SharingView RobotAgent::sharing(const std::vector<Vector2d>& positions) const {
  const std::vector<std::vector<int>> links = link_graph(scenario_, positions);
  SharingView view;
  view.group = {self_};
  for (const auto& group : sharing_groups(links, scenario_.simulation.map_sharing)) {
    if (std::find(group.begin(), group.end(), self_) != group.end()) view.group = group;
  }
  if (view.group.size() < 2) return view;
  if (scenario_.simulation.map_sharing == MapSharing::kComponent) {
    view.neighbours = links[static_cast<size_t>(self_)];
    view.rounds = diameter(view.group, links);
  } else {
    // `all` and `global` merge the whole team at once.
    for (int m : view.group) {
      if (m != self_) view.neighbours.push_back(m);
    }
    view.rounds = 1;
  }
  return view;
}

MapSync RobotAgent::make_sync(const std::vector<int>& neighbours, std::int64_t step, int round) const {
  MapSync message;
  message.sender = self_;
  message.step = step;
  message.round = round;
  message.grid_nx = scenario_.domain.grid.nx;
  message.grid_ny = scenario_.domain.grid.ny;
  message.versions = versions();
  const int n = maps_->robots();
  for (int k = 0; k < n; ++k) {
    if (neighbours.empty()) break;
    // The oldest copy of layer k among the neighbours (their digests are lower bounds of what they hold).
    std::int64_t need = maps_->version(k);
    for (int m : neighbours) need = std::min(need, peer_versions_[static_cast<size_t>(m)][static_cast<size_t>(k)]);
    if (need >= maps_->version(k)) continue;
    MapSync::Layer layer;
    layer.id = k;
    layer.version = maps_->version(k);
    layer.base_version = need;
    const std::vector<std::int64_t>& stamp = cell_versions_[static_cast<size_t>(k)];
    const double* values = maps_->layer(k).data();
    for (size_t cell = 0; cell < stamp.size(); ++cell) {
      if (stamp[cell] > need) {
        layer.cells.push_back(static_cast<int>(cell));
        layer.values.push_back(values[cell]);
      }
    }
    message.layers.push_back(std::move(layer));
  }
  return message;
}

int RobotAgent::merge(const MapSync& message) {
  const int n = maps_->robots();
  check_map_sync(message, n, scenario_.domain.grid);  // validate everything before touching the maps
  std::vector<std::int64_t>& digest = peer_versions_[static_cast<size_t>(message.sender)];
  if (message.versions[static_cast<size_t>(message.sender)] < digest[static_cast<size_t>(message.sender)]) {
    digest = message.versions;  // the sender's own layer went back: it restarted and lost its maps
  } else {
    for (int k = 0; k < n; ++k) {
      digest[static_cast<size_t>(k)] =
          std::max(digest[static_cast<size_t>(k)], message.versions[static_cast<size_t>(k)]);
    }
  }
  int changed = 0;
  for (const MapSync::Layer& layer : message.layers) {
    std::vector<std::int64_t>& stamp = cell_versions_[static_cast<size_t>(layer.id)];
    changed += maps_->merge_layer_cells(layer.id, layer.cells, layer.values,
                                        [&](int cell) { stamp[static_cast<size_t>(cell)] = layer.version; });
    // Only a complete update raises the version: cells sent for a neighbour that held more than we do leave
    // a gap, which our digest keeps asking for.
    if (layer.version > maps_->version(layer.id) && maps_->version(layer.id) >= layer.base_version) {
      maps_->set_version(layer.id, layer.version);
    }
  }
  return changed;
}

UnionObserver::UnionObserver(const Scenario& scenario)
    : grid_(scenario.domain.grid),
      sensors_(credited_sensor_models(scenario)),  // what the robots credit themselves with
      // The robots' maps, so their C* (robots_domain): the observer's sums are theirs to the bit.
      maps_(Indirect<RobotMaps>::make(scenario.domain.grid, robots_domain(scenario).c_star,
                                      static_cast<int>(scenario.robots.size()))),
      exact_(scenario.robots.size(), true) {}

UnionObserver::UnionObserver(const UnionObserver&) = default;
UnionObserver& UnionObserver::operator=(const UnionObserver&) = default;
UnionObserver::UnionObserver(UnionObserver&&) noexcept = default;
UnionObserver& UnionObserver::operator=(UnionObserver&&) noexcept = default;
UnionObserver::~UnionObserver() = default;

int UnionObserver::robots() const { return maps_->robots(); }

const CoverageMap& UnionObserver::map() const { return maps_->map(); }

GridValues UnionObserver::values() const { return maps_->map().values(); }

UnionObserver::Step UnionObserver::observe_sensing(int k, std::int64_t steps_before, const Vector2d& position,
                                                   double dt_s) {
  if (k < 0 || k >= robots()) throw InputError("sensing report of unknown robot " + std::to_string(k));
  if (steps_before < 0) throw InputError("sensing report of robot " + std::to_string(k) + ": negative step count");
  if (!position.allFinite()) throw InputError("sensing report of robot " + std::to_string(k) + ": non-finite position");
  if (!(std::isfinite(dt_s) && dt_s >= 0.0)) {
    throw InputError("sensing report of robot " + std::to_string(k) + ": sensing time " + std::to_string(dt_s) +
                     " s is not a finite number >= 0");
  }
  if (!exact(k)) return Step::kInexact;
  const std::int64_t have = maps_->version(k);
  if (steps_before < have) return Step::kRepeated;
  if (steps_before > have) {
    exact_[static_cast<size_t>(k)] = false;  // increments on a layer with a gap would be wrong: follow map syncs
    return Step::kMissed;
  }
  maps_->add_sensing(k, position, sensors_[static_cast<size_t>(k)], dt_s);
  return Step::kApplied;
}

int UnionObserver::observe_sync(const MapSync& message) {
  check_map_sync(message, robots(), grid_);
  int changed = 0;
  for (const MapSync::Layer& layer : message.layers) {
    if (exact(layer.id)) continue;  // an exact layer already holds every step reported so far
    changed += maps_->merge_layer_cells(layer.id, layer.cells, layer.values, [](int) {});
  }
  return changed;
}

double UnionObserver::covered_fraction() const {
  return 1.0 - static_cast<double>(map().uncovered_cells()) / grid_.cells();
}

}  // namespace copulacov
