"""Whole-run benchmarks of the in-process simulator: simulated seconds per wall second, steps per second and
peak memory, one fresh process per case (so each peak is that case's own).

    .venv/bin/python bench/bench_simulation.py [--repeat N] [--cases a,b,...] [--horizon-scale F] [--set K=V ...]

Each case reports its best run: by default at least 3 runs and as many more as fit in 3 s of runs (at most
50), so a short case (Section 4 takes about 25 ms) is measured as often as it takes to find a moment when
the machine's other jobs leave its core alone; --repeat N runs every case exactly N times.

Cases: the paper's Section 4 (500 simulated s, no stop at full coverage); 20 robots on 50 m x 50 m;
100 robots on 100 m x 100 m (1001 x 1001 points, sensing radius 1 m, communication radius 8 m, 20 obstacles);
500 robots on 300 m x 300 m (1501 x 1501 points). The big scenarios come from bench/make_scenarios.py.
--set KEY=VALUE overrides a scenario value in every case (as `copulacov run --set`); --compare KEY=V1,V2 runs
every case once per value, one after the other, and prints the ratio of their CPU times (e.g. the control
law's cost: --compare controller.progress=paper,reach).
These machines are shared and noisy: compare ratios measured in one run, never absolute numbers across runs.
The CPU-time column is what other jobs on the machine inflate least (the simulator runs on one core).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # keep NumPy's thread pool off the simulator's core

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "section4": ("Section 4 (3 robots, 101 x 101)", ROOT / "scenarios" / "paper_simulation.toml", 500.0),
    "twenty": (
        "20 robots, 50 m x 50 m (501 x 501)",
        ROOT / "bench" / "scenarios" / "twenty_robots.toml",
        100.0,
    ),
    "hundred": (
        "100 robots, 100 m x 100 m (1001 x 1001)",
        ROOT / "bench" / "scenarios" / "hundred_robots.toml",
        100.0,
    ),
    "five_hundred": (
        "500 robots, 300 m x 300 m (1501 x 1501)",
        ROOT / "bench" / "scenarios" / "five_hundred_robots.toml",
        20.0,
    ),
}


AUTO_MIN_RUNS, AUTO_SECONDS, AUTO_MAX_RUNS = 3, 3.0, 50


def run_case(name: str, horizon: float, repeat: int | None, overrides: list[str]) -> dict:
    """Runs one case in this process `repeat` times (None: AUTO_MIN_RUNS and as many more as fit in
    AUTO_SECONDS, at most AUTO_MAX_RUNS); returns the figures of the best run."""
    import copulacov

    _, path, _ = CASES[name]
    scenario = copulacov.load_scenario(path, ["simulation.stop_at_full_coverage=false", *overrides])
    best = best_cpu = None
    runs, spent = 0, 0.0
    while True:
        start, cpu_start = time.perf_counter(), time.process_time()
        result = copulacov.simulate(scenario, t_max=horizon)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        best = wall if best is None else min(best, wall)
        best_cpu = cpu if best_cpu is None else min(best_cpu, cpu)
        steps = result.summary["steps"]
        del result
        runs, spent = runs + 1, spent + wall
        if repeat is not None:
            if runs >= repeat:
                break
        elif runs >= AUTO_MAX_RUNS or (runs >= AUTO_MIN_RUNS and spent >= AUTO_SECONDS):
            break
    return {
        "case": name,
        "runs": runs,
        "steps": steps,
        "wall_s": best,
        "sim_per_wall": horizon / best,
        "sim_per_cpu": horizon / best_cpu,
        "steps_per_s": steps / best,
        "us_per_step": 1e6 * best / steps,
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--repeat",
        type=int,
        default=None,
        help="runs per case, the best reported (default: at least 3, more while they fit in 3 s, at most 50)",
    )
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {', '.join(CASES)}")
    parser.add_argument("--horizon-scale", type=float, default=1.0, help="multiplies every case's simulated time")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value in every case (repeatable)",
    )
    parser.add_argument("--compare", metavar="KEY=V1,V2,...", help="run every case once per value of KEY")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: run a single case, print JSON
    args = parser.parse_args()
    if args.repeat is not None and args.repeat < 1:
        parser.error(f"--repeat {args.repeat}: must be at least 1")
    if args.one:
        name, horizon = args.one.split(":")
        print(json.dumps(run_case(name, float(horizon), args.repeat, args.set)))
        return
    variants: list[list[str]] = [[]]
    if args.compare:
        key, _, values = args.compare.partition("=")
        if not key or not values:
            parser.error(f"--compare {args.compare}: expected KEY=V1,V2,...")
        variants = [[f"{key}={v}"] for v in values.split(",")]
    names = [c for c in args.cases.split(",") if c]
    unknown = [c for c in names if c not in CASES]
    if unknown:
        parser.error(f"--cases: unknown case(s) {', '.join(unknown)}; choose from {', '.join(CASES)}")
    print(
        f"{'case':42s} {'runs':>4s} {'steps':>6s} {'wall s':>8s} {'sim s/wall s':>13s} {'sim s/CPU s':>12s} "
        f"{'steps/s':>9s} "
        f"{'us/step':>9s} {'peak MiB':>9s}"
    )
    for name in names:
        label, _, horizon = CASES[name]
        horizon *= args.horizon_scale
        repeat = [] if args.repeat is None else ["--repeat", str(args.repeat)]
        cpu = []
        for variant in variants:
            sets = [a for kv in [*args.set, *variant] for a in ("--set", kv)]
            out = subprocess.run(
                [sys.executable, __file__, "--one", f"{name}:{horizon}", *repeat, *sets],
                check=True,
                capture_output=True,
                text=True,
            )
            r = json.loads(out.stdout.strip().splitlines()[-1])
            cpu.append(horizon / r["sim_per_cpu"])
            shown = f"{label} {variant[0].partition('=')[2]}" if variant else label
            print(
                f"{shown:42s} {r['runs']:4d} {r['steps']:6d} {r['wall_s']:8.3f} {r['sim_per_wall']:13.0f} "
                f"{r['sim_per_cpu']:12.0f} "
                f"{r['steps_per_s']:9.0f} "
                f"{r['us_per_step']:9.1f} {r['peak_mib']:9.0f}",
                flush=True,
            )
        if len(cpu) > 1:
            ratios = ", ".join(f"{c / cpu[0]:.2f}" for c in cpu[1:])
            print(f"{'':42s} CPU time against the first value: {ratios}", flush=True)


if __name__ == "__main__":
    main()
