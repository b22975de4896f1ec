#pragma once
// Shared declarations of the per-area binding functions (module.cc calls each once).

#include <pybind11/pybind11.h>

namespace copulacov::python {

void bind_copula(pybind11::module_& m);
void bind_objectives(pybind11::module_& m);
void bind_grid(pybind11::module_& m);
void bind_scenario(pybind11::module_& m);
void bind_simulation(pybind11::module_& m);
void bind_uncertainty(pybind11::module_& m);

}  // namespace copulacov::python
