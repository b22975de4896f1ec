# copulacov::core — the mathematics of the paper. Eigen only: no I/O, no transport.
add_library(copulacov_core
  src/copula.cc
  src/errors.cc
  src/objectives.cc
  src/coverage_grid.cc
  src/reference.cc
  src/controller.cc
  src/neighbours.cc
  src/safety.cc
  src/team_maps.cc
  src/simulator.cc
  src/robot_agent.cc
  src/uncertainty.cc)
add_library(copulacov::core ALIAS copulacov_core)
target_include_directories(copulacov_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
target_link_libraries(copulacov_core PUBLIC Eigen3::Eigen PRIVATE copulacov_warnings)
target_compile_features(copulacov_core PUBLIC cxx_std_17)
set_target_properties(copulacov_core PROPERTIES EXPORT_NAME core)
# The same numbers on every compiler and processor: a·b + c is never fused into one multiply-add (GCC fuses
# across statements in its GNU dialects, Clang within one, wherever the processor has FMA, as every aarch64 and
# recent x86-64 one does) and no fast-math reorders a sum. PUBLIC, so the exported copulacov::core carries it to
# every program built against it: the installed headers' inline kernels (the increments of (28)) then compute
# what the library computes, and a robot node built on another host rebuilds a map to the bit.
target_compile_options(copulacov_core PUBLIC -ffp-contract=off -fno-fast-math)

# copulacov::kernels — the core with its internal headers (internal/copulacov/kernels/: tiles, uncovered bits and
# blocks, fixed-point row kernels, RobotMaps and TeamMaps). For this tree's own programs (the nodes, the Python
# extension, the tests and benchmarks), which work on the maps directly; neither installed nor exported, so a
# program built against an installed copulacov sees only the public headers of include/.
add_library(copulacov_kernels INTERFACE)
add_library(copulacov::kernels ALIAS copulacov_kernels)
target_include_directories(copulacov_kernels INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
target_link_libraries(copulacov_kernels INTERFACE copulacov_core)
