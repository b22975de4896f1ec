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

TeamMaps::TeamMaps(const GridGeometry& grid, double c_star, std::vector<SensorModel> sensors)
    : grid_(grid), c_star_(c_star), sensors_(std::move(sensors)), union_(grid, c_star) {
  const size_t n = sensors_.size();
  layers_.assign(n * n, GridValues::Zero(grid.nx, grid.ny));
  versions_.assign(n * n, 0);
  maps_.assign(n, CoverageMap(grid, c_star));
  sensed_at_.resize(n);
}

void TeamMaps::refresh_cell(int i, int cell) {
  double q = 0.0;
  for (int k = 0; k < robots(); ++k) q += layers_[slot(i, k)].data()[cell];
  maps_[static_cast<size_t>(i)].set(cell, q);
}

void TeamMaps::sense(const std::vector<Vector2d>& positions, double dt_s) {
  const int n = robots();
  for (int k = 0; k < n; ++k) {
    const SensorModel& sensor = sensors_[static_cast<size_t>(k)];
    double* own = layers_[slot(k, k)].data();
    grid_.for_each_in_disk(positions[static_cast<size_t>(k)], sensor.radius_m, [&](int cell, double d2) {
      own[cell] += dt_s * sensing(d2, sensor.peak, sensor.radius_m);
      refresh_cell(k, cell);
    });
    sensed_at_[static_cast<size_t>(k)].push_back(positions[static_cast<size_t>(k)]);
    versions_[slot(k, k)] += 1;
  }
  // The union is summed over own layers in robot order, like Q_i, once every own layer is updated.
  for (int k = 0; k < n; ++k) {
    grid_.for_each_in_disk(positions[static_cast<size_t>(k)], sensors_[static_cast<size_t>(k)].radius_m,
                           [&](int cell, double) {
                             double q = 0.0;
                             for (int m = 0; m < n; ++m) q += layers_[slot(m, m)].data()[cell];
                             union_.set(cell, q);
                           });
  }
  ++steps_;
}

void TeamMaps::advance_layer(int i, int k, int source, std::int64_t target) {
  const std::int64_t from = versions_[slot(i, k)];
  GridValues& destination = layers_[slot(i, k)];
  const GridValues& origin = layers_[slot(source, k)];
  const SensorModel& sensor = sensors_[static_cast<size_t>(k)];
  const double disk_cells = 4.0 * (sensor.radius_m / grid_.spacing + 1.0) * (sensor.radius_m / grid_.spacing + 1.0);
  if (static_cast<double>(target - from) * disk_cells >= static_cast<double>(grid_.cells())) {
    destination = origin;  // a long gap: copying everything is cheaper than replaying the steps
    for (int cell = 0; cell < grid_.cells(); ++cell) refresh_cell(i, cell);
  } else {
    double* out = destination.data();
    const double* in = origin.data();
    const auto& sensed = sensed_at_[static_cast<size_t>(k)];
    for (std::int64_t s = from; s < target; ++s) {
      grid_.for_each_in_disk(sensed[static_cast<size_t>(s)], sensor.radius_m, [&](int cell, double) {
        if (out[cell] != in[cell]) {
          out[cell] = in[cell];
          refresh_cell(i, cell);
        }
      });
    }
  }
  versions_[slot(i, k)] = target;
}

void TeamMaps::share(const std::vector<std::vector<int>>& groups) {
  for (const auto& group : groups) {
    for (int k = 0; k < robots(); ++k) {
      // The freshest copy of layer k in the group (robot k's own when k is in the group).
      int source = group.front();
      for (int i : group) {
        if (versions_[slot(i, k)] > versions_[slot(source, k)]) source = i;
      }
      const std::int64_t target = versions_[slot(source, k)];
      for (int i : group) {
        if (versions_[slot(i, k)] < target) advance_layer(i, k, source, target);
      }
    }
  }
}

}  // namespace copulacov
