// copulacov._core: the C++ core of copulacov. Use it through the `copulacov` package.
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "copulacov/errors.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of copulacov (Valicka et al. 2014): copula, objectives, coverage grid, simulator.";
  // Bad input raises ScenarioError, a ValueError subclass carrying the C++ message.
  pybind11::register_exception<copulacov::InputError>(m, "ScenarioError", PyExc_ValueError);
  copulacov::python::bind_copula(m);
  copulacov::python::bind_objectives(m);
  copulacov::python::bind_grid(m);
  copulacov::python::bind_scenario(m);
  copulacov::python::bind_simulation(m);
  copulacov::python::bind_uncertainty(m);
}
