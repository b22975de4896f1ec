# Coverage-guided fuzzers (libFuzzer, Clang only): tools/fuzz.sh configures a build with
# -fsanitize=fuzzer-no-link,address,undefined for everything and links these with -fsanitize=fuzzer.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "COPULACOV_BUILD_FUZZERS needs Clang (libFuzzer): configure with CXX=clang++")
endif()

add_executable(fuzz_scenario fuzz_scenario.cc)
target_link_libraries(fuzz_scenario PRIVATE copulacov::scenario)
target_link_options(fuzz_scenario PRIVATE -fsanitize=fuzzer)

if(TARGET copulacov_node_common)
  add_executable(fuzz_lcm_messages fuzz_lcm_messages.cc)
  target_link_libraries(fuzz_lcm_messages PRIVATE copulacov_node_common)
  target_include_directories(fuzz_lcm_messages PRIVATE ${PROJECT_SOURCE_DIR}/cpp/nodes)
  target_link_options(fuzz_lcm_messages PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_lcm_messages PRIVATE COPULACOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
