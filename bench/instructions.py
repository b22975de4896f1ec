"""Instructions executed by each whole-run case of bench/bench_simulation.py, counted by valgrind's callgrind:
the same count for the same binary, inputs and environment whatever else the machine is doing, so a change to
the simulator is compared against its parent by instructions, not by noisy seconds. Writes a CSV (default
bench/results/instructions.csv) whose first line is the command and revision that made it.

    .venv/bin/python bench/instructions.py --binary build/bench/bench/copulacov_bench_simulate [--out CSV]

The binary is bench/simulate_scenario.cc (cmake -DCOPULACOV_BUILD_BENCHMARKS=ON); a case's count includes
loading its scenario.
"""

from __future__ import annotations

import argparse
import csv
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = [  # as bench_simulation.py's: name, scenario, simulated seconds
    ("section4", ROOT / "scenarios" / "paper_simulation.toml", 500.0),
    ("twenty", ROOT / "bench" / "scenarios" / "twenty_robots.toml", 100.0),
    ("hundred", ROOT / "bench" / "scenarios" / "hundred_robots.toml", 100.0),
    ("five_hundred", ROOT / "bench" / "scenarios" / "five_hundred_robots.toml", 20.0),
]


def instructions(binary: Path, scenario: Path, horizon: float) -> int:
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(binary), str(scenario), str(horizon)],
        capture_output=True,
        text=True,
    )
    found = re.search(r"Collected : (\d+)", proc.stderr)
    if proc.returncode != 0 or not found:
        sys.exit(f"{binary} {scenario}: exit {proc.returncode}\n{proc.stderr[-3000:]}")
    return int(found.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", type=Path, required=True)
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "instructions.csv")
    args = parser.parse_args()
    revision = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    rows = []
    for name, scenario, horizon in CASES:
        count = instructions(args.binary, scenario, horizon)
        rows.append((name, scenario.relative_to(ROOT).as_posix(), horizon, count))
        print(f"{name:13s} {count:>16,d} instructions")
    with open(args.out, "w", newline="") as f:
        f.write(f"# {shlex.join(['bench/instructions.py', *sys.argv[1:]])} at {revision.stdout.strip()}\n")
        writer = csv.writer(f)
        writer.writerow(["case", "scenario", "simulated_s", "instructions"])
        writer.writerows(rows)


if __name__ == "__main__":
    main()
