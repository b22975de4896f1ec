"""copulacov.sweep from Python: the same sweep, folder and numbers as a sweep file, its run table, resume, and
one-line messages naming the argument."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

import copulacov
from copulacov.sweeps import SweepError, read_table
from scenario_texts import SMALL_SCENARIO

GRID = {"robot_defaults.delta": [0.5, 2.0], "simulation.map_sharing": ["component", "none"]}
PERTURBATION = {"heading_std_rad": 0.05, "position_std_m": 0.01, "seed": 11}

# The sweep file equivalent to sweep(base, grid=GRID, runs_per_trial=2, perturbation=PERTURBATION, t_max_s=4.0).
SWEEP_FILE = """
name = "small"
scenario = "small.toml"
runs_per_trial = 2

[overrides]
simulation.t_max_s = 4.0

[perturbation]
heading_std_rad = 0.05
position_std_m = 0.01
seed = 11

[grid]
robot_defaults.delta = [0.5, 2.0]
"simulation.map_sharing" = ["component", "none"]
"""

# Depend on the machine's speed, not on the sweep.
UNTIMED = ["wall_s"]


@pytest.fixture
def base(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL_SCENARIO)
    return path


def _grid_sweep(base: Path, **options):
    return copulacov.sweep(
        base, grid=GRID, runs_per_trial=2, perturbation=PERTURBATION, t_max_s=4.0, progress=False, **options
    )


def test_grid_gives_one_typed_row_per_run_with_the_cli_numbers(base, run_cli, tmp_path):
    table = _grid_sweep(base, out=tmp_path / "api", workers=2)
    assert len(table) == 8
    assert list(table.columns[:7]) == [
        "trial",
        "label",
        "run",
        "seed",
        "uncertainty_seed",
        "robot_defaults.delta",
        "simulation.map_sharing",
    ]
    assert {"coverage_time_s", "reached", "covered_fraction", "collisions", "steps", "wall_s"} <= set(table.columns)
    # A column per swept parameter holds the values as given (numbers, strings), not a label's text.
    assert sorted(set(table["robot_defaults.delta"])) == [0.5, 2.0]
    assert table["robot_defaults.delta"].dtype.kind == "f"
    assert sorted(set(table["simulation.map_sharing"])) == ["component", "none"]
    assert table["reached"].dtype == bool and table["trial"].dtype.kind == "i"
    assert sorted(zip(table["trial"], table["run"])) == [(t, r) for t in (1, 2, 3, 4) for r in (0, 1)]
    # The cartesian product: every combination of the two keys, once per run.
    combos = set(zip(table["robot_defaults.delta"], table["simulation.map_sharing"], table["run"]))
    assert len(combos) == 8
    assert (table["steps"] <= 40).all() and (table["t_max_s"] == 4.0).all()

    # The equivalent sweep file through the command line: the same runs and the same numbers.
    (tmp_path / "small.toml").write_text(SMALL_SCENARIO)
    sweep_file = tmp_path / "small_sweep.toml"
    sweep_file.write_text(SWEEP_FILE)
    proc = run_cli("sweep", sweep_file, "--out", tmp_path / "cli", "--no-progress", "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    cli = read_table(tmp_path / "cli")
    assert cli.drop(columns=UNTIMED).equals(table.drop(columns=UNTIMED))
    # Each run file records the same resolved scenario either way.
    for path in sorted((tmp_path / "cli" / "runs").glob("trial-*/run-*.json")):
        api_record = json.loads((tmp_path / "api" / path.relative_to(tmp_path / "cli")).read_text())
        assert json.loads(path.read_text())["scenario_sha256"] == api_record["scenario_sha256"]


def test_tables_on_disk_carry_the_parameters(base, tmp_path):
    out = tmp_path / "out"
    table = _grid_sweep(base, out=out)
    with (out / "runs.csv").open() as f:
        runs = list(csv.DictReader(f))
    assert len(runs) == 8 and runs[0]["robot_defaults.delta"] == "0.5" and runs[0]["reached"] in ("true", "false")
    for row, (_, expected) in zip(runs, table.iterrows()):
        assert float(row["covered_fraction"]) == expected["covered_fraction"]
        assert row["simulation.map_sharing"] == expected["simulation.map_sharing"]
    with (out / "table.csv").open() as f:
        trials = list(csv.DictReader(f))
    assert [(r["trial"], r["robot_defaults.delta"], r["simulation.map_sharing"]) for r in trials] == [
        ("1", "0.5", "component"),
        ("2", "0.5", "none"),
        ("3", "2.0", "component"),
        ("4", "2.0", "none"),
    ]
    assert trials[0]["runs"] == "2" and "time_median_s" in trials[0]
    # Reading the folder back gives the table the call returned.
    assert read_table(out).equals(table)


def test_without_out_nothing_is_left_and_bases_of_every_kind_run(base, tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    trials = [{"robots[0].heading_rad": 0.5}, {"robots[0].heading_rad": 1.5, "label": "turned"}]
    from_path = copulacov.sweep(str(base), trials=trials, t_max_s=2.0, progress=False)
    assert list(from_path["label"]) == ["heading_rad=0.5", "turned"]
    assert list(from_path["robots[0].heading_rad"]) == [0.5, 1.5]
    assert not list((tmp_path / "tmp").iterdir())

    class Spec:  # any object with to_toml(): the scenario text is the base
        def to_toml(self) -> str:
            return SMALL_SCENARIO

    compiled = copulacov.load_scenario(base)
    for other in (compiled, Spec()):
        table = copulacov.sweep(other, trials=trials, t_max_s=2.0, progress=False)
        cols = ["robots[0].heading_rad", "covered_fraction", "steps"]
        assert table[cols].equals(from_path[cols])
    # Two runs' headings differ, so their coverage does: the parameter reached the simulation.
    assert from_path["covered_fraction"][0] != from_path["covered_fraction"][1]


def test_resume_keeps_finished_runs(base, tmp_path):
    out = tmp_path / "out"
    first = _grid_sweep(base, out=out)
    files = sorted((out / "runs").glob("trial-*/run-*.json"))
    assert len(files) == 8
    kept = {f: f.stat().st_ino for f in files if f.name != "run-001.json" or f.parent.name != "trial-003"}
    (out / "runs" / "trial-003" / "run-001.json").unlink()
    with pytest.raises(SweepError, match=r"^out='.*': already holds 7 finished run\(s\); pass resume=True"):
        _grid_sweep(base, out=out)
    again = _grid_sweep(base, out=out, resume=True)
    assert {f: f.stat().st_ino for f in kept} == kept  # the seven kept files were not rewritten
    assert (out / "runs" / "trial-003" / "run-001.json").exists()
    assert again.drop(columns=UNTIMED).equals(first.drop(columns=UNTIMED))
    # A changed sweep does not resume into the folder.
    with pytest.raises(SweepError, match=r"^resume=True: .* choose another out$"):
        copulacov.sweep(base, grid=GRID, runs_per_trial=2, perturbation=PERTURBATION, t_max_s=3.0, out=out,
                        resume=True, progress=False)  # fmt: skip
    with pytest.raises(SweepError, match=r"resume=True needs out="):
        _grid_sweep(base, resume=True)


@pytest.mark.parametrize(
    "options, fragment",
    [
        ({"grid": {"robot_defaults.deltaa": [1.0]}}, "robot_defaults.deltaa = 1.0: unknown key"),
        ({"grid": {"robot_defaults.delta": [1.0, -1.0]}}, "trial 2: "),
        ({"grid": {"robot_defaults.delta": []}}, "sweep(): grid.robot_defaults.delta = []: expected a non-empty list"),
        ({"grid": {"robot_defaults.delta": 1.0}}, "sweep(): grid.robot_defaults.delta = 1.0: expected a non-empty"),
        ({"trials": [{"id": "x"}]}, 'sweep(): trials[0].id = "x": expected an integer in 0..999'),
        ({}, "sweep(): give exactly one of 'trials'"),
        ({"grid": GRID, "trials": [{}]}, "sweep(): give exactly one of 'trials'"),
        ({"grid": GRID, "runs_per_trial": 0}, "sweep(): runs_per_trial = 0: expected an integer in 1..1000"),
        ({"grid": GRID, "runs_per_trial": 2}, "runs_per_trial = 2 needs perturbation"),
        ({"grid": GRID, "perturbation": {"sigma": 1}}, "sweep(): perturbation: unknown key 'sigma'"),
        ({"grid": GRID, "runs_per_trial": 2, "perturbation": {"heading_std_rad": 0.1}}, "perturbation.seed is"),
        ({"grid": GRID, "name": "../up"}, 'sweep(): name = "../up": not a plain name'),
        ({"grid": GRID, "t_max_s": -1.0}, "sweep(): t_max_s = -1.0: expected a positive number"),
        ({"grid": GRID, "workers": 0}, "workers=0: must be at least 1"),
        ({"grid": GRID, "executor": "slurm"}, "executor='slurm': expected local or dask"),
        ({"grid": GRID, "executor": "dask"}, "executor='dask' needs scheduler"),
        ({"grid": GRID, "overrides": {"simulation.dt_s": "fast"}}, "simulation.dt_s"),
    ],
)
def test_a_bad_argument_is_one_line_naming_it(base, tmp_path, options, fragment):
    out = tmp_path / "never"
    with pytest.raises(SweepError) as error:
        copulacov.sweep(base, out=out, progress=False, **options)
    message = str(error.value)
    assert fragment in message and "\n" not in message
    assert not out.exists()


def test_bad_base(tmp_path, base):
    with pytest.raises(SweepError, match=r"^sweep\(\): base = .*nope.toml.*: no such file"):
        copulacov.sweep(tmp_path / "nope.toml", grid=GRID)
    with pytest.raises(SweepError, match=r"^sweep\(\): base = 42: expected a scenario path"):
        copulacov.sweep(42, grid=GRID)
    # A compiled scenario writes every robot's keys out: a [robot_defaults] override would do nothing.
    with pytest.raises(SweepError, match=r"robot_defaults.delta: a compiled Scenario .* changes nothing"):
        copulacov.sweep(copulacov.load_scenario(base), grid=GRID)


def test_without_pandas_the_table_is_a_list_of_dicts(base, tmp_path, monkeypatch):
    with_pandas = copulacov.sweep(base, grid=GRID, t_max_s=2.0, out=tmp_path / "a", progress=False)
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    rows = copulacov.sweep(base, grid=GRID, t_max_s=2.0, out=tmp_path / "b", progress=False)
    assert isinstance(rows, list) and len(rows) == 4 and all(isinstance(r, dict) for r in rows)
    assert list(rows[0]) == list(with_pandas.columns)
    assert [r["robot_defaults.delta"] for r in rows] == [0.5, 0.5, 2.0, 2.0]
    assert all(r["coverage_time_s"] is None and r["reached"] is False for r in rows)  # 2 s: never covered
    assert with_pandas["coverage_time_s"].isna().all()
    assert [r["covered_fraction"] for r in rows] == list(with_pandas["covered_fraction"])
    assert read_table(tmp_path / "b") == rows


def test_read_table_of_a_folder_without_runs(tmp_path):
    with pytest.raises(SweepError, match=r"runs.csv: no run table"):
        read_table(tmp_path)
