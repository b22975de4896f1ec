// Bindings of the objectives and their gradients (SPEC §2, eqs. 18–38).
#include <optional>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "copulacov/objectives.hpp"

namespace py = pybind11;

namespace copulacov::python {

void bind_objectives(py::module_& m) {
  auto weight = [](const std::optional<Matrix2d>& P) { return P ? *P : Matrix2d::Identity(); };
  m.def(
      "avoidance_value",
      [weight](const Vector2d& x_i, const Vector2d& x_j, double r, double R, const std::optional<Matrix2d>& P) {
        return avoidance_value(x_i, x_j, r, R, weight(P));
      },
      py::arg("x_i"), py::arg("x_j"), py::arg("r"), py::arg("R"), py::arg("P") = py::none(),
      "Avoidance value (18)-(20): (min{0, (s - R²)/(s - r²)})², s = ‖x_i − x_j‖²_P (P = I by default); "
      "inf inside the avoidance region s ≤ r² (SPEC [R3]).");
  m.def(
      "avoidance_gradient",
      [weight](const Vector2d& x_i, const Vector2d& x_j, double r, double R, const std::optional<Matrix2d>& P) {
        return avoidance_gradient(x_i, x_j, r, R, weight(P));
      },
      py::arg("x_i"), py::arg("x_j"), py::arg("r"), py::arg("R"), py::arg("P") = py::none(),
      "Gradient (22) of the avoidance value with respect to x_i.");
  m.def("proximity_value", &proximity_value, py::arg("x_i"), py::arg("x_j"), py::arg("R_hat"),
        "Proximity value (23)-(24): max{0, ‖x_i − x_j‖² − R̂²}².");
  m.def("proximity_gradient", &proximity_gradient, py::arg("x_i"), py::arg("x_j"), py::arg("R_hat"),
        "Gradient (26) of the proximity value with respect to x_i.");
  m.def("global_coverage_value", &global_coverage_value, py::arg("x_i"), py::arg("target"), py::arg("sensing_radius"),
        py::arg("d_max"), "Global coverage value (37): max{0, ‖x_i − x̃*‖² − R̃²}² / d_max².");
  m.def("global_coverage_gradient", &global_coverage_gradient, py::arg("x_i"), py::arg("target"),
        py::arg("sensing_radius"), py::arg("d_max"), "Gradient (38) of the global coverage value.");
  m.def("sensing", py::vectorize(&sensing), py::arg("distance_sq"), py::arg("peak"), py::arg("sensing_radius"),
        "Sensing function (27): (M/R̃⁴)·max{0, R̃² − p}², p the squared distance (array-friendly).");
}

}  // namespace copulacov::python
