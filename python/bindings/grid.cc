// Bindings of the coverage grid (SPEC §2, eqs. 27–36, Algorithm 1).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/grid.hpp"
#include "copulacov/kernels/coverage_map.hpp"
#include "copulacov/option_names.hpp"

namespace py = pybind11;

namespace copulacov::python {
namespace {

// A grid and its coverage map Q, as Python users see it.
struct CoverageGrid {
  GridGeometry geometry;
  GridValues values;
};

NearestUncoveredMethod parse_method(const std::string& method) {
  if (const auto value = value_named<NearestUncoveredMethod>(method)) return *value;
  throw InputError("nearest_uncovered method '" + method + "': choose " + name_list<NearestUncoveredMethod>());
}

}  // namespace

void bind_grid(py::module_& m) {
  py::class_<CoverageGrid>(m, "CoverageGrid", R"doc(
A grid of points p̃ holding a coverage map Q (eq. 28).

CoverageGrid(origin, spacing, shape): shape = (points along x, points along y); grid point (i, j) is at
origin + (i, j) * spacing; `values` is Q as a writable numpy array indexed [i, j].)doc")
      .def(py::init([](const Vector2d& origin, double spacing, std::pair<int, int> shape) {
             if (!(spacing > 0.0)) throw InputError("spacing = " + std::to_string(spacing) + ": must be > 0");
             if (shape.first < 1 || shape.second < 1) throw InputError("shape: needs at least one point per side");
             CoverageGrid g;
             g.geometry.origin = origin;
             g.geometry.spacing = spacing;
             g.geometry.nx = shape.first;
             g.geometry.ny = shape.second;
             g.values = GridValues::Zero(shape.first, shape.second);
             return g;
           }),
           py::arg("origin"), py::arg("spacing"), py::arg("shape"))
      .def_property_readonly("origin", [](const CoverageGrid& g) { return g.geometry.origin; })
      .def_property_readonly("spacing", [](const CoverageGrid& g) { return g.geometry.spacing; })
      .def_property_readonly("shape",
                             [](const CoverageGrid& g) { return py::make_tuple(g.geometry.nx, g.geometry.ny); })
      .def_property(
          "values", [](CoverageGrid& g) -> GridValues& { return g.values; },
          [](CoverageGrid& g, const GridValues& v) {
            if (v.rows() != g.geometry.nx || v.cols() != g.geometry.ny) {
              throw InputError("values: expected shape (" + std::to_string(g.geometry.nx) + ", " +
                               std::to_string(g.geometry.ny) + ")");
            }
            g.values = v;
          },
          py::return_value_policy::reference_internal, "Q, indexed [i, j] (a writable view)")
      .def(
          "point", [](const CoverageGrid& g, int i, int j) { return g.geometry.point(i, j); }, py::arg("i"),
          py::arg("j"), "Coordinates of grid point (i, j).")
      .def(
          "add_sensing",
          [](CoverageGrid& g, const Vector2d& position, double peak, double sensing_radius, double dt) {
            add_sensing(g.geometry, g.values, position, peak, sensing_radius, dt);
          },
          py::arg("position"), py::arg("peak"), py::arg("sensing_radius"), py::arg("dt"),
          "Adds dt·S(p̃) (27) of a robot at `position` (left rectangle rule, eq. 28).")
      .def(
          "error",
          [](const CoverageGrid& g, double c_star, bool normalized) {
            const double e = coverage_error(g.geometry, g.values, c_star);
            return normalized ? e / initial_coverage_error(g.geometry, c_star) : e;
          },
          py::arg("c_star"), py::arg("normalized") = false,
          "Coverage error (29) e = Σ max{0, C* − Q}³·h²; normalized: divided by e(0) = n_cells·C*³·h².")
      .def(
          "coverage_direction",
          [](const CoverageGrid& g, const Vector2d& position, double peak, double sensing_radius, double c_star) {
            return coverage_direction(g.geometry, g.values, c_star, position, peak, sensing_radius);
          },
          py::arg("position"), py::arg("peak"), py::arg("sensing_radius"), py::arg("c_star"),
          "Coverage direction a_i (35)-(36) (SPEC [R6]); the coverage gradient entry is b_3 = −a_i.")
      .def(
          "nearest_uncovered",
          [](const CoverageGrid& g, const Vector2d& position, double c_star, double d_max, const Vector2d& centroid,
             const std::string& method) {
            const UncoveredBlocks blocks(g.geometry, g.values, c_star);
            return find_nearest_uncovered(g.geometry, g.values, c_star, position, d_max, centroid, parse_method(method),
                                          &blocks)
                .point;
          },
          py::arg("position"), py::arg("c_star"), py::arg("d_max"), py::arg("centroid"), py::arg("method") = "diamond",
          "Nearest uncovered point (Algorithm 1, SPEC [R9]); `centroid` when none lies within d_max. "
          "method: 'diamond' (the paper's L1 rings) or 'euclidean' (exact nearest).");
}

}  // namespace copulacov::python
