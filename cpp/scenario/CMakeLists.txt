# copulacov::scenario — reads and validates TOML scenarios into the core's config structs.
find_package(tomlplusplus REQUIRED)
add_library(copulacov_scenario src/scenario_loader.cc src/table_reader.cc)
add_library(copulacov::scenario ALIAS copulacov_scenario)
target_include_directories(copulacov_scenario PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(copulacov_scenario PUBLIC copulacov_core PRIVATE tomlplusplus::tomlplusplus copulacov_warnings)
set_target_properties(copulacov_scenario PROPERTIES EXPORT_NAME scenario)
