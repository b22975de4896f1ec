"""Whole-run benchmarks: simulated seconds per wall second of the in-process simulator.

    .venv/bin/python bench/bench_simulation.py [--repeat N]

Runs the paper's Section 4 scenario for 500 simulated seconds (no stop at full coverage) and the 20-robot
scenario on a 50 m × 50 m domain (h = 0.1 m). Prints the best of N runs; these machines are shared and
noisy, so compare ratios measured in one run, never absolute numbers across runs.
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # keep NumPy's thread pool off the simulator's core

import copulacov  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASES = [
    ("Section 4 (3 robots, 101 x 101)", ROOT / "scenarios" / "paper_simulation.toml", 500.0),
    ("20 robots, 50 m x 50 m (501 x 501)", ROOT / "bench" / "scenarios" / "twenty_robots.toml", 500.0),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per case (best is reported)")
    args = parser.parse_args()
    print(f"{'case':38s} {'steps':>6s} {'wall s':>8s} {'sim s / wall s':>15s} {'us/step':>9s}")
    for label, path, horizon in CASES:
        scenario = copulacov.load_scenario(path, {"simulation.stop_at_full_coverage": False})
        best = None
        for _ in range(max(1, args.repeat)):
            start = time.perf_counter()
            result = copulacov.simulate(scenario, t_max=horizon)
            wall = time.perf_counter() - start
            best = wall if best is None else min(best, wall)
        steps = result.summary["steps"]
        print(f"{label:38s} {steps:6d} {best:8.3f} {horizon / best:15.0f} {1e6 * best / steps:9.1f}")
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory of this process: {peak_mib:.0f} MiB")


if __name__ == "__main__":
    main()
