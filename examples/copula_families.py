"""An ensemble comparing the four Archimedean copula families (15) on the paper's Section 4 scenario.

    python examples/copula_families.py                      # 4 families x 16 runs, 500 s cap
    python examples/copula_families.py --runs 4 --t-max 60  # a quick look

Every family runs the same perturbed initial headings (common random numbers: run r draws the same noise in
every trial), so the families are compared run for run. Prints the coverage-time distribution per family and
saves their distributions as ``coverage_times.png``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import copulacov
from copulacov import plots

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_simulation.toml"

# One parameter per family inside its admissible range; δ means a different thing in each (docs/scenario_format.md).
FAMILIES = [
    {"robot_defaults.copula": "frank", "robot_defaults.delta": 1.0},
    {"robot_defaults.copula": "clayton", "robot_defaults.delta": 1.0},
    {"robot_defaults.copula": "gumbel", "robot_defaults.delta": 1.5},
    {"robot_defaults.copula": "amh", "robot_defaults.delta": 0.5},
]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=16, help="runs per family (default 16)")
    parser.add_argument("--t-max", type=float, default=500.0, help="time limit of every run in seconds")
    parser.add_argument("--workers", type=int, help="parallel runs (default: the number of CPUs)")
    parser.add_argument("--out", type=Path, default=Path("results/example_copula_families"))
    args = parser.parse_args(argv)

    table = copulacov.sweep(
        SCENARIO,
        trials=FAMILIES,
        runs_per_trial=args.runs,
        perturbation={"heading_std_rad": 0.01, "seed": 2014},
        overrides={"controller.progress": "reach"},
        t_max_s=args.t_max,
        workers=args.workers,
        progress=False,
    )
    by_family = table.groupby("robot_defaults.copula", sort=False)
    summary = by_family.agg(
        runs=("run", "size"),
        covered_runs=("reached", "sum"),
        median_time_s=("coverage_time_s", "median"),
        worst_time_s=("coverage_time_s", "max"),
        min_robot_distance_m=("min_robot_distance_m", "min"),
    )
    print(summary.to_string(float_format=lambda x: f"{x:.2f}"))

    args.out.mkdir(parents=True, exist_ok=True)
    plots.coverage_times(table).savefig(args.out / "coverage_times.png")
    table.to_csv(args.out / "runs.csv", index=False)
    print(f"wrote {args.out}/coverage_times.png and runs.csv")


if __name__ == "__main__":
    main()
