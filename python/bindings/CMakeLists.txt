# copulacov._core: pybind11 bindings, one source per core area.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(copulacov_core_ext MODULE
  module.cc copula.cc objectives.cc grid.cc scenario.cc simulation.cc uncertainty.cc)
set_target_properties(copulacov_core_ext PROPERTIES OUTPUT_NAME _core)
target_link_libraries(copulacov_core_ext PRIVATE copulacov::kernels copulacov::scenario copulacov_warnings)
if(SKBUILD)
  install(TARGETS copulacov_core_ext LIBRARY DESTINATION copulacov)
endif()
