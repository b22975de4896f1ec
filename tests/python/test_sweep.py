"""Parameter sweeps (SPEC §6–§7): run files, report, reproducible perturbations, resume, interruption, CLI."""

from __future__ import annotations

import csv
import json
import threading
from pathlib import Path

import pytest

from copulacov.sweeps import SweepError, execution, load_sweep, report, run_sweep
from scenario_texts import SMALL_SCENARIO

SWEEP = """
name = "tiny"
scenario = "small.toml"
paper_table = "paper.csv"
runs_per_trial = 3

[overrides]
simulation.t_max_s = 10.0

[perturbation]
heading_std_rad = 0.05
position_std_m = 0.01
seed = 7

[[trials]]
id = 1
label = "delta 1"
robot_defaults.delta = 1.0

[[trials]]
id = 2
robot_defaults.delta = 2.0
robot_defaults.indifference = [0.01, 0.9, 0.01, 0.01]
"""

PAPER = "trial,paper_time_s,paper_covered_pct\n1,8.5,100\n2,10,97.5\n"


@pytest.fixture
def sweep_path(tmp_path: Path) -> Path:
    (tmp_path / "small.toml").write_text(SMALL_SCENARIO)
    (tmp_path / "paper.csv").write_text(PAPER)
    path = tmp_path / "tiny.toml"
    path.write_text(SWEEP)
    return path


def _run_files(out: Path) -> list[Path]:
    return sorted((out / "runs").glob("trial-*/run-*.json"))


