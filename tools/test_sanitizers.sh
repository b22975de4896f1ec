#!/usr/bin/env bash
# Builds the C++ tests (GoogleTest suite and the nodes' decoder tests) with AddressSanitizer and
# UndefinedBehaviorSanitizer in their own build folder and runs them once. Called by tools/test.sh after the
# normal suite; expects tools/setup.sh --dev to have run (GoogleTest, LCM in .venv). Incremental.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/sanitize
flags="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
# -O1 with line tables only: fast to build, still readable stack traces.
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_FLAGS_SANITIZE="-O1 -g1" -DCOPULACOV_BUILD_TESTS=ON \
  -DCOPULACOV_BUILD_NODES=ON -DCOPULACOV_BUILD_PYTHON=OFF -DPython_EXECUTABLE="$PWD/.venv/bin/python" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" >/dev/null
targets=(copulacov_tests)
if grep -q '^copulacov_node_tests:' <(cmake --build "$build" --target help 2>/dev/null | tr -d ' '); then
  targets+=(copulacov_node_tests)
fi
cmake --build "$build" --target "${targets[@]}"
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
for t in "${targets[@]}"; do
  echo "sanitizers: $t"
  "$build/tests/cpp/$t" --gtest_brief=1
done
