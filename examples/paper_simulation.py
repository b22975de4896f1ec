"""The paper's Section 4 simulation (three robots, two obstacles, a 10 m x 10 m domain) and its figures.

    python examples/paper_simulation.py                 # the paper's 500 s cap, figures in results/example_paper/
    python examples/paper_simulation.py --t-max 60      # a shorter run

Runs ``scenarios/paper_simulation.toml`` in process, prints the Table 4 metrics, and saves the five figures of
Section 4 (trajectories, distances, coverage error, coverage map, goal) as PNG and, for a paper, as PDF.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import copulacov
from copulacov import plots

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_simulation.toml"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-max", type=float, help="time limit in seconds (default: the scenario's 500 s)")
    parser.add_argument("--out", type=Path, default=Path("results/example_paper"), help="output folder")
    args = parser.parse_args(argv)

    scenario = copulacov.load_scenario(SCENARIO)
    result = copulacov.simulate(scenario, t_max=args.t_max)

    s = result.summary
    reached = "not reached" if s["coverage_time_s"] is None else f"{s['coverage_time_s']:.1f} s"
    print(f"{scenario.name}: coverage time {reached}, {100 * s['covered_fraction']:.2f} % covered")
    print(f"  proximity kept in {100 * s['proximity_fraction']:.1f} % of samples, {s['collisions']} collisions")

    # summary.json and run.npz (with the resolved scenario, so the run can be re-run from them) and the PNGs.
    written = result.save(args.out, plots=True)
    # The same figures as objects, here one of them as a vector figure.
    figure = plots.coverage_error(result)
    figure.savefig(args.out / "coverage_error.pdf")
    print(f"wrote {len(written) + 1} files to {args.out}/")


if __name__ == "__main__":
    main()
