// Bindings of the in-process simulator (SPEC §3 [R8], §5).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/typing.h>

#include <optional>

#include "bindings.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/option_names.hpp"
#include "copulacov/simulator.hpp"

namespace py = pybind11;

namespace copulacov::python {
namespace {

using Array2 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Array3 = Array2;
using BoolArray = py::array_t<bool, py::array::c_style | py::array::forcecast>;
// What simulate_record and evaluate_record return, (arrays, metrics): plain dict and tuple at run time, typed
// for their signatures (and so for the stubs, python/copulacov/_core.pyi).
using RecordArrays = py::typing::Dict<py::str, py::array>;
using RecordMetrics = py::typing::Dict<py::str, py::object>;
using RecordTuple = py::typing::Tuple<RecordArrays, RecordMetrics>;

// Hands `data` to NumPy without copying it: the array owns the vector (a capsule deletes it with the array).
template <class T>
py::array_t<T> to_array(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  if (data.empty()) return py::array_t<T>(shape);
  auto* owner = new std::vector<T>(std::move(data));
  py::capsule release(owner, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owner->data(), release);
}

// The record's arrays; its vectors are moved into them (the record is left without them). Their names, shapes
// and dtypes are fields of the run record's schema (python/copulacov/run_record.py), which copulacov.Result
// checks them against: a field renamed or reshaped here and not there fails every run.
RecordArrays record_arrays(SimulationRecord& rec) {
  const py::ssize_t s = rec.samples;
  const py::ssize_t n = rec.robots;
  const py::ssize_t k = rec.obstacles;
  // Pair distances are recorded unless simulation.record_pair_distances is off (then P = 0).
  const py::ssize_t pairs = rec.robot_distances.empty() ? 0 : n * (n - 1) / 2;
  RecordArrays d;
  d["t"] = to_array(std::move(rec.t), {s});
  d["poses"] = to_array(std::move(rec.poses), {s, n, 3});
  d["controls"] = to_array(std::move(rec.controls), {s, n, 2});
  d["values"] = to_array(std::move(rec.values), {s, n, kNumObjectiveKinds});
  d["goal"] = to_array(std::move(rec.goal), {s, n});
  d["nearest_uncovered"] = to_array(std::move(rec.nearest_uncovered), {s, n, 2});
  d["coverage_error"] = to_array(std::move(rec.coverage_error), {s, n});
  d["covered_fraction"] = to_array(std::move(rec.covered_fraction), {s});
  d["sensed_covered_fraction"] = to_array(std::move(rec.sensed_covered_fraction), {s});
  if (!rec.acting.empty()) {  // only under the testbed's uncertainty
    d["measured_poses"] = to_array(std::move(rec.measured_poses), {s, n, 3});
    py::array_t<bool> acting({s, n});
    for (py::ssize_t i = 0; i < s * n; ++i) acting.mutable_data()[i] = rec.acting[static_cast<size_t>(i)] != 0;
    d["acting"] = acting;
  }
  d["robot_distances"] = to_array(std::move(rec.robot_distances), {s, pairs});
  d["nearest_robot_distance"] = to_array(std::move(rec.nearest_robot_distance), {s, n});
  d["obstacle_distances"] = to_array(std::move(rec.obstacle_distances), {s, n, k});
  py::array_t<bool> connected(s);
  py::array_t<bool> within(s);
  for (py::ssize_t i = 0; i < s; ++i) {
    connected.mutable_data()[i] = rec.connected[static_cast<size_t>(i)] != 0;
    within.mutable_data()[i] = rec.all_within_range[static_cast<size_t>(i)] != 0;
  }
  d["connected"] = connected;
  d["all_within_range"] = within;
  py::array_t<bool> safety({s, n});
  for (py::ssize_t i = 0; i < s * n; ++i) safety.mutable_data()[i] = rec.safety_intervened[static_cast<size_t>(i)] != 0;
  d["safety_intervened"] = safety;
  py::array_t<int> robot_pairs({pairs, py::ssize_t{2}});
  int* p = robot_pairs.mutable_data();
  for (int i = 0; i < n && pairs > 0; ++i)
    for (int j = i + 1; j < n; ++j) {
      *p++ = i;
      *p++ = j;
    }
  d["robot_pairs"] = robot_pairs;
  const py::ssize_t e = static_cast<py::ssize_t>(rec.entries.size());
  py::array_t<double> et(e), ed(e);
  py::array_t<int> er(e), eo(e);
  py::array_t<bool> eis(e);
  for (py::ssize_t i = 0; i < e; ++i) {
    const AvoidanceEntry& entry = rec.entries[static_cast<size_t>(i)];
    et.mutable_data()[i] = entry.time_s;
    ed.mutable_data()[i] = entry.distance_m;
    er.mutable_data()[i] = entry.robot;
    eo.mutable_data()[i] = entry.other;
    eis.mutable_data()[i] = entry.is_obstacle;
  }
  d["entries_time"] = et;
  d["entries_robot"] = er;
  d["entries_other"] = eo;
  d["entries_is_obstacle"] = eis;
  d["entries_distance"] = ed;
  if (!rec.final_maps.empty()) {
    const py::ssize_t nx = rec.final_maps.front().rows();
    const py::ssize_t ny = rec.final_maps.front().cols();
    py::array_t<double> maps({n, nx, ny});
    auto mm = maps.mutable_unchecked<3>();
    for (py::ssize_t r = 0; r < n; ++r)
      for (py::ssize_t i = 0; i < nx; ++i)
        for (py::ssize_t j = 0; j < ny; ++j) mm(r, i, j) = rec.final_maps[static_cast<size_t>(r)](i, j);
    d["maps"] = maps;
  }
  d["union_map"] = py::cast(std::move(rec.final_union));  // moved, not copied
  return d;
}

RecordMetrics record_metrics(const SimulationRecord& rec) {
  RecordMetrics m;
  m["coverage_time_s"] = rec.coverage_time_s >= 0.0 ? py::cast(rec.coverage_time_s) : py::none();
  m["covered_fraction"] = rec.covered_fraction_final;
  m["proximity_fraction"] = rec.proximity_fraction;
  m["connected_fraction"] = rec.connected_fraction;
  m["collisions"] = rec.collisions;
  m["safety_interventions"] = rec.safety_interventions;
  m["stale_estimate_steps"] = rec.stale_estimate_steps;
  m["progress_changes"] = rec.progress_changes;
  py::dict inactive;
  for (int k = 0; k < kNumObjectiveKinds; ++k) {
    inactive[py::str(std::string(name_of(static_cast<Objective>(k))))] =
        rec.inactive_objective_steps[static_cast<size_t>(k)];
  }
  m["inactive_objective_steps"] = inactive;
  m["min_robot_distance"] = std::isfinite(rec.min_robot_distance_m) ? py::cast(rec.min_robot_distance_m) : py::none();
  m["min_obstacle_distance"] =
      std::isfinite(rec.min_obstacle_distance_m) ? py::cast(rec.min_obstacle_distance_m) : py::none();
  m["simulated_s"] = rec.simulated_s;
  m["steps"] = rec.steps;
  return m;
}

// (arrays, metrics) of a record, which is left without its arrays.
RecordTuple record_tuple(SimulationRecord& rec) {
  RecordMetrics metrics = record_metrics(rec);  // first: record_arrays moves the arrays out
  return RecordTuple(py::make_tuple(record_arrays(rec), metrics));
}

}  // namespace

void bind_simulation(py::module_& m) {
  m.attr("MAX_SIMULATION_STEPS") = kMaxSimulationSteps;
  m.def(
      "simulate_record",
      [](const Scenario& scenario, double t_max_s) {
        SimulationRecord rec;
        {
          py::gil_scoped_release release;  // the whole loop runs in C++
          rec = simulate(scenario, t_max_s);
        }
        return record_tuple(rec);
      },
      py::arg("scenario"), py::arg("t_max_s"),
      "Runs the closed loop in C++ and returns (arrays, metrics) as dicts; use copulacov.simulate.");
  m.def(
      "evaluate_record",
      [](const Scenario& scenario, const Array3& poses, const Array3& controls, const Array3& values,
         const Array2& goal, const Array3& nearest, const Array2& coverage_error,
         const std::optional<BoolArray>& safety_intervened, const std::optional<Array3>& frame_poses,
         const std::optional<Array3>& measured_poses, const std::optional<BoolArray>& acting) {
        const py::ssize_t s = poses.shape(0);
        const py::ssize_t n = static_cast<py::ssize_t>(scenario.robots.size());
        auto check = [&](const py::array& a, std::vector<py::ssize_t> shape, const char* name) {
          bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
          for (size_t d = 0; ok && d < shape.size(); ++d) ok = a.shape(static_cast<py::ssize_t>(d)) == shape[d];
          if (!ok) throw InputError(std::string("evaluate_record: ") + name + " has the wrong shape");
        };
        check(poses, {s, n, 3}, "poses");
        check(controls, {s, n, 2}, "controls");
        check(values, {s, n, kNumObjectiveKinds}, "values");
        check(goal, {s, n}, "goal");
        check(nearest, {s, n, 2}, "nearest_uncovered");
        check(coverage_error, {s, n}, "coverage_error");
        if (safety_intervened) check(*safety_intervened, {s, n}, "safety_intervened");
        std::vector<std::vector<Pose>> p(static_cast<size_t>(s));
        std::vector<std::vector<ControlOutput>> o(static_cast<size_t>(s));
        for (py::ssize_t k = 0; k < s; ++k) {
          for (py::ssize_t i = 0; i < n; ++i) {
            p[static_cast<size_t>(k)].push_back(
                {Vector2d(*poses.data(k, i, 0), *poses.data(k, i, 1)), *poses.data(k, i, 2)});
            ControlOutput out;
            out.u1_mps = *controls.data(k, i, 0);
            out.u2_radps = *controls.data(k, i, 1);
            for (int j = 0; j < kNumObjectiveKinds; ++j) out.values[static_cast<size_t>(j)] = *values.data(k, i, j);
            out.goal = *goal.data(k, i);
            out.nearest.point = Vector2d(*nearest.data(k, i, 0), *nearest.data(k, i, 1));
            out.coverage_error_normalized = *coverage_error.data(k, i);
            out.safety_intervened = safety_intervened && *safety_intervened->data(k, i);
            o[static_cast<size_t>(k)].push_back(out);
          }
        }
        auto to_poses = [&](const Array3& a, py::ssize_t k) {
          std::vector<Pose> row;
          for (py::ssize_t i = 0; i < n; ++i)
            row.push_back({Vector2d(*a.data(k, i, 0), *a.data(k, i, 1)), *a.data(k, i, 2)});
          return row;
        };
        SimulationRecord rec;
        if (!scenario.uncertainty.active(scenario.simulation.dt_s)) {
          {
            py::gil_scoped_release release;
            rec = evaluate_run(scenario, p, o);
          }
          return record_tuple(rec);
        }
        // Under the testbed's uncertainty: the true poses of every frame and the robots' own estimates.
        if (!frame_poses || !measured_poses || !acting) {
          throw InputError(
              "evaluate_record: the scenario has [uncertainty]: give frame_poses, measured_poses and acting");
        }
        const py::ssize_t frames = frame_poses->shape(0);
        check(*frame_poses, {frames, n, 3}, "frame_poses");
        check(*measured_poses, {s, n, 3}, "measured_poses");
        check(*acting, {s, n}, "acting");
        RunSamples samples;
        samples.outputs = std::move(o);
        for (py::ssize_t f = 0; f < frames; ++f) samples.true_poses.push_back(to_poses(*frame_poses, f));
        for (py::ssize_t k = 0; k < s; ++k) {
          samples.measured_poses.push_back(to_poses(*measured_poses, k));
          std::vector<std::uint8_t> row;
          for (py::ssize_t i = 0; i < n; ++i) row.push_back(*acting->data(k, i) ? 1 : 0);
          samples.acting.push_back(std::move(row));
        }
        {
          py::gil_scoped_release release;
          rec = evaluate_run(scenario, samples);
        }
        return record_tuple(rec);
      },
      py::arg("scenario"), py::arg("poses"), py::arg("controls"), py::arg("values"), py::arg("goal"),
      py::arg("nearest_uncovered"), py::arg("coverage_error"), py::arg("safety_intervened") = py::none(),
      py::arg("frame_poses") = py::none(), py::arg("measured_poses") = py::none(), py::arg("acting") = py::none(),
      "Rebuilds (arrays, metrics) of a run from its samples (e.g. a distributed run's log), with the union "
      "coverage, distances and collision checks computed exactly as copulacov.simulate computes them; "
      "safety_intervened (S, N) marks the commands the safety layer shortened (all False when None). Under the "
      "scenario's [uncertainty] (docs/uncertainty.md), also frame_poses (F, N, 3): the true poses of every "
      "motion-capture frame, F = (S - 1)·frames_per_step + 1; measured_poses (S, N, 3): each robot's own "
      "estimate; acting (S, N): the robot drove. The robots' sensed map is rebuilt from motion capture's frames of "
      "frame_poses (the scenario's seed). `poses` is then ignored.");
}

}  // namespace copulacov::python
