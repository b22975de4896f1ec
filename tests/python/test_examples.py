"""Every example of examples/ runs and says what it should, on short horizons: the scripts as a user starts
them, the notebook executed cell by cell (its own asserts are the checks of what it shows)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run_example(name: str, *args: str, cwd: Path) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], cwd=cwd, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, f"{name} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_every_example_is_tested() -> None:
    tested = {
        "paper_simulation.py",
        "custom_team.py",
        "copula_families.py",
        "table3.py",
        "read_lcm_log.py",
        "section4_and_a_study.ipynb",
    }
    assert {p.name for p in EXAMPLES.iterdir() if p.suffix in (".py", ".ipynb")} == tested


def test_paper_simulation(tmp_path: Path) -> None:
    out = run_example("paper_simulation.py", "--t-max", "20", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert "paper_simulation: coverage time not reached" in out and "0 collisions" in out
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"summary.json", "run.npz", "goal.png", "trajectories.png", "coverage_error.pdf"} <= names
    assert (tmp_path / "out" / "coverage_error.pdf").read_bytes().startswith(b"%PDF")


def test_custom_team(tmp_path: Path) -> None:
    out = run_example("custom_team.py", "--t-max", "10", cwd=tmp_path)
    assert "custom_team: 10 robots" in out
    assert sum(line.strip().startswith("robot ") for line in out.splitlines()) == 10
    shares = [float(line.split(":")[1].split("%")[0]) for line in out.splitlines() if "% covered" in line]
    assert len(shares) == 5 and shares == sorted(shares) and shares[0] == 0 < shares[-1]


def test_copula_families(tmp_path: Path) -> None:
    out = run_example(
        "copula_families.py", "--runs", "2", "--t-max", "20", "--out", str(tmp_path / "out"), cwd=tmp_path
    )
    for family in ("frank", "clayton", "gumbel", "amh"):
        assert any(line.startswith(family) for line in out.splitlines()), out
    import pandas as pd

    runs = pd.read_csv(tmp_path / "out" / "runs.csv")
    assert len(runs) == 8 and set(runs["robot_defaults.copula"]) == {"frank", "clayton", "gumbel", "amh"}
    assert (tmp_path / "out" / "coverage_times.png").stat().st_size > 0


def test_table3(tmp_path: Path) -> None:
    out = run_example("table3.py", "--trials", "2", "3", "--runs", "2", "--t-max", "30", cwd=tmp_path)
    rows = [line.split() for line in out.splitlines() if line[:1].isdigit()]
    assert [row[0] for row in rows] == ["2", "3"]
    # Beside each trial: the paper's coverage time from Table 4 (trial 2: 297 s, trial 3: 147 s) and our runs.
    assert "297" in rows[0] and "147" in rows[1]


def test_read_lcm_log(tmp_path: Path) -> None:
    out = run_example("read_lcm_log.py", "--t-max", "3", cwd=tmp_path)
    assert "COPULACOV_STATUS_0" in out and "COPULACOV_MOCAP" in out
    assert "lockstep poses equal to copulacov.simulate's: True" in out
    assert "MCAP:" in out


def test_notebook(monkeypatch: pytest.MonkeyPatch) -> None:
    import nbclient
    import nbformat

    notebook = nbformat.read(EXAMPLES / "section4_and_a_study.ipynb", as_version=4)
    monkeypatch.setenv("COPULACOV_NOTEBOOK_QUICK", "1")  # the kernel inherits the environment
    client = nbclient.NotebookClient(
        notebook, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(EXAMPLES)}}
    )
    client.execute()  # raises CellExecutionError naming the cell and its traceback when one fails
    shown = [o for c in notebook.cells if c.cell_type == "code" for o in c.outputs if "data" in o]
    assert sum("image/png" in o["data"] for o in shown) >= 7  # the five figures, the ensemble's two
