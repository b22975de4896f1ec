cmake_minimum_required(VERSION 3.18)
project(copulacov VERSION 0.1.0 LANGUAGES CXX)

# Opt-in parts (the core library and the scenario loader are always built).
option(COPULACOV_BUILD_TESTS "Build the GoogleTest suite and register pytest with ctest" OFF)
option(COPULACOV_BUILD_PYTHON "Build the copulacov._core Python extension (pybind11)" OFF)
option(COPULACOV_BUILD_NODES "Build the LCM executables (needs LCM, GLib, CLI11; skipped with a warning if missing)" OFF)
option(COPULACOV_REQUIRE_NODES "Fail instead of skipping the nodes when their dependencies are missing" OFF)
option(COPULACOV_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" OFF)
option(COPULACOV_BUILD_FUZZERS "Build the libFuzzer targets (Clang; tools/fuzz.sh)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# compile_commands.json in every build directory, for clang-tidy (tools/lint.sh) and editors.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Hidden symbols: the core is compiled position-independent for the Python extension, a shared library.
# There every default-visibility function may be interposed, so the compiler and LTO may not inline it and
# each call goes through the PLT (83 of the core's functions did, the hot kernels among them). Nothing in
# the extension needs exporting but PyInit__core, which pybind11 marks itself.
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Link-time optimization in release builds: the simulator's kernels call across files, which LTO inlines. Objects
# stay "fat" (GCC), so the installed static libraries also link without LTO.
option(COPULACOV_LTO "Link-time optimization in Release builds, where the toolchain supports it" ON)
if(COPULACOV_LTO AND CMAKE_BUILD_TYPE STREQUAL "Release")
  include(CheckIPOSupported)
  check_ipo_supported(RESULT copulacov_ipo_supported OUTPUT copulacov_ipo_output LANGUAGES CXX)
  if(copulacov_ipo_supported)
    set(CMAKE_INTERPROCEDURAL_OPTIMIZATION ON)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      add_compile_options(-ffat-lto-objects)
    endif()
  else()
    message(STATUS "copulacov: link-time optimization is not available here: ${copulacov_ipo_output}")
  endif()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_library(copulacov_warnings INTERFACE)
set_target_properties(copulacov_warnings PROPERTIES EXPORT_NAME warnings)
target_compile_options(copulacov_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>)

add_subdirectory(cpp/core)
add_subdirectory(cpp/scenario)

if(COPULACOV_BUILD_PYTHON)
  add_subdirectory(python/bindings)
endif()
if(COPULACOV_BUILD_NODES)
  # LCM from the PyPI `lcm` wheel: its site-packages holds lib/lcm/cmake/lcmConfig.cmake.
  find_package(lcm 1.4 QUIET CONFIG)
  if(NOT lcm_FOUND)
    find_package(Python 3.9 COMPONENTS Interpreter)
    execute_process(
      COMMAND ${Python_EXECUTABLE} -c "import lcm, os; print(os.path.dirname(os.path.dirname(lcm.__file__)))"
      OUTPUT_VARIABLE COPULACOV_LCM_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    find_package(lcm 1.4 QUIET CONFIG PATHS ${COPULACOV_LCM_PREFIX})
  endif()
  # liblcm.a links against GLib (lcm-static names the target GLib2::glib); the nodes parse options with CLI11.
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(GLIB2 QUIET IMPORTED_TARGET GLOBAL glib-2.0)
    pkg_check_modules(SODIUM QUIET IMPORTED_TARGET GLOBAL libsodium)  # signed messages (docs/security.md)
  endif()
  find_package(CLI11 CONFIG QUIET)
  set(_missing "")
  if(NOT lcm_FOUND)
    string(APPEND _missing " LCM (pip install lcm==1.5.3)")
  endif()
  if(NOT GLIB2_FOUND)
    string(APPEND _missing " GLib (apt-get install libglib2.0-dev pkg-config)")
  endif()
  if(NOT CLI11_FOUND)
    string(APPEND _missing " CLI11 (apt-get install libcli11-dev)")
  endif()
  if(NOT SODIUM_FOUND)
    string(APPEND _missing " libsodium (apt-get install libsodium-dev)")
  endif()
  if(_missing STREQUAL "")
    if(NOT TARGET GLib2::glib)
      add_library(GLib2::glib ALIAS PkgConfig::GLIB2)
    endif()
    add_subdirectory(msgs_lcm)
    add_subdirectory(cpp/nodes)
  elseif(COPULACOV_REQUIRE_NODES)
    message(FATAL_ERROR "The LCM nodes need:${_missing}")
  else()
    message(WARNING "Skipping the LCM nodes (copulacov-robot, copulacov-mocap-sim); missing:${_missing}. "
                    "tools/setup.sh installs everything.")
  endif()
endif()
if(COPULACOV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(COPULACOV_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(COPULACOV_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# Exported targets: find_package(copulacov) gives copulacov::core and copulacov::scenario.
if(NOT SKBUILD)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS copulacov_core copulacov_scenario copulacov_warnings EXPORT copulacovTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY cpp/core/include/ cpp/scenario/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT copulacovTargets NAMESPACE copulacov:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/copulacov)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/copulacovConfig.cmake.in
       "@PACKAGE_INIT@\ninclude(CMakeFindDependencyMacro)\nfind_dependency(Eigen3)\nfind_dependency(tomlplusplus)\ninclude(\${CMAKE_CURRENT_LIST_DIR}/copulacovTargets.cmake)\n")
  configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/copulacovConfig.cmake.in
                                ${CMAKE_CURRENT_BINARY_DIR}/copulacovConfig.cmake
                                INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/copulacov)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/copulacovConfigVersion.cmake
                                   COMPATIBILITY SameMajorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/copulacovConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/copulacovConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/copulacov)
endif()
