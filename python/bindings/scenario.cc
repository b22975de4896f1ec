// Bindings of scenarios: the TOML loader and read-only views of the config structs.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <pybind11/typing.h>

#include "bindings.hpp"
#include "copulacov/option_names.hpp"
#include "copulacov/scenario.hpp"
#include "copulacov/scenario_loader.hpp"

namespace py = pybind11;

namespace copulacov::python {
namespace {

template <class E>
std::string name(E value) {
  return std::string(name_of(value));
}

}  // namespace

void bind_scenario(py::module_& m) {
  py::class_<RobotConfig>(m, "RobotConfig", "One robot of a scenario (read-only).")
      .def_readonly("name", &RobotConfig::name)
      .def_readonly("ros_name", &RobotConfig::ros_name)
      .def_readonly("position_m", &RobotConfig::position_m)
      .def_readonly("heading_rad", &RobotConfig::heading_rad)
      .def_property_readonly("objectives",
                             [](const RobotConfig& r) {
                               std::vector<std::string> names;
                               for (Objective o : r.objectives) names.push_back(name(o));
                               return names;
                             })
      .def_readonly("indifference", &RobotConfig::indifference)
      .def_readonly("copula", &RobotConfig::copula_family)
      .def_readonly("delta", &RobotConfig::copula_parameter)
      .def_readonly("speed_gain_mps", &RobotConfig::speed_gain_mps)
      .def_readonly("turn_gain_radps", &RobotConfig::turn_gain_radps)
      .def_readonly("sensing_radius_m", &RobotConfig::sensing_radius_m)
      .def_readonly("sensing_peak", &RobotConfig::sensing_peak)
      .def_readonly("avoidance_radius_m", &RobotConfig::avoidance_radius_m)
      .def_readonly("detection_radius_m", &RobotConfig::detection_radius_m)
      .def_readonly("communication_radius_m", &RobotConfig::communication_radius_m)
      .def_readonly("weight_matrix", &RobotConfig::weight_matrix);
  py::class_<ObstacleConfig>(m, "ObstacleConfig", "One point obstacle (read-only).")
      .def_readonly("position_m", &ObstacleConfig::position_m)
      .def_readonly("avoidance_radius_m", &ObstacleConfig::avoidance_radius_m)
      .def_readonly("detection_radius_m", &ObstacleConfig::detection_radius_m)
      .def_readonly("weight_matrix", &ObstacleConfig::weight_matrix);
  py::class_<DomainConfig>(m, "DomainConfig", "The coverage domain and its grid (read-only).")
      .def_readonly("min_m", &DomainConfig::min_m)
      .def_readonly("max_m", &DomainConfig::max_m)
      .def_property_readonly("grid_origin", [](const DomainConfig& d) { return d.grid.origin; })
      .def_property_readonly("grid_spacing", [](const DomainConfig& d) { return d.grid.spacing; })
      .def_property_readonly("grid_shape", [](const DomainConfig& d) { return py::make_tuple(d.grid.nx, d.grid.ny); })
      .def_readonly("c_star", &DomainConfig::c_star)
      .def_readonly("d_max_m", &DomainConfig::d_max_m)
      .def_readonly("centroid_m", &DomainConfig::centroid_m);
  py::class_<UncertaintyConfig>(m, "UncertaintyConfig",
                                "The testbed's uncertainty, [uncertainty] (read-only; docs/uncertainty.md).")
      .def_readonly("seed", &UncertaintyConfig::seed)
      .def_readonly("mocap_rate_hz", &UncertaintyConfig::mocap_rate_hz)
      .def_readonly("position_noise_m", &UncertaintyConfig::position_noise_m)
      .def_readonly("heading_noise_rad", &UncertaintyConfig::heading_noise_rad)
      .def_readonly("dropout_probability", &UncertaintyConfig::dropout_probability)
      .def_readonly("estimate_timeout_s", &UncertaintyConfig::estimate_timeout_s)
      .def_readonly("latency_frames", &UncertaintyConfig::latency_frames)
      .def_readonly("speed_scale_noise", &UncertaintyConfig::speed_scale_noise)
      .def_readonly("speed_noise_mps", &UncertaintyConfig::speed_noise_mps)
      .def_readonly("turn_scale_noise", &UncertaintyConfig::turn_scale_noise)
      .def_readonly("turn_noise_radps", &UncertaintyConfig::turn_noise_radps)
      .def_readonly("speed_limit_mps", &UncertaintyConfig::speed_limit_mps)
      .def_readonly("turn_limit_radps", &UncertaintyConfig::turn_limit_radps)
      .def_readonly("coverage_margin", &UncertaintyConfig::coverage_margin)
      .def_property_readonly(
          "sensing_credit", [](const UncertaintyConfig& u) { return name(u.sensing_credit); },
          "What a tracked robot credits itself with: 'bounded' (never more than it truly sensed) or 'measured'.")
      .def("frames_per_step", &UncertaintyConfig::frames_per_step, py::arg("dt_s"),
           "Motion-capture frames per control step.")
      .def("active", &UncertaintyConfig::active, py::arg("dt_s"),
           "Whether anything differs from the ideal loop (then the run has a separate true world).");
  py::class_<Scenario>(m, "Scenario", "A validated scenario; make one with copulacov.load_scenario.")
      .def_readonly("name", &Scenario::name)
      .def_readonly("description", &Scenario::description)
      .def_readonly("source", &Scenario::source)
      .def_readonly("domain", &Scenario::domain)
      .def_readonly("robots", &Scenario::robots)
      .def_readonly("obstacles", &Scenario::obstacles)
      .def_readonly("uncertainty", &Scenario::uncertainty)
      .def_property_readonly("dt_s", [](const Scenario& s) { return s.simulation.dt_s; })
      .def_property_readonly("t_max_s", [](const Scenario& s) { return s.simulation.t_max_s; })
      .def_property_readonly("stop_at_full_coverage",
                             [](const Scenario& s) { return s.simulation.stop_at_full_coverage; })
      .def_property_readonly(
          "memory_limit_gib", [](const Scenario& s) { return s.simulation.memory_limit_gib; },
          "The limit on the coverage maps' memory the scenario states ([simulation] memory_limit_gib), or None.")
      .def_property_readonly("map_sharing", [](const Scenario& s) { return name(s.simulation.map_sharing); })
      .def_property_readonly("heading_error", [](const Scenario& s) { return name(s.controller.heading_error); })
      .def_property_readonly("progress", [](const Scenario& s) { return name(s.controller.progress); })
      .def_property_readonly("progress_reach_fraction",
                             [](const Scenario& s) { return s.controller.progress_reach_fraction; })
      .def_property_readonly("progress_min_cosine", [](const Scenario& s) { return s.controller.progress_min_cosine; })
      .def_property_readonly("progress_clearance_m",
                             [](const Scenario& s) { return s.controller.progress_clearance_m; })
      .def_property_readonly("coverage_scaling", [](const Scenario& s) { return name(s.controller.coverage_scaling); })
      .def_property_readonly("nearest_uncovered",
                             [](const Scenario& s) { return name(s.controller.nearest_uncovered); })
      .def_property_readonly("proximity_sum", [](const Scenario& s) { return name(s.controller.proximity_sum); })
      .def_property_readonly(
          "safety", [](const Scenario& s) { return s.safety.enabled; },
          "The safety layer is on ([safety] enabled; docs/safety.md).")
      .def_property_readonly(
          "safety_margin_m", [](const Scenario& s) { return s.safety.margin_m; },
          "Clearance the safety layer keeps beyond the avoidance radii ([safety] margin_m).")
      .def("to_toml", &scenario_to_toml,
           "The resolved scenario as TOML with every key written out; parse_scenario reads it back equal.");
  m.def(
      "option_names",
      [] {
        py::typing::Dict<py::str, py::typing::List<py::str>> out;
        for_each_option([&out](auto tag) {
          using E = decltype(tag);
          py::typing::List<py::str> names;
          for (const auto& entry : OptionNames<E>::names) names.append(std::string(entry.first));
          out[py::str(std::string(OptionNames<E>::key))] = names;
        });
        return out;
      },
      "Every enumerated scenario option (its key) and its names, as the loader reads them "
      "(cpp/core/include/copulacov/option_names.hpp).");
  py::class_<ScenarioKey>(m, "ScenarioKey",
                          "One key of the scenario format as the loader reads it (read-only; scenario_schema).")
      .def_readonly("path", &ScenarioKey::path,
                    "'simulation.dt_s'; 'robots[].position_m' for every entry of [[robots]]; a table's own name.")
      .def_readonly("defaults_path", &ScenarioKey::defaults_path,
                    "The table of defaults that may give the key for every entry ('robot_defaults.position_m'), or ''.")
      .def_readonly("kind", &ScenarioKey::kind,
                    "table, array of tables, number, integer, boolean, string, choice, 2 numbers, 2 integers, "
                    "2x2 matrix, list of numbers or list of choices.")
      .def_readonly("choices", &ScenarioKey::choices, "The names a choice (each entry of a list of choices) takes.")
      .def_readonly("minimum", &ScenarioKey::minimum, "Lower end of the range the loader checks (-inf: none).")
      .def_readonly("maximum", &ScenarioKey::maximum, "Upper end of the range the loader checks (inf: none).")
      .def_readonly("minimum_open", &ScenarioKey::minimum_open, "The lower end itself is outside the range.")
      .def_readonly("maximum_open", &ScenarioKey::maximum_open, "The upper end itself is outside the range.")
      .def_readonly("range", &ScenarioKey::range, "The range as text, '[0, 1)' or '> 0'; '' when unbounded.")
      .def_readonly("required", &ScenarioKey::required, "Every scenario must give the key.")
      .def_readonly("default_value", &ScenarioKey::default_value,
                    "The default as a TOML value ('0.1', '\"frank\"'); '' when none or when default_note says it.")
      .def_readonly("default_note", &ScenarioKey::default_note,
                    "A default that follows from other keys, or what leaving the key out means; else ''.")
      .def_readonly("description", &ScenarioKey::description)
      .def("__repr__", [](const ScenarioKey& k) { return "<ScenarioKey " + k.path + ": " + k.kind + ">"; });
  m.def("scenario_schema", &scenario_schema,
        "Every key the scenario loader reads, in its order, with kind, range, default and description "
        "(recorded by the loader itself; docs/scenario_format.md is generated from it).");
  m.def("coverage_memory_bytes", &coverage_memory_bytes, py::arg("robots"), py::arg("cells"),
        "Bytes the in-process simulation may need for its coverage maps (every robot its own view, and the union).");
  m.def("load_scenario_file", &load_scenario_file, py::arg("path"), py::arg("overrides") = std::vector<std::string>{},
        "Reads and validates a TOML scenario; overrides are 'key=value' strings. Raises ScenarioError.");
  m.def("parse_scenario", &parse_scenario, py::arg("text"), py::arg("source_name"),
        py::arg("overrides") = std::vector<std::string>{}, "Like load_scenario_file, for TOML text.");
}

}  // namespace copulacov::python
