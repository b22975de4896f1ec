"""Shared fixtures: paths of the shipped scenarios and a helper to write scenario variants."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


@pytest.fixture
def paper_scenario_path() -> Path:
    return SCENARIOS / "paper_simulation.toml"


@pytest.fixture
def run_cli():
    """Runs the copulacov command line in a subprocess, as a user would."""
    import subprocess

    def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "copulacov", *map(str, args)],
            capture_output=True,
            text=True,
            cwd=cwd,
            timeout=600,
        )

    return run


SMALL_SCENARIO = """
name = "small"
[simulation]
dt_s = 0.1
t_max_s = 20.0
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
grid_points = [41, 41]
[robot_defaults]
indifference = [0.3, 0.65, 0.01, 0.01]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 3.0
[[robots]]
position_m = [1.0, 1.0]
heading_rad = 0.5
[[robots]]
position_m = [3.0, 1.0]
heading_rad = 2.0
[[robots]]
position_m = [2.0, 3.0]
heading_rad = 4.0
[[obstacles]]
position_m = [2.0, 2.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.5
"""


@pytest.fixture
def small_scenario_path(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL_SCENARIO)
    return path
