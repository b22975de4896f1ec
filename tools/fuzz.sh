#!/usr/bin/env bash
# Coverage-guided fuzzing (libFuzzer, Clang from Debian) of the scenario loader and of every LCM message the
# nodes decode, each for COPULACOV_FUZZ_SECONDS (default 60) from a seed corpus: the shipped scenarios and
# valid encodings of each message. A crash, an exception other than the inputs' own InputError, a leak, or
# undefined behaviour fails the run and leaves the input in build/fuzz/findings/. Called by tools/test.sh;
# expects tools/setup.sh --dev (LCM in .venv). Incremental.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${COPULACOV_FUZZ_SECONDS:-60}"
if ! command -v clang++ >/dev/null; then
  echo "tools/fuzz.sh: needs clang (tools/setup.sh --dev installs it)" >&2
  exit 2
fi
build=build/fuzz
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
CXX=clang++ CC=clang cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_CXX_FLAGS_FUZZ="-O1 -g1" \
  -DCOPULACOV_BUILD_FUZZERS=ON -DCOPULACOV_BUILD_NODES=ON -DCOPULACOV_REQUIRE_NODES=ON -DCOPULACOV_LTO=OFF \
  -DPython_EXECUTABLE="$PWD/.venv/bin/python" -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" >/dev/null
cmake --build "$build" --target fuzz_scenario fuzz_lcm_messages

# Seeds: every shipped scenario; one valid encoding of each message behind its kind byte (fuzz_lcm_messages.cc).
mkdir -p "$build/seeds/scenario" "$build/seeds/messages" "$build/findings"
cp scenarios/*.toml tests/integration/scenarios/*.toml "$build/seeds/scenario/"
.venv/bin/python - "$build/seeds/messages" <<'PY'
import sys
from pathlib import Path
from copulacov_msgs import map_sync_t, mocap_poses_t, robot_status_t, velocity_command_t

out = Path(sys.argv[1])
m = mocap_poses_t(); m.num_robots = 3; m.robot_id = [0, 1, 2]; m.x_m = [1.0, 3.0, 2.0]; m.y_m = [1.0, 1.0, 3.0]
m.theta_rad = [0.5, 2.0, 4.0]; m.tracked = [1, 1, 0]; m.covered_fraction = 0.5
s = map_sync_t(); s.sender_id = 1; s.grid_nx = 41; s.grid_ny = 41; s.num_robots = 3; s.versions = [1, 2, 3]; s.num_layers = 1; s.layer_id = [1]
s.layer_version = [2]; s.layer_base_version = [0]; s.layer_cells = [2]; s.num_cells = 2; s.cell = [10, 11]
s.value = [0.5, 0.25]
c = velocity_command_t(); c.robot_id = 1; c.u1_mps = 0.5; c.u2_radps = -0.25
r = robot_status_t(); r.robot_id = 1; r.active = 1; r.covered_fraction = 0.25; r.num_robots = 3
r.layer_versions = [4, 5, 6]; r.num_sensed = 2; r.sensed_x_m = [1.0, 1.1]; r.sensed_y_m = [2.0, 2.1]
r.sensed_dt_s = [0.01, 0.01]
for kind, msg in enumerate((m, s, c, r)):
    (out / f"{type(msg).__name__}.bin").write_bytes(bytes([kind]) + msg.encode())
# An envelope (kind 4) around a frame: well formed, signed by a key the fuzzer's team does not hold.
from copulacov.signing import Signer, load_key, load_team, make_team
import tempfile
with tempfile.TemporaryDirectory() as lab:
    team_file, keys = make_team(1, lab)
    signer = Signer(load_team(team_file), load_key(keys["mocap"]))
    (out / "signed_envelope_t.bin").write_bytes(bytes([4]) + signer.wrap("COPULACOV_MOCAP", m.encode()))
PY

export ASAN_OPTIONS="detect_leaks=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
for target in fuzz_scenario fuzz_lcm_messages; do
  corpus="$build/corpus/$target"
  seeds="$build/seeds/$([[ $target == fuzz_scenario ]] && echo scenario || echo messages)"
  mkdir -p "$corpus"
  echo "fuzz: $target for ${seconds} s"
  # Inputs up to 64 KiB: deep nesting and long dotted keys need length; the loader's own limits are larger.
  "$build/tests/fuzz/$target" "$corpus" "$seeds" -max_total_time="$seconds" -max_len=65536 -timeout=10 \
    -rss_limit_mb=4096 -artifact_prefix="$build/findings/$target-" -print_final_stats=1 2>"$build/$target.log" \
    || { tail -n 60 "$build/$target.log"; echo "fuzz: $target found a failing input in $build/findings/"; exit 1; }
  grep -E "stat::number_of_executed_units|cov:" "$build/$target.log" | tail -n 2
done
