#include "copulacov/team_maps.hpp"

#include <algorithm>
#include <cmath>

namespace copulacov {

std::vector<SensorModel> sensor_models(const Scenario& scenario) {
  std::vector<SensorModel> sensors;
  for (const RobotConfig& r : scenario.robots) sensors.push_back({r.sensing_peak, r.sensing_radius_m});
  return sensors;
}

std::vector<std::vector<int>> link_graph(const Scenario& scenario, const std::vector<Vector2d>& positions) {
  const int n = static_cast<int>(positions.size());
  std::vector<std::vector<int>> neighbours(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double range = link_radius(scenario.robots[static_cast<size_t>(i)], scenario.robots[static_cast<size_t>(j)]);
      if ((positions[static_cast<size_t>(i)] - positions[static_cast<size_t>(j)]).squaredNorm() <= range * range) {
        neighbours[static_cast<size_t>(i)].push_back(j);
        neighbours[static_cast<size_t>(j)].push_back(i);
      }
    }
  }
  return neighbours;
}

std::vector<std::vector<int>> connected_components(const std::vector<std::vector<int>>& neighbours) {
  const int n = static_cast<int>(neighbours.size());
  std::vector<int> label(static_cast<size_t>(n), -1);
  std::vector<std::vector<int>> components;
  std::vector<int> stack;
  for (int start = 0; start < n; ++start) {
    if (label[static_cast<size_t>(start)] >= 0) continue;
    components.emplace_back();
    const int id = static_cast<int>(components.size()) - 1;
    stack.assign(1, start);
    label[static_cast<size_t>(start)] = id;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      components.back().push_back(u);
      for (int w : neighbours[static_cast<size_t>(u)]) {
        if (label[static_cast<size_t>(w)] < 0) {
          label[static_cast<size_t>(w)] = id;
          stack.push_back(w);
        }
      }
    }
    std::sort(components.back().begin(), components.back().end());
  }
  return components;
}

std::vector<std::vector<int>> sharing_groups(const std::vector<std::vector<int>>& neighbours, MapSharing option) {
  const int n = static_cast<int>(neighbours.size());
  std::vector<int> everybody(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) everybody[static_cast<size_t>(i)] = i;
  std::vector<std::vector<int>> groups;
  switch (option) {
    case MapSharing::kNone:
      break;
    case MapSharing::kAll:
      if (n >= 2) groups.push_back(everybody);
      break;
    case MapSharing::kGlobal:
      if (n >= 2 && connected_components(neighbours).size() == 1) groups.push_back(everybody);
      break;
    case MapSharing::kComponent:
      for (auto& component : connected_components(neighbours)) {
        if (component.size() >= 2) groups.push_back(std::move(component));
      }
      break;
  }
  return groups;
}

RobotMaps::RobotMaps(const GridGeometry& grid, double c_star, int robots)
    : layers_(static_cast<size_t>(robots), GridValues::Zero(grid.nx, grid.ny)),
      versions_(static_cast<size_t>(robots), 0),
      map_(grid, c_star) {
  rebind();
}

RobotMaps::RobotMaps(const RobotMaps& other)
    : layers_(other.layers_), versions_(other.versions_), map_(other.map_) {
  rebind();
}

RobotMaps& RobotMaps::operator=(const RobotMaps& other) {
  layers_ = other.layers_;
  versions_ = other.versions_;
  map_ = other.map_;
  rebind();
  return *this;
}

void RobotMaps::rebind() {
  layer_data_.clear();
  for (GridValues& layer : layers_) layer_data_.push_back(layer.data());
}

void RobotMaps::add_sensing(int k, const Vector2d& position, const SensorModel& sensor, double dt_s) {
  double* own = layer_data_[static_cast<size_t>(k)];
  const double r2 = sensor.radius_m * sensor.radius_m;
  const double scale = dt_s * sensor.peak / (r2 * r2);  // dt·S = dt·(M/R̃⁴)(R̃² − p)², eq. (27)
  map_.grid().for_each_in_disk(position, sensor.radius_m, [&](int cell, double d2, double, double) {
    const double m = r2 - d2;
    own[cell] += scale * m * m;
    refresh_cell(cell);
  });
  versions_[static_cast<size_t>(k)] += 1;
}

void RobotMaps::set_layer(int k, const GridValues& values) {
  layers_[static_cast<size_t>(k)] = values;
  rebind();
  for (int cell = 0; cell < map_.grid().cells(); ++cell) refresh_cell(cell);
}

TeamMaps::TeamMaps(const GridGeometry& grid, double c_star, std::vector<SensorModel> sensors)
    : grid_(grid),
      c_star_(c_star),
      sensors_(std::move(sensors)),
      union_(GridValues::Zero(grid.nx, grid.ny)),
      union_uncovered_(grid.cells()) {
  const int n = robots();
  for (int i = 0; i < n; ++i) views_.push_back(std::make_shared<RobotMaps>(grid, c_star, n));
  sensed_at_.resize(static_cast<size_t>(n));
}

TeamMaps::TeamMaps(const TeamMaps& other)
    : grid_(other.grid_),
      c_star_(other.c_star_),
      sensors_(other.sensors_),
      union_(other.union_),
      union_uncovered_(other.union_uncovered_),
      sensed_at_(other.sensed_at_),
      pending_(other.pending_),
      pending_dt_s_(other.pending_dt_s_),
      steps_(other.steps_) {
  for (size_t i = 0; i < other.views_.size(); ++i) {
    size_t first = 0;
    while (other.views_[first] != other.views_[i]) ++first;  // robots that share a view keep sharing it
    views_.push_back(first < i ? views_[first] : std::make_shared<RobotMaps>(*other.views_[i]));
  }
}

