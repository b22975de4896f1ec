"""Running a finished run again from its outputs: `copulacov run results/x`, `copulacov run results/x/summary.json`
and `copulacov run --from results/x` run the scenario the run recorded, with its time limit, and reproduce it
exactly; a summary that does not record its scenario, or whose recorded scenario was edited, is refused."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from copulacov import load_scenario


def _arrays(folder: Path) -> dict[str, np.ndarray]:
    with np.load(folder / "run.npz", allow_pickle=False) as f:
        return dict(f)


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def _one_line_error(proc, *fragments: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("copulacov: error: "), proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """The paper's scenario, 20 s of it, run once by `copulacov run` (with an override, which the record keeps)."""
    import subprocess
    import sys

    from scenario_texts import SCENARIOS

    folder = tmp_path_factory.mktemp("runs") / "paper"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "copulacov",
            "run",
            str(SCENARIOS / "paper_simulation.toml"),
            "--t-max",
            "20",
            "--set",
            "robots[0].heading_rad=2.3",
            "--no-plots",
            "--out",
            str(folder),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return folder


def test_the_recorded_scenario_is_the_resolved_one(paper_run):
    from scenario_texts import SCENARIOS

    summary = _summary(paper_run)
    expected = load_scenario(SCENARIOS / "paper_simulation.toml", ["robots[0].heading_rad=2.3"]).to_toml()
    assert summary["scenario_toml"] == expected
    assert summary["scenario_sha256"] == hashlib.sha256(expected.encode("utf-8")).hexdigest()
    assert str(_arrays(paper_run)["scenario_toml"]) == expected
    assert summary["options"]["t_max_s"] == 20.0


@pytest.mark.parametrize("how", ["folder", "summary", "from"])
def test_a_rerun_reproduces_the_run_exactly(run_cli, paper_run, tmp_path, how):
    if how == "folder":
        args, out = [paper_run, "--no-plots"], paper_run.with_name(paper_run.name + "-rerun")
    elif how == "summary":
        args, out = [paper_run / "summary.json", "--no-plots", "--out", tmp_path / "again"], tmp_path / "again"
    else:
        args, out = ["--from", paper_run, "--no-plots", "--out", tmp_path / "again"], tmp_path / "again"
    proc = run_cli("run", *args)
    assert proc.returncode == 0, proc.stderr
    original, again = _arrays(paper_run), _arrays(out)
    assert list(again) == list(original)
    for name, a in original.items():
        assert again[name].dtype == a.dtype, name
        np.testing.assert_array_equal(again[name], a, err_msg=name)
    first, second = _summary(paper_run), _summary(out)
    assert second["scenario_sha256"] == first["scenario_sha256"]
    assert second["options"]["t_max_s"] == 20.0 and second["simulated_s"] == first["simulated_s"]
    assert second["rerun_of"] == str(paper_run / "summary.json")


def test_a_rerun_takes_a_new_time_limit_and_overrides(run_cli, paper_run, tmp_path):
    proc = run_cli(
        "run", paper_run, "--t-max", "5", "--set", "controller.heading_error=half_turn", "--no-plots", "--out", tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    summary = _summary(tmp_path)
    assert summary["options"]["t_max_s"] == 5.0 and summary["options"]["heading_error"] == "half_turn"
    assert summary["scenario_sha256"] != _summary(paper_run)["scenario_sha256"]


def _copy_run(paper_run: Path, folder: Path, edit) -> Path:
    folder.mkdir()
    summary = _summary(paper_run)
    edit(summary)
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def test_a_summary_without_its_scenario_is_refused(run_cli, paper_run, tmp_path):
    folder = _copy_run(paper_run, tmp_path / "old", lambda s: s.pop("scenario_toml"))
    proc = run_cli("run", folder)
    _one_line_error(proc, str(folder / "summary.json"), "no scenario_toml")
    assert not folder.with_name("old-rerun").exists()


def test_an_edited_scenario_is_refused(run_cli, paper_run, tmp_path):
    def edit(summary):
        summary["scenario_toml"] = summary["scenario_toml"].replace("t_max_s = 500.0", "t_max_s = 400.0")

    folder = _copy_run(paper_run, tmp_path / "edited", edit)
    assert "t_max_s = 400.0" in _summary(folder)["scenario_toml"]
    proc = run_cli("run", "--from", folder / "summary.json")
    _one_line_error(proc, str(folder / "summary.json"), "does not match its scenario_sha256")


def test_what_is_not_a_run_is_refused_in_one_line(run_cli, paper_run, tmp_path):
    (tmp_path / "empty").mkdir()
    _one_line_error(run_cli("run", tmp_path / "empty"), "a folder without summary.json")
    (tmp_path / "broken.json").write_text("{ not json")
    _one_line_error(run_cli("run", tmp_path / "broken.json"), "broken.json: not a run's summary.json")
    _one_line_error(run_cli("run", "--from", tmp_path / "missing"), "missing: no such file")
    _one_line_error(run_cli("run", "scenarios/paper_simulation.toml", "--from", paper_run), "not both")
    _one_line_error(run_cli("run"), "give a scenario file")
