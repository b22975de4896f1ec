#!/usr/bin/env bash
# Sets up everything (tools/setup.sh --dev --ros), builds, checks that the tree is clean (tools/lint.sh: ruff,
# clang-format, and clang-tidy with this build's compile commands; a finding fails the run) and runs every test:
# the GoogleTest suite and pytest, both through one ctest (with ROS 1 installed, the build includes the ROS
# bridge and its tests), then the C++ tests once more under AddressSanitizer and UndefinedBehaviorSanitizer
# (tools/test_sanitizers.sh; COPULACOV_SKIP_SANITIZERS=1 skips that), then fuzzes the scenario loader and the
# LCM decoders for a bounded time (tools/fuzz.sh, COPULACOV_FUZZ_SECONDS per target, default 60;
# COPULACOV_SKIP_FUZZ=1 skips it).
# Idempotent; the builds are incremental.
set -euo pipefail
cd "$(dirname "$0")/.."
./tools/setup.sh --dev --ros
build=build/tests
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCOPULACOV_BUILD_TESTS=ON -DCOPULACOV_BUILD_NODES=ON \
  -DPython_EXECUTABLE="$PWD/.venv/bin/python" >/dev/null
cmake --build "$build"
COPULACOV_LINT_BUILD="$build" ./tools/lint.sh
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
if [[ "${COPULACOV_SKIP_SANITIZERS:-0}" != 1 ]]; then
  ./tools/test_sanitizers.sh
fi
if [[ "${COPULACOV_SKIP_FUZZ:-0}" != 1 ]]; then
  ./tools/fuzz.sh
fi
