"""Writes the large benchmark scenarios (seeded, so the files are reproducible):

    .venv/bin/python bench/make_scenarios.py

- bench/scenarios/hundred_robots.toml: 100 robots on 100 m x 100 m (1001 x 1001 points, h = 0.1 m), sensing
  radius 1 m, communication radius 8 m, 20 point obstacles.
- bench/scenarios/five_hundred_robots.toml: 500 robots on 300 m x 300 m (1501 x 1501 points, h = 0.2 m),
  60 obstacles.

Robots keep the Section 4 parameters (Tables 1-2) and start on a lattice with 1.5 m spacing in the middle of
the domain, with seeded random headings; obstacles are placed at random, at least 3 m from every start.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

HERE = Path(__file__).resolve().parent / "scenarios"


def scenario_text(
    name: str,
    description: str,
    side_m: float,
    spacing_m: float,
    robots: int,
    columns: int,
    obstacles: int,
    seed: int,
) -> str:
    """The TOML text of a lattice-start benchmark scenario (see the module docstring)."""
    rng = random.Random(seed)
    rows = math.ceil(robots / columns)
    pitch = 1.5
    x0 = side_m / 2 - pitch * (columns - 1) / 2
    y0 = side_m / 2 - pitch * (rows - 1) / 2
    starts = [(x0 + pitch * (k % columns), y0 + pitch * (k // columns)) for k in range(robots)]
    points = []
    while len(points) < obstacles:
        p = (rng.uniform(2.0, side_m - 2.0), rng.uniform(2.0, side_m - 2.0))
        if all(math.dist(p, s) > 3.0 for s in starts) and all(math.dist(p, q) > 2.0 for q in points):
            points.append(p)
    lines = [
        f"# Benchmark scenario written by bench/make_scenarios.py (seed {seed}); do not edit by hand.",
        f"# {description}. Section 4 robot parameters; robots start on a 1.5 m lattice in the middle.",
        f'name = "{name}"',
        f'description = "{description}"',
        "",
        "[simulation]",
        "dt_s = 0.1",
        "t_max_s = 500.0",
        "stop_at_full_coverage = true",
        'map_sharing = "component"',
        "record_robot_maps = false     # robots x grid doubles at the end: not for a benchmark",
        "record_pair_distances = false # robots^2/2 doubles a sample: not for a benchmark",
        "",
        "[controller]",
        "progress = \"paper\"           # the paper's law, as the benchmark's history measured it (docs/progress.md)",
        "",
        "[domain]",
        "min_m = [0.0, 0.0]",
        f"max_m = [{side_m}, {side_m}]",
        f"spacing_m = {spacing_m}",
        "",
        "[robot_defaults]",
        "indifference = [0.3, 0.65, 0.01, 0.01]",
        "delta = 1.0",
        "speed_gain_mps = 1.0",
        "turn_gain_radps = 1.0",
        "sensing_radius_m = 1.0",
        "avoidance_radius_m = 0.1",
        "detection_radius_m = 0.6",
        "communication_radius_m = 8.0",
        "",
        "[obstacle_defaults]",
        "avoidance_radius_m = 0.1",
        "detection_radius_m = 0.6",
        "weight_matrix = [[1.0, 0.0], [0.0, 0.5]]",
    ]
    for x, y in starts:
        lines += [
            "",
            "[[robots]]",
            f"position_m = [{x:.2f}, {y:.2f}]",
            f"heading_rad = {rng.uniform(0, 2 * math.pi):.6f}",
        ]
    for x, y in points:
        lines += ["", "[[obstacles]]", f"position_m = [{x:.2f}, {y:.2f}]"]
    return "\n".join(lines) + "\n"


def write(name: str, description: str, **layout: float) -> Path:
    """Writes bench/scenarios/NAME.toml; `layout` are scenario_text's remaining arguments."""
    path = HERE / f"{name}.toml"
    path.write_text(scenario_text(name, description, **layout))
    return path


def main() -> None:
    print(
        write(
            "hundred_robots",
            "100 robots, 100 m x 100 m, h = 0.1 m, 20 point obstacles",
            side_m=100.0,
            spacing_m=0.1,
            robots=100,
            columns=10,
            obstacles=20,
            seed=100,
        )
    )
    print(
        write(
            "five_hundred_robots",
            "500 robots, 300 m x 300 m, h = 0.2 m, 60 point obstacles",
            side_m=300.0,
            spacing_m=0.2,
            robots=500,
            columns=25,
            obstacles=60,
            seed=500,
        )
    )


if __name__ == "__main__":
    main()
