// Bindings of the testbed's random numbers (uncertainty.hpp; docs/uncertainty.md).
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "copulacov/uncertainty.hpp"

namespace py = pybind11;

namespace copulacov::python {

void bind_uncertainty(py::module_& m) {
  m.def("philox4x64_10", &philox4x64_10, py::arg("counter"), py::arg("key"),
        "Philox4x64-10 (Salmon et al. 2011): the four 64-bit words for a counter of four words and a key of two.");
  py::enum_<NoiseQuantity>(m, "NoiseQuantity", "What a draw is for; part of its counter.")
      .value("position_x", NoiseQuantity::kPositionX)
      .value("position_y", NoiseQuantity::kPositionY)
      .value("heading", NoiseQuantity::kHeading)
      .value("dropout", NoiseQuantity::kDropout)
      .value("speed_scale", NoiseQuantity::kSpeedScale)
      .value("speed_offset", NoiseQuantity::kSpeedOffset)
      .value("turn_scale", NoiseQuantity::kTurnScale)
      .value("turn_offset", NoiseQuantity::kTurnOffset);
  py::class_<CounterRandom>(m, "CounterRandom",
                            "Random numbers keyed on (seed, frame, robot, quantity): the testbed's only source.")
      .def(py::init<std::uint64_t>(), py::arg("seed"))
      .def("uniform", &CounterRandom::uniform, py::arg("frame"), py::arg("robot"), py::arg("quantity"),
           "Uniform on (0, 1].")
      .def("normal", &CounterRandom::normal, py::arg("frame"), py::arg("robot"), py::arg("quantity"),
           "Standard normal (Box–Muller).");
}

}  // namespace copulacov::python
