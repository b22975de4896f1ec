# Benchmarks (never timed assertions in tests): a whole-scenario driver.
add_executable(copulacov_bench_simulate simulate_scenario.cc)
target_link_libraries(copulacov_bench_simulate PRIVATE copulacov::kernels copulacov::scenario copulacov_warnings)

# Micro-benchmarks of the hot kernels (Debian: libbenchmark-dev).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(copulacov_micro_kernels micro_kernels.cc)
  target_link_libraries(copulacov_micro_kernels PRIVATE copulacov::kernels benchmark::benchmark copulacov_warnings)
  if(TARGET copulacov_signing)
    add_executable(copulacov_micro_signing micro_signing.cc)
    target_link_libraries(copulacov_micro_signing PRIVATE copulacov_signing benchmark::benchmark copulacov_warnings)
    target_include_directories(copulacov_micro_signing PRIVATE ${PROJECT_SOURCE_DIR}/cpp/nodes)
  endif()
else()
  message(WARNING "Google Benchmark not found (apt-get install libbenchmark-dev): micro-benchmarks skipped")
endif()
