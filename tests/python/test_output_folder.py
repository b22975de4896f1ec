"""Which folders a run's results may be written into: new, empty, or holding only copulacov's earlier results.

A folder with anyone else's files is refused before anything runs or is written (exit 2, one line naming the
folder and the file); copulacov's own earlier results are replaced, figures a new run does not draw included.
"""

import json
import re

import pytest

from copulacov.paths import LAUNCH_NAMES, check_result_folder, shorten

FIGURES = {"trajectories.png", "distances.png", "coverage_error.png", "coverage_map.png", "goal.png"}
# What a run's summary.json holds at least (docs/run_format.md); the rest does not matter to the check.
A_SUMMARY = {"scenario": "small", "source": "small.toml", "covered_fraction": 0.5, "steps": 20}


def _one_error_line(proc):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("copulacov: error: "), proc.stderr
    return lines[0]


def test_run_refuses_a_folder_with_someone_elses_file_and_writes_nothing(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "1")
    line = _one_error_line(proc)
    assert shorten(str(out)) in line and "notes.txt" in line
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert (out / "notes.txt").read_text() == "my notes"


def test_run_refuses_a_summary_json_that_is_not_a_runs(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"accuracy": 0.93}\n')
    line = _one_error_line(run_cli("run", small_scenario_path, "--out", out, "--t-max", "1"))
    assert "summary.json" in line and "not a copulacov run" in line
    assert (out / "summary.json").read_text() == '{"accuracy": 0.93}\n'
    assert [p.name for p in out.iterdir()] == ["summary.json"]


def test_run_into_its_own_earlier_output_replaces_it_and_removes_stale_figures(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "2")
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == {"summary.json", "run.npz", *FIGURES}
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "3", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == {"summary.json", "run.npz"}
    assert json.loads((out / "summary.json").read_text())["simulated_s"] == pytest.approx(3.0)


def test_run_does_not_replace_a_launchs_log(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps(A_SUMMARY))
    (out / "run.lcmlog").write_bytes(b"a recording")
    line = _one_error_line(run_cli("run", small_scenario_path, "--out", out, "--t-max", "1"))
    assert "run.lcmlog" in line and "copulacov run would not replace" in line
    assert (out / "run.lcmlog").read_bytes() == b"a recording"
    assert (out / "summary.json").read_text() == json.dumps(A_SUMMARY)


def test_launch_refuses_a_folder_with_someone_elses_file_before_anything_starts(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    # ttl=0: were the check missing, nothing the nodes sent would leave this host.
    proc = run_cli(
        "launch", small_scenario_path, "--out", out, "--t-max", "1", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0"
    )
    line = _one_error_line(proc)
    assert shorten(str(out)) in line and "notes.txt" in line
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def _launch_folder(out):
    out.mkdir()
    (out / "summary.json").write_text(json.dumps(A_SUMMARY))
    (out / "run.npz").write_bytes(b"a record")
    (out / "team.toml").write_text("# public keys\n")
    (out / "run.lcmlog").write_bytes(b"not an LCM log")


def test_replay_of_a_launchs_log_into_its_folder_is_accepted(run_cli, tmp_path):
    out = tmp_path / "launched"
    _launch_folder(out)
    proc = run_cli("replay", out / "run.lcmlog", "--out", out)
    # The folder passes: the replay goes on to read the run's team file beside the log (and refuses that one).
    line = _one_error_line(proc)
    assert "team.toml: the team file lists no" in line, line
    assert (out / "run.lcmlog").read_bytes() == b"not an LCM log"


def test_replay_of_another_log_does_not_replace_a_launchs_folder(run_cli, tmp_path):
    out = tmp_path / "launched"
    _launch_folder(out)
    other = tmp_path / "other.lcmlog"
    other.write_bytes(b"not looked at")
    line = _one_error_line(run_cli("replay", other, "--out", out))
    assert "run.lcmlog" in line and "copulacov replay would not replace" in line


def test_replay_refuses_a_folder_with_someone_elses_file(run_cli, tmp_path):
    log = tmp_path / "run.lcmlog"
    log.write_bytes(b"not looked at")
    out = tmp_path / "out"
    out.mkdir()
    (out / "draft.md").write_text("mine")
    line = _one_error_line(run_cli("replay", log, "--out", out))
    assert shorten(str(out)) in line and "draft.md" in line
    assert [p.name for p in out.iterdir()] == ["draft.md"]


def test_new_empty_and_own_folders_are_accepted(tmp_path):
    check_result_folder(tmp_path / "new")
    check_result_folder(tmp_path)
    own = tmp_path / "own"
    own.mkdir()
    (own / "summary.json").write_text(json.dumps(A_SUMMARY))
    for name in ["run.npz", *FIGURES, "goal.svg", "goal.pdf"]:
        (own / name).write_bytes(b"")
    (own / ".partial-abc123").mkdir()  # left by a killed save
    check_result_folder(own)


def test_an_interrupted_save_without_summary_is_still_own(tmp_path):
    # Result.save moves its files into place in name order: a kill can leave figures and run.npz only.
    for name in ["coverage_error.png", "run.npz"]:
        (tmp_path / name).write_bytes(b"")
    check_result_folder(tmp_path)


def test_launch_files_are_own_only_for_the_launcher(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps(A_SUMMARY))
    (tmp_path / "run.lcmlog").write_bytes(b"")
    (tmp_path / "team.toml").write_text("")
    for folder in ("view", "failed-run", "interrupted-run"):
        (tmp_path / folder).mkdir()
    check_result_folder(tmp_path, also=LAUNCH_NAMES)
    with pytest.raises(ValueError, match="failed-run, a copulacov launch's, which copulacov run would not replace"):
        check_result_folder(tmp_path)


@pytest.mark.parametrize(
    "make, shown",
    [
        (lambda d: (d / "notes").mkdir(), "notes"),  # a folder of someone's
        (lambda d: (d / "run.npz").mkdir(), "run.npz"),  # an own name, but not a file
        (lambda d: (d / "summary.json").write_text("[1, 2]"), "summary.json"),
        (lambda d: (d / "summary.json").write_bytes(b"\xff\xfe"), "summary.json"),
        (lambda d: (d / "view").write_text("a file named like the viewer's folder"), "view"),
    ],
)
def test_what_is_not_copulacovs_is_named(tmp_path, make, shown):
    make(tmp_path)
    with pytest.raises(ValueError, match=f"--out {re.escape(shorten(str(tmp_path)))}: holds .*{shown}") as e:
        check_result_folder(tmp_path, also=LAUNCH_NAMES if shown == "view" else ())
    assert "\n" not in str(e.value)
