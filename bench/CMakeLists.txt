# Benchmarks (never timed assertions in tests): a whole-scenario driver.
add_executable(copulacov_bench_simulate simulate_scenario.cc)
target_link_libraries(copulacov_bench_simulate PRIVATE copulacov::core copulacov::scenario copulacov_warnings)
