"""Scaling of the simulator's CPU time per step: against the number of robots (100 m x 100 m, h = 0.1 m)
and against the grid size (20 robots, h = 0.1 m, domains from 25 m to 200 m a side). Writes
bench/results/scaling.csv and bench/results/scaling.png.

    .venv/bin/python bench/scaling.py [--horizon S]

The per-step cost should follow the work near the robots (robots x cells in a sensing disk, plus nearby
pairs), not the grid size. One run on a shared machine: read the shapes and ratios, not the absolute numbers.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import copulacov  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from make_scenarios import scenario_text  # noqa: E402

ROBOTS = [5, 10, 20, 50, 100, 200]
SIDES_M = [25.0, 50.0, 100.0, 200.0]


def time_per_step(text: str, horizon: float) -> tuple[float, int]:
    """CPU seconds per step without the fixed cost of a run (allocating maps, copying results to NumPy): the
    difference between a run of `horizon` and one of a quarter of it, each the best of three."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scaling.toml"
        path.write_text(text)
        scenario = copulacov.load_scenario(path, {"simulation.stop_at_full_coverage": False})
    walls, steps = [], []
    for t in (horizon / 4, horizon):
        best = None
        for _ in range(3):  # best of three: the machine is shared
            start = time.process_time()
            result = copulacov.simulate(scenario, t_max=t)
            wall = time.process_time() - start
            best = wall if best is None else min(best, wall)
        walls.append(best)
        steps.append(result.summary["steps"])
    per_step = max(walls[1] - walls[0], 1e-9) / (steps[1] - steps[0])
    return per_step, scenario.domain.grid_shape[0] * scenario.domain.grid_shape[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=float, default=40.0, help="simulated seconds per point")
    args = parser.parse_args()
    rows = []
    for n in ROBOTS:
        text = scenario_text("scaling", f"{n} robots", 100.0, 0.1, n, max(1, int(n**0.5)), 20, 7)
        per_step, cells = time_per_step(text, args.horizon)
        rows.append(("robots", n, 100.0, cells, per_step))
        print(f"robots {n:4d}  grid {cells:9d} cells  {1e6 * per_step:9.1f} us/step", flush=True)
    for side in SIDES_M:
        text = scenario_text("scaling", f"20 robots, {side} m", side, 0.1, 20, 5, max(1, int(side / 10)), 7)
        per_step, cells = time_per_step(text, args.horizon)
        rows.append(("grid", 20, side, cells, per_step))
        print(f"robots   20  grid {cells:9d} cells  {1e6 * per_step:9.1f} us/step", flush=True)
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    with open(out / "scaling.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["sweep", "robots", "side_m", "cells", "seconds_per_step"])
        w.writerows(rows)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    r = [row for row in rows if row[0] == "robots"]
    a.loglog([x[1] for x in r], [1e6 * x[4] for x in r], "o-", label="measured")
    a.loglog(
        [x[1] for x in r],
        [1e6 * r[0][4] * x[1] / r[0][1] for x in r],
        "--",
        color="0.6",
        label="linear in robots",
    )
    a.set_xlabel("robots (100 m x 100 m, 1001 x 1001 points)")
    a.set_ylabel("CPU time per step (us)")
    a.legend()
    g = [row for row in rows if row[0] == "grid"]
    b.loglog([x[3] for x in g], [1e6 * x[4] for x in g], "o-", label="20 robots")
    b.set_xlabel("grid points (h = 0.1 m)")
    b.set_ylabel("CPU time per step (us)")
    b.set_ylim(bottom=min(1e6 * x[4] for x in g) / 3, top=max(1e6 * x[4] for x in g) * 3)
    b.legend()
    fig.suptitle(f"copulacov simulator, {args.horizon:g} simulated s per point")
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=120)
    print(f"wrote {out / 'scaling.csv'} and {out / 'scaling.png'}")


if __name__ == "__main__":
    main()
