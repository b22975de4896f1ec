#include "copulacov/team_maps.hpp"

#include <algorithm>
#include <cmath>

namespace copulacov {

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

RobotMaps::RobotMaps(const GridGeometry& grid, double c_star, int robots, int self)
    : self_(self),
      layers_(static_cast<size_t>(robots), GridValues::Zero(grid.nx, grid.ny)),
      versions_(static_cast<size_t>(robots), 0),
      map_(grid, c_star) {
  rebind();
}

RobotMaps::RobotMaps(const RobotMaps& other)
    : self_(other.self_), layers_(other.layers_), versions_(other.versions_), map_(other.map_) {
  rebind();
}

RobotMaps& RobotMaps::operator=(const RobotMaps& other) {
  self_ = other.self_;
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

void RobotMaps::add_own_sensing(const Vector2d& position, const SensorModel& sensor, double dt_s) {
  double* own = layer_data_[static_cast<size_t>(self_)];
  const double r2 = sensor.radius_m * sensor.radius_m;
  const double scale = dt_s * sensor.peak / (r2 * r2);  // dt·S = dt·(M/R̃⁴)(R̃² − p)², eq. (27)
  map_.grid().for_each_in_disk(position, sensor.radius_m, [&](int cell, double d2, double, double) {
    const double m = r2 - d2;
    own[cell] += scale * m * m;
    refresh_cell(cell);
  });
  versions_[static_cast<size_t>(self_)] += 1;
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
  robots_.reserve(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) robots_.emplace_back(grid, c_star, n, i);
  sensed_at_.resize(static_cast<size_t>(n));
}

void TeamMaps::sense(const std::vector<Vector2d>& positions, double dt_s) {
  const int n = robots();
  for (int k = 0; k < n; ++k) {
    robots_[static_cast<size_t>(k)].add_own_sensing(positions[static_cast<size_t>(k)], sensors_[static_cast<size_t>(k)], dt_s);
    sensed_at_[static_cast<size_t>(k)].push_back(positions[static_cast<size_t>(k)]);
  }
  // The union is summed over own layers in robot order, once every own layer is updated.
  double* u = union_.data();
  std::vector<const double*> own(static_cast<size_t>(n));
  for (int m = 0; m < n; ++m) own[static_cast<size_t>(m)] = robots_[static_cast<size_t>(m)].layer(m).data();
  for (int k = 0; k < n; ++k) {
    grid_.for_each_in_disk(positions[static_cast<size_t>(k)], sensors_[static_cast<size_t>(k)].radius_m,
                           [&](int cell, double, double, double) {
                             double q = 0.0;
                             for (const double* layer : own) q += layer[cell];
                             if (u[cell] < c_star_ && !(q < c_star_)) --union_uncovered_;
                             u[cell] = q;
                           });
  }
  ++steps_;
}

void TeamMaps::advance_layer(int i, int k, int source, std::int64_t target) {
  RobotMaps& destination = robots_[static_cast<size_t>(i)];
  const std::int64_t from = destination.version(k);
  const GridValues& origin = robots_[static_cast<size_t>(source)].layer(k);
  const SensorModel& sensor = sensors_[static_cast<size_t>(k)];
  const double disk_cells = 4.0 * (sensor.radius_m / grid_.spacing + 1.0) * (sensor.radius_m / grid_.spacing + 1.0);
  if (static_cast<double>(target - from) * disk_cells >= static_cast<double>(grid_.cells())) {
    destination.set_layer(k, origin);  // a long gap: copying everything is cheaper than replaying the steps
  } else {
    const double* in = origin.data();
    const auto& sensed = sensed_at_[static_cast<size_t>(k)];
    for (std::int64_t s = from; s < target; ++s) {
      // Cells robot k did not sense in between are equal in both copies, so the disk's enumeration
      // may be generous; set_layer_cell skips equal cells.
      grid_.for_each_in_disk(sensed[static_cast<size_t>(s)], sensor.radius_m,
                             [&](int cell, double, double, double) { destination.set_layer_cell(k, cell, in[cell]); });
    }
  }
  destination.set_version(k, target);
}

void TeamMaps::share(const std::vector<std::vector<int>>& groups) {
  for (const auto& group : groups) {
    for (int k = 0; k < robots(); ++k) {
      // The freshest copy of layer k in the group (robot k's own when k is in the group).
      int source = group.front();
      for (int i : group) {
        if (version(i, k) > version(source, k)) source = i;
      }
      const std::int64_t target = version(source, k);
      for (int i : group) {
        if (version(i, k) < target) advance_layer(i, k, source, target);
      }
    }
  }
}

}  // namespace copulacov