TeamMaps& TeamMaps::operator=(const TeamMaps& other) {
  if (this != &other) *this = TeamMaps(other);
  return *this;
}

void TeamMaps::sense(const std::vector<Vector2d>& positions, double dt_s) {
  if (!pending_.empty()) share({});
  pending_ = positions;
  pending_dt_s_ = dt_s;
  for (int k = 0; k < robots(); ++k) sensed_at_[static_cast<size_t>(k)].push_back(positions[static_cast<size_t>(k)]);
  ++steps_;
}

void TeamMaps::update_union() {
  // Σ_k own_k in robot order over the cells the last step sensed.
  const int n = robots();
  std::vector<const double*> own(static_cast<size_t>(n));
  for (int m = 0; m < n; ++m) own[static_cast<size_t>(m)] = view(m).layer(m).data();
  double* u = union_.data();
  for (int k = 0; k < n; ++k) {
    grid_.for_each_in_disk(pending_[static_cast<size_t>(k)], sensors_[static_cast<size_t>(k)].radius_m,
                           [&](int cell, double, double, double) {
                             if (!(u[cell] < c_star_)) return;  // covered stays covered
                             double q = 0.0;
                             for (const double* layer : own) q += layer[cell];
                             if (!(q < c_star_)) --union_uncovered_;
                             u[cell] = q;
                           });
  }
}

GridValues TeamMaps::union_values() const {
  GridValues total = GridValues::Zero(grid_.nx, grid_.ny);
  for (int k = 0; k < robots(); ++k) total += view(k).layer(k);  // in robot order, like update_union
  return total;
}

void TeamMaps::advance_layer(RobotMaps& destination, const RobotMaps& source, int k) {
  const std::int64_t from = destination.version(k);
  const std::int64_t target = source.version(k);
  const GridValues& origin = source.layer(k);
  const SensorModel& sensor = sensors_[static_cast<size_t>(k)];
  const double disk_cells = 4.0 * (sensor.radius_m / grid_.spacing + 1.0) * (sensor.radius_m / grid_.spacing + 1.0);
  if (static_cast<double>(target - from) * disk_cells >= static_cast<double>(grid_.cells())) {
    destination.set_layer(k, origin);  // a long gap: copying everything is cheaper than replaying the steps
  } else {
    const double* in = origin.data();
    const auto& sensed = sensed_at_[static_cast<size_t>(k)];
    for (std::int64_t s = from; s < target; ++s) {
      // Cells robot k did not sense in between are equal in both copies; set_layer_cell skips them.
      grid_.for_each_in_disk(sensed[static_cast<size_t>(s)], sensor.radius_m,
                             [&](int cell, double, double, double) { destination.set_layer_cell(k, cell, in[cell]); });
    }
  }
  destination.set_version(k, target);
}

void TeamMaps::share(const std::vector<std::vector<int>>& groups) {
  const int n = robots();
  // The group of every robot this step (robots in no group are alone).
  std::vector<int> group_of(static_cast<size_t>(n), -1);
  for (size_t g = 0; g < groups.size(); ++g) {
    for (int i : groups[g]) group_of[static_cast<size_t>(i)] = static_cast<int>(g);
  }
  auto same_group = [&](int i, int j) {
    return i == j || (group_of[static_cast<size_t>(i)] >= 0 && group_of[static_cast<size_t>(i)] == group_of[static_cast<size_t>(j)]);
  };
  // 1. Split every shared view along the new groups, then add each robot's pending sensing to its view.
  //    Members of a view that stay in one group keep sharing it.
  std::vector<std::shared_ptr<RobotMaps>> next(views_);
  for (int i = 0; i < n; ++i) {
    if (next[static_cast<size_t>(i)] != views_[static_cast<size_t>(i)]) continue;  // already re-homed
    const std::shared_ptr<RobotMaps>& old = views_[static_cast<size_t>(i)];
    // Robots sharing `old` that leave i's group get their own copy (grouped with their new partners).
    for (int j = i + 1; j < n; ++j) {
      if (views_[static_cast<size_t>(j)] != old || same_group(i, j) || next[static_cast<size_t>(j)] != old) continue;
      auto copy = std::make_shared<RobotMaps>(*old);
      for (int m = j; m < n; ++m) {
        if (views_[static_cast<size_t>(m)] == old && next[static_cast<size_t>(m)] == old && same_group(j, m)) {
          next[static_cast<size_t>(m)] = copy;
        }
      }
    }
  }
  views_ = std::move(next);
  if (!pending_.empty()) {
    for (int k = 0; k < n; ++k) {
      views_[static_cast<size_t>(k)]->add_sensing(k, pending_[static_cast<size_t>(k)], sensors_[static_cast<size_t>(k)],
                                                 pending_dt_s_);
    }
    update_union();
    pending_.clear();
  }
  // 2. Merge the distinct views within each group into one, which every member then shares.
  for (const auto& group : groups) {
    std::shared_ptr<RobotMaps> base = views_[static_cast<size_t>(group.front())];
    for (int i : group) {
      const std::shared_ptr<RobotMaps> other = views_[static_cast<size_t>(i)];
      if (other == base) continue;
      for (int k = 0; k < n; ++k) {
        if (other->version(k) > base->version(k)) advance_layer(*base, *other, k);
      }
      for (int m = 0; m < n; ++m) {
        if (views_[static_cast<size_t>(m)] == other) views_[static_cast<size_t>(m)] = base;
      }
    }
  }
}

}  // namespace copulacov