def test_sweep_writes_runs_and_report(sweep_path, tmp_path):
    out = tmp_path / "out"
    outcome = run_sweep(load_sweep(sweep_path), out, workers=2, progress=False)
    assert len(outcome.ran) == 6 and not outcome.skipped
    files = _run_files(out)
    assert [f.relative_to(out).as_posix() for f in files] == [
        f"runs/trial-{t:03d}/run-{r:03d}.json" for t in (1, 2) for r in range(3)
    ]
    record = json.loads(files[0].read_text())
    assert record["trial"] == 1 and record["run"] == 0 and record["summary"]["simulated_s"] <= 10.0 + 1e-9
    assert not list(out.rglob("*.tmp"))
    with (out / "table.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["trial"] for r in rows] == ["1", "2"]
    assert rows[0]["runs"] == "3" and rows[0]["paper_time_s"] == "8.5" and rows[1]["paper_covered_pct"] == "97.5"
    # A column per swept parameter, after the label: empty where a trial does not set it.
    assert list(rows[0])[:4] == ["trial", "label", "robot_defaults.delta", "robot_defaults.indifference"]
    assert rows[0]["robot_defaults.delta"] == "1.0" and rows[0]["robot_defaults.indifference"] == ""
    assert (
        rows[1]["robot_defaults.delta"] == "2.0" and rows[1]["robot_defaults.indifference"] == "[0.01, 0.9, 0.01, 0.01]"
    )
    with (out / "runs.csv").open() as f:
        runs = list(csv.DictReader(f))
    assert [(r["trial"], r["run"]) for r in runs] == [(str(t), str(r)) for t in (1, 2) for r in range(3)]
    assert [r["robot_defaults.delta"] for r in runs] == ["1.0"] * 3 + ["2.0"] * 3
    md = (out / "table.md").read_text()
    assert md.count("\n| 1 | delta 1 |") == 1 and md.count("\n| 2 |") == 1 and "paper: time_s" in md
    assert (out / "coverage_times.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Quartiles of the coverage time, a run that does not cover counted at its time limit.
    import numpy as np

    for row in rows:
        summaries = [
            json.loads(f.read_text())["summary"] for f in files if f.parent.name == f"trial-{int(row['trial']):03d}"
        ]
        t = [s["coverage_time_s"] if s["coverage_time_s"] is not None else s["simulated_s"] for s in summaries]
        q1, med, q3 = np.percentile(t, [25, 50, 75])
        assert float(row["time_q1_s"]) == pytest.approx(q1) and float(row["time_q3_s"]) == pytest.approx(q3)
        assert float(row["time_median_s"]) == pytest.approx(med)


def test_single_run_report(sweep_path, tmp_path):
    sweep_path.write_text(SWEEP.replace("runs_per_trial = 3", "runs_per_trial = 1"))
    out = tmp_path / "out"
    run_sweep(load_sweep(sweep_path), out, progress=False)
    with (out / "table.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and {"time_s", "covered_pct", "proximity_pct", "collisions"} <= set(rows[0])


def test_perturbations_are_reproducible(sweep_path):
    a, b = load_sweep(sweep_path), load_sweep(sweep_path)
    assert [s.overrides for s in a.runs] == [s.overrides for s in b.runs]
    by = {(s.trial.id, s.run): s.overrides for s in a.runs}
    assert "robots[0].heading_rad" not in by[(1, 0)]  # run 0 is the nominal initial condition
    h = [by[(1, r)].get("robots[0].heading_rad") for r in (1, 2)]
    assert h[0] != h[1] and all(abs(x - 0.5) < 0.5 for x in h)
    assert by[(1, 1)]["robots[2].position_m"] != by[(1, 2)]["robots[2].position_m"]
    # common random numbers: run r is perturbed alike in every trial
    assert by[(1, 1)]["robots[1].heading_rad"] == by[(2, 1)]["robots[1].heading_rad"]
    sweep_path.write_text(SWEEP.replace("seed = 7", "seed = 8"))
    assert load_sweep(sweep_path).runs[1].overrides != a.runs[1].overrides


def test_runs_per_trial_from_the_command_line_extends_the_ensemble(run_cli, sweep_path, tmp_path):
    small, large = load_sweep(sweep_path), load_sweep(sweep_path, runs_per_trial=5)
    assert large.runs_per_trial == 5 and len(large.runs) == 2 * 5
    # Run r keeps its draws: the file's three runs are the first three of the larger ensemble.
    by_large = {(s.trial.id, s.run): s.overrides for s in large.runs}
    for spec in small.runs:
        assert by_large[(spec.trial.id, spec.run)] == spec.overrides
    out = tmp_path / "five"
    proc = run_cli("sweep", sweep_path, "--runs-per-trial", "5", "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert len(_run_files(out)) == 10 and "2 trials x 5 runs" in proc.stdout
    proc = run_cli("sweep", sweep_path, "--runs-per-trial", "0", "--out", tmp_path / "never")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "--runs-per-trial" in proc.stderr
    with pytest.raises(SweepError, match="--runs-per-trial 1001"):
        load_sweep(sweep_path, runs_per_trial=1001)


def test_resume_reruns_only_missing_runs(sweep_path, tmp_path):
    out = tmp_path / "out"
    sweep = load_sweep(sweep_path)
    run_sweep(sweep, out, workers=2, progress=False)
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(sweep, out, progress=False)  # never overwrites finished runs silently
    victim = out / "runs" / "trial-002" / "run-001.json"
    victim.unlink()
    broken = out / "runs" / "trial-001" / "run-002.json"
    broken.write_text("{ half written")
    before = {f: f.stat().st_mtime_ns for f in _run_files(out) if f != broken}
    outcome = run_sweep(sweep, out, workers=2, resume=True, progress=False)
    assert sorted(outcome.ran) == [(1, 2), (2, 1)] and len(outcome.skipped) == 4
    assert victim.exists() and json.loads(broken.read_text())["run"] == 2
    assert all(f.stat().st_mtime_ns == m for f, m in before.items())


def test_interruption_keeps_finished_runs(sweep_path, tmp_path, monkeypatch):
    out = tmp_path / "out"
    sweep = load_sweep(sweep_path)
    done = []
    # The worker thread does not wait for the runs it finished to be written, and a tiny run takes
    # milliseconds, so it could finish all six before the interruption. Runs after the second therefore
    # wait until the sweep has cancelled what was queued and stops its pool: the run then in progress is
    # finished and kept, the queued ones never start.
    stopping = threading.Event()
    started = []
    real_run_one, real_stop = execution.run_one, execution._LocalExecutor.stop

    def gated_run_one(*args):
        started.append(args)
        if len(started) > 2:
            assert stopping.wait(timeout=60), "the sweep never stopped its pool"
        return real_run_one(*args)

    def stop(self):
        stopping.set()
        real_stop(self)

    monkeypatch.setattr(execution, "run_one", gated_run_one)
    monkeypatch.setattr(execution._LocalExecutor, "stop", stop)

    def hook(spec, record):
        done.append((spec.trial.id, spec.run))
        if len(done) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt, match="--resume"):
        run_sweep(sweep, out, workers=1, progress=False, on_run_done=hook)
    kept = _run_files(out)
    assert len(kept) in (2, 3) and len(started) == len(kept) and not (out / "table.csv").exists()
    monkeypatch.undo()
    outcome = run_sweep(sweep, out, workers=2, resume=True, progress=False)
    assert len(outcome.skipped) == len(kept) and len(outcome.ran) == 6 - len(kept)
    assert (out / "table.csv").exists()


def test_grid_is_a_cartesian_product(sweep_path):
    text = SWEEP.split("[[trials]]")[0] + (
        '[grid]\nrobot_defaults.delta = [0.5, 1.0, 2.0]\n"simulation.map_sharing" = ["component", "none"]\n'
    )
    sweep_path.write_text(text)
    sweep = load_sweep(sweep_path)
    assert [t.id for t in sweep.trials] == [1, 2, 3, 4, 5, 6] and len(sweep.runs) == 18
    assert sweep.trials[1].overrides == {"robot_defaults.delta": 0.5, "simulation.map_sharing": "none"}


def test_cli_sweep(run_cli, sweep_path, tmp_path):
    out = tmp_path / "cli"
    proc = run_cli("sweep", sweep_path, "--workers", "2", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert len(_run_files(out)) == 6 and (out / "table.md").exists()
    assert "6 run now" in proc.stdout and "run/s" in proc.stderr  # tqdm's progress bar
    assert "\r" not in proc.stderr  # stderr is a pipe: plain lines
    proc = run_cli("sweep", sweep_path, "--out", out, "--resume", "--no-progress")
    assert proc.returncode == 0 and "0 run now, 6 kept" in proc.stdout
    proc = run_cli("sweep", sweep_path, "--out", out, "--resume", "--quiet")
    assert proc.returncode == 0 and proc.stdout == "" and proc.stderr == ""


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda s: "bogus = 1\n" + s, "unknown key 'bogus' (known: name"),
        (lambda s: s.replace("seed = 7", "seed = 7\nsigma = 1"), "perturbation: unknown key 'sigma'"),
        (lambda s: s.replace("robot_defaults.delta = 2.0", "robot_defaults.deltaa = 2.0"), "trial 2"),
        (lambda s: s.replace("robot_defaults.delta = 1.0", "robot_defaults.delta = -1.0"), "trial 1"),
        (lambda s: s.replace('"small.toml"', '"nope.toml"'), "no such file"),
        (lambda s: s.replace("runs_per_trial = 3", "runs_per_trial = 0"), "runs_per_trial"),
        (lambda s: s.replace("seed = 7", ""), "seed is required"),
        (lambda s: s.replace("id = 2", "id = 1"), "trial id 1 appears more than once"),
        (lambda s: s.replace("[[trials]]", "[[trial]]"), "unknown key 'trial'"),
        (lambda s: s + "\n[grid]\nrobot_defaults.delta = [1.0]\n", "exactly one of"),
        (lambda s: s + "\n[[[oops", "invalid TOML"),
        (lambda s: s.replace('"paper.csv"', '"missing.csv"'), "paper_table"),
        # A sweep's name names its output folder: never a path.
        (lambda s: s.replace('name = "tiny"', 'name = "../up"'), "not a plain name"),
        (lambda s: s.replace('name = "tiny"', 'name = "/tmp/escape"'), "not a plain name"),
        (lambda s: s + "\nx = " + "[" * 5000 + "]" * 5000 + "\n", "invalid TOML"),
        # Each key's type and range, the message quoting the value as the file writes it.
        (lambda s: s.replace("id = 2", 'id = "2"'), 'trials[1].id = "2": expected an integer in 0..999'),
        (lambda s: s.replace("heading_std_rad = 0.05", "heading_std_rad = nan"), "heading_std_rad = nan: expected a"),
        (
            lambda s: s.replace("[overrides]\nsimulation.t_max_s = 10.0", "overrides = true"),
            "overrides = true: expected a table",
        ),
        (lambda s: s.split("[[trials]]")[0] + "[grid]\nrobot_defaults.delta = []\n", "grid.robot_defaults.delta = []"),
    ],
)
def test_cli_rejects_bad_sweep_files(run_cli, sweep_path, tmp_path, edit, fragment):
    sweep_path.write_text(edit(SWEEP))
    out = tmp_path / "never"
    proc = run_cli("sweep", sweep_path, "--out", out)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert fragment in proc.stderr
    assert not out.exists()


def test_cli_dask_needs_scheduler(run_cli, sweep_path, tmp_path):
    proc = run_cli("sweep", sweep_path, "--executor", "dask", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "--scheduler" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    "options, fragment",
    [
        ({"scheduler": "tcp://127.0.0.1:1"}, "--scheduler applies to --executor dask only"),
        ({"executor": "ray"}, "--executor ray: expected local or dask"),
        ({"workers": 0}, "--workers 0"),
        ({"out": "{file}"}, "exists and is not a directory"),
        ({"out": "{file}/sub"}, "is not a directory"),
    ],
)
def test_run_sweep_refuses_options_that_cannot_work_before_anything_runs(sweep_path, tmp_path, options, fragment):
    (tmp_path / "file").write_text("keep me")
    options = dict(options)
    out = Path(options.pop("out", str(tmp_path / "o")).format(file=tmp_path / "file"))
    with pytest.raises(SweepError, match=fragment):
        run_sweep(load_sweep(sweep_path), out, progress=False, **options)
    assert not (tmp_path / "o").exists() and (tmp_path / "file").read_text() == "keep me"


def test_dask_missing_says_how_to_install(sweep_path, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    with pytest.raises(SweepError, match=r"pip install copulacov\[dask\]"):
        run_sweep(load_sweep(sweep_path), tmp_path / "o", executor="dask", scheduler="tcp://127.0.0.1:1")


def _comparable(out: Path) -> dict:
    records = {}
    for f in _run_files(out):
        summary = json.loads(f.read_text())["summary"]
        records[f.relative_to(out).as_posix()] = {
            k: v for k, v in summary.items() if k not in ("wall_s", "realtime_factor")
        }
    return records


def test_dask_executor_matches_local(run_cli, sweep_path, tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep = load_sweep(sweep_path)
    run_sweep(sweep, tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=2,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=None,
    ) as cluster:
        run_sweep(sweep, tmp_path / "dask", executor="dask", scheduler=cluster.scheduler_address, progress=False)
        proc = run_cli(
            "sweep",
            sweep_path,
            "--executor",
            "dask",
            "--scheduler",
            cluster.scheduler_address,
            "--out",
            tmp_path / "dask-cli",
            "--no-progress",
        )
        assert proc.returncode == 0, proc.stderr
    local, dask = _comparable(tmp_path / "local"), _comparable(tmp_path / "dask")
    assert len(local) == 6 and local == dask == _comparable(tmp_path / "dask-cli")


def test_common_draws_by_default_independent_trials_and_uncertainty_seeds(sweep_path):
    common = load_sweep(sweep_path)
    by = {(r.trial.id, r.run): r.overrides for r in common.runs}
    # Common random numbers: run r of both trials starts from the same perturbation.
    assert by[(1, 1)]["robots[0].heading_rad"] == by[(2, 1)]["robots[0].heading_rad"]
    assert "uncertainty.seed" not in by[(1, 1)]
    sweep_path.write_text(
        SWEEP.replace("seed = 7", "seed = 7\nindependent_trials = true\nvary_uncertainty_seed = true")
    )
    independent = load_sweep(sweep_path)
    by = {(r.trial.id, r.run): r.overrides for r in independent.runs}
    assert by[(1, 1)]["robots[0].heading_rad"] != by[(2, 1)]["robots[0].heading_rad"]
    seeds = [by[(t, r)]["uncertainty.seed"] for t in (1, 2) for r in range(3)]
    assert len(set(seeds)) == 6 and all(0 <= s < 2**63 for s in seeds)
    assert load_sweep(sweep_path).runs[4].overrides == independent.runs[4].overrides  # reproducible
    assert "drawn independently for every trial" in report._markdown(independent, [], [], {})


def test_uncertainty_seeds_alone_make_an_ensemble(sweep_path):
    text = SWEEP.replace("heading_std_rad = 0.05\nposition_std_m = 0.01\n", "vary_uncertainty_seed = true\n")
    sweep_path.write_text(text)
    runs = load_sweep(sweep_path).runs
    assert len({r.overrides["uncertainty.seed"] for r in runs if r.trial.id == 1}) == 3
    sweep_path.write_text(text.replace("vary_uncertainty_seed = true", "vary_uncertainty_seed = 1"))
    with pytest.raises(SweepError, match="vary_uncertainty_seed = 1: expected true or false"):
        load_sweep(sweep_path)


def test_a_binary_sweep_file_or_paper_table_is_one_line(run_cli, sweep_path, tmp_path):
    out = tmp_path / "never"
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    proc = run_cli("sweep", binary, "--out", out)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "not a UTF-8" in proc.stderr, proc.stderr
    (sweep_path.parent / "paper.csv").write_bytes(b"trial,x\n\xff\xfe\x00\n")
    proc = run_cli("sweep", sweep_path, "--out", out)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "not a UTF-8" in proc.stderr, proc.stderr
    assert not out.exists()


def test_sweep_files_follow_the_users_umask(run_cli, sweep_path, tmp_path):
    import stat
    import subprocess
    import sys

    out = tmp_path / "out"
    # A child with umask 027 (group may read, others nothing): its files are 0640, not mkstemp's 0600.
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "import os, sys; os.umask(0o027); from copulacov.cli import main; sys.exit(main(sys.argv[1:]))",
            "sweep",
            str(sweep_path),
            "--out",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    files = [p for p in out.rglob("*") if p.is_file()]
    assert files
    for p in files:
        assert stat.S_IMODE(p.stat().st_mode) == 0o640, (p, oct(p.stat().st_mode))


def _mtimes(out: Path) -> dict[Path, int]:
    return {f: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()}


def test_resume_refuses_a_folder_of_another_sweep_or_of_a_changed_base(run_cli, sweep_path, tmp_path):
    out = tmp_path / "out"
    run_sweep(load_sweep(sweep_path), out, workers=2, progress=False)
    before = _mtimes(out)
    record = json.loads((out / "runs" / "trial-001" / "run-000.json").read_text())
    assert 'name = "small"' in record["scenario"]
    assert len(record["scenario_sha256"]) == 64

    # Another sweep file (same name, other parameters): same overrides keys, other values.
    other = sweep_path.with_name("other.toml")
    other.write_text(SWEEP.replace("robot_defaults.delta = 1.0", "robot_defaults.delta = 3.0"))
    with pytest.raises(SweepError, match=r"trial-001.*robots\[0\]\.delta = 1\.0, this sweep has 3\.0"):
        run_sweep(load_sweep(other), out, resume=True, progress=False)

    # The same sweep file after its base scenario changed: the overrides are the same, the runs are not.
    base = sweep_path.with_name("small.toml")
    base.write_text(base.read_text().replace("communication_radius_m = 3.0", "communication_radius_m = 2.5"))
    with pytest.raises(SweepError, match=r"communication_radius_m = 3\.0, this sweep has 2\.5.*base scenario"):
        run_sweep(load_sweep(sweep_path), out, resume=True, progress=False)
    proc = run_cli("sweep", sweep_path, "--out", out, "--resume", "--no-progress")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "communication_radius_m" in proc.stderr and "choose another --out" in proc.stderr
    assert _mtimes(out) == before  # nothing was overwritten, the old table keeps its own runs


def test_resume_refuses_runs_the_sweep_does_not_have_or_cannot_check(sweep_path, tmp_path):
    out = tmp_path / "out"
    sweep = load_sweep(sweep_path)
    run_sweep(sweep, out, workers=2, progress=False)
    with pytest.raises(SweepError, match="run-002.json is not a run of this sweep"):
        run_sweep(load_sweep(sweep_path, runs_per_trial=2), out, resume=True, progress=False)
    # A record that does not say what it ran (an older run format) cannot be kept as this sweep's.
    path = out / "runs" / "trial-002" / "run-001.json"
    record = json.loads(path.read_text())
    del record["scenario"], record["scenario_sha256"]
    record["format"] = 1
    path.write_text(json.dumps(record))
    with pytest.raises(SweepError, match="without the scenario it ran"):
        run_sweep(sweep, out, resume=True, progress=False)


def test_a_run_simulates_the_scenario_resolved_when_the_sweep_was_read(sweep_path, tmp_path):
    out = tmp_path / "out"
    sweep = load_sweep(sweep_path)
    # Edited while the sweep runs: the runs still simulate what was resolved, and record it.
    base = sweep_path.with_name("small.toml")
    base.write_text(base.read_text().replace("dt_s = 0.1", "dt_s = 0.05"))
    run_sweep(sweep, out, workers=2, progress=False)
    for f in _run_files(out):
        assert json.loads(f.read_text())["summary"]["options"]["dt_s"] == 0.1
