"""Shared fixtures: paths of the shipped scenarios and a helper to write scenario variants."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from scenario_texts import SCENARIOS, SMALL_SCENARIO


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


@pytest.fixture
def small_scenario_path(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL_SCENARIO)
    return path
