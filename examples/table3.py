"""The paper's Table 3 sweep with Table 4's results beside ours (Valicka et al. 2014, SPEC §6–§7).

    python examples/table3.py                               # 30 trials x 8 runs, 500 s cap (minutes)
    python examples/table3.py --trials 1 2 3 --runs 2 --t-max 100

Each trial sets the indifference probabilities U (16) of the four objectives and Frank's δ (15) as Table 3
does; run 0 starts from the paper's initial conditions, the other runs perturb every initial heading by
N(0, 0.01 rad), because the closed loop is chaotic (SPEC §7). The paper reports one run per trial.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

import copulacov

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_simulation.toml"
PAPER = ROOT / "sweeps" / "paper_table3_table4.csv"  # Tables 3 and 4 of the paper, transcribed
OBJECTIVES = ["avoidance", "proximity", "dynamic_coverage", "global_coverage"]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", help="trial numbers of Table 3 (default: all 30)")
    parser.add_argument("--runs", type=int, default=8, help="runs per trial (default 8)")
    parser.add_argument("--t-max", type=float, default=500.0, help="time limit of every run (the paper's: 500 s)")
    parser.add_argument("--workers", type=int, help="parallel runs (default: the number of CPUs)")
    args = parser.parse_args(argv)

    paper = pd.read_csv(PAPER)
    if args.trials:
        paper = paper[paper["trial"].isin(args.trials)]
    trials = [
        {
            "id": int(row.trial),
            "robot_defaults.indifference": [float(getattr(row, f"U_{o}")) for o in OBJECTIVES],
            "robot_defaults.delta": float(row.delta),
        }
        for row in paper.itertuples()
    ]
    runs = copulacov.sweep(
        SCENARIO,
        trials=trials,
        runs_per_trial=args.runs,
        perturbation={"heading_std_rad": 0.01, "seed": 2014},
        t_max_s=args.t_max,
        workers=args.workers,
        progress=False,
    )
    ours = runs.groupby("trial").agg(
        covered_runs=("reached", "sum"),
        runs=("run", "size"),
        median_time_s=("coverage_time_s", "median"),
        covered_pct=("covered_fraction", lambda x: 100 * x.median()),
        proximity_pct=("proximity_fraction", lambda x: 100 * x.median()),
        collisions=("collisions", "sum"),
    )
    # Run 0 starts from the paper's initial conditions: the run the paper's one value compares with.
    ours["run0_time_s"] = runs[runs["run"] == 0].set_index("trial")["coverage_time_s"]
    paper["U"] = [", ".join(f"{getattr(row, f'U_{o}'):g}" for o in OBJECTIVES) for row in paper.itertuples()]
    columns = ["U", "delta", "paper_time_s", "paper_covered_pct", "paper_proximity_pct"]
    table = paper.set_index("trial")[columns].join(ours)
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print(table.to_string(float_format=lambda x: f"{x:.1f}"))
    print("time: not reached (NaN) when a run hits the cap; the paper's 500 means the same")


if __name__ == "__main__":
    main()
