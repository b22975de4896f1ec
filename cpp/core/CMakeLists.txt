# copulacov::core — the mathematics of the paper. Eigen only: no I/O, no transport.
add_library(copulacov_core
  src/copula.cc
  src/objectives.cc
  src/coverage_grid.cc
  src/controller.cc
  src/neighbours.cc
  src/safety.cc
  src/team_maps.cc
  src/simulator.cc
  src/robot_agent.cc
  src/uncertainty.cc)
add_library(copulacov::core ALIAS copulacov_core)
target_include_directories(copulacov_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(copulacov_core PUBLIC Eigen3::Eigen PRIVATE copulacov_warnings)
target_compile_features(copulacov_core PUBLIC cxx_std_17)
set_target_properties(copulacov_core PROPERTIES EXPORT_NAME core)
