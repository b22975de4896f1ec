"""A 10-robot team on a 20 m x 20 m domain with random obstacles, built in code (no TOML file).

    python examples/custom_team.py                  # 300 s
    python examples/custom_team.py --t-max 30

Builds the scenario as a :class:`copulacov.ScenarioSpec`, places robots and obstacles at seeded random
positions with clearances (``copulacov.placement``), runs it, and turns the record into a tidy table
(``Result.to_dataframe``) to print each robot's distance travelled and the team's covered share over time.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

import copulacov
from copulacov.placement import random_obstacles, random_robots


def ten_robot_spec(seed: int = 1) -> copulacov.ScenarioSpec:
    """The scenario: the paper's controller and objectives, a larger domain, 10 robots and 6 obstacles."""
    spec = copulacov.ScenarioSpec(source="custom_team")
    spec.name = "custom_team"
    spec.description = "10 robots, 6 random obstacles, 20 m x 20 m"
    spec.domain.min_m = (0.0, 0.0)
    spec.domain.max_m = (20.0, 20.0)
    spec.domain.spacing_m = 0.1
    spec.simulation.t_max_s = 300.0
    spec.controller.progress = "reach"  # the progress extension: coverage finishes (docs/progress.md)
    spec.robot_defaults.indifference = [0.3, 0.65, 0.01, 0.01]  # U of (16), the paper's Section 4
    spec.robot_defaults.avoidance_radius_m = 0.1
    spec.robot_defaults.detection_radius_m = 0.6
    spec.robot_defaults.communication_radius_m = 8.0
    spec.obstacle_defaults.avoidance_radius_m = 0.3
    spec.obstacle_defaults.detection_radius_m = 0.9
    random_obstacles(spec, 6, seed=seed)
    random_robots(spec, 10, seed=seed, clearance_m=0.5)
    return spec


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-max", type=float, help="time limit in seconds (default: 300 s)")
    parser.add_argument("--seed", type=int, default=1, help="placement seed")
    args = parser.parse_args(argv)

    spec = ten_robot_spec(args.seed)
    result = copulacov.simulate(spec, t_max=args.t_max)
    s = result.summary
    reached = "not reached" if s["coverage_time_s"] is None else f"{s['coverage_time_s']:.1f} s"
    print(f"{spec.name}: {len(spec.robots)} robots, coverage time {reached}, {100 * s['covered_fraction']:.1f} %")

    table = result.to_dataframe()
    xy = table[table["quantity"].isin(["x_m", "y_m"])].pivot_table(
        index=["robot", "time_s"], columns="quantity", values="value"
    )
    for robot, path in xy.groupby(level="robot"):
        steps = np.diff(path[["x_m", "y_m"]].to_numpy(), axis=0)
        print(f"  robot {robot}: {np.hypot(steps[:, 0], steps[:, 1]).sum():6.1f} m travelled")
    covered = table[table["quantity"] == "covered_fraction"].set_index("time_s")["value"]
    for t in np.linspace(covered.index.min(), covered.index.max(), 5):
        print(f"  t = {t:6.1f} s: {100 * covered.asof(t):5.1f} % covered")


if __name__ == "__main__":
    main()
