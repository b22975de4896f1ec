"""The command line as a user meets it: results on success, one line and exit code 2 on a mistake."""

import json

import pytest

from scenario_texts import SMALL_SCENARIO


def test_run_writes_summary_arrays_and_figures(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "8", "--set", "robots[0].heading_rad=1.0")
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.iterdir()}
    assert {
        "summary.json",
        "run.npz",
        "trajectories.png",
        "distances.png",
        "coverage_error.png",
        "coverage_map.png",
        "goal.png",
    } <= names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulated_s"] == pytest.approx(8.0)
    assert summary["overrides"] == ["robots[0].heading_rad=1.0"]
    assert "coverage time" in proc.stdout and str(out) in proc.stdout


def test_no_plots(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "2", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == {"summary.json", "run.npz"}


def test_quiet_run_prints_nothing_and_still_writes(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "2", "--no-plots", "--quiet")
    assert proc.returncode == 0 and proc.stdout == "" and proc.stderr == "", proc.stderr
    assert {p.name for p in out.iterdir()} == {"summary.json", "run.npz"}


def test_no_plots_into_a_folder_of_an_earlier_run_leaves_no_stale_figure(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "2")
    assert proc.returncode == 0 and (out / "trajectories.png").exists(), proc.stderr
    proc = run_cli("run", small_scenario_path, "--out", out, "--t-max", "3", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == {"summary.json", "run.npz"}


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["run", "{bad}"], "robot_defaults.avoidance_radius_m"),
        (["run", "{missing}"], "cannot read"),
        (["run", "{small}", "--set", "simulation.bogus=1"], "unknown key"),
        (["run", "{small}", "--set", "robots[9].heading_rad=1"], "robots has 3 entries"),
        (["run", "{small}", "--t-max", "-5"], "--t-max"),
        (["run", "{small}", "--t-max", "soon"], "--t-max"),
        # Ranges that make the arithmetic meaningless: a step count beyond 10^9, gains and positions that
        # overflow the squared distances.
        (["run", "{small}", "--t-max", "1e19"], "--t-max 1e+19"),
        (["run", "{small}", "--set", "simulation.dt_s=1e-17"], "simulation.dt_s"),
        (["run", "{small}", "--set", "simulation.t_max_s=1e12"], "simulation.t_max_s"),
        (["run", "{small}", "--set", "robot_defaults.speed_gain_mps=1e300"], "speed_gain_mps"),
        (["run", "{small}", "--set", "robot_defaults.sensing_radius_m=1e300"], "sensing_radius_m"),
        (["run", "{small}", "--set", "robots[0].position_m=[1e16, 0.0]"], "outside the domain"),
        (["run", "{small}", "--set", "domain.max_m=[1e300, 1e300]"], "domain.max_m"),
        # Files that are no scenario: refused before the TOML parser sees them (a 40,000-part header crashed it
        # with a stack overflow; /dev/zero never ends; a FIFO blocks).
        (["run", "{deep}"], "dotted parts"),
        (["run", "{nested}"], "nested deeper than"),
        (["run", "/dev/zero"], "not a regular file"),
        (["run", "{folder}"], "is a directory"),
        (["run", "{small}", "--set", "robots[0].heading_rad=" + "[" * 5000], "nested deeper than"),
        # A scenario's name names its output folder: never a path.
        (["run", "{small}", "--set", 'name="/tmp/copulacov-escape"'], "not a plain name"),
        (["run", "{small}", "--set", 'name=".."'], "not a plain name"),
        (["fly"], "invalid choice"),
    ],
)
def test_mistakes_exit_2_with_one_line_and_no_output(run_cli, tmp_path, args, fragment):
    small = tmp_path / "small.toml"
    small.write_text(SMALL_SCENARIO)
    bad = tmp_path / "bad.toml"
    bad.write_text(
        SMALL_SCENARIO.replace(
            "avoidance_radius_m = 0.1\ndetection_radius_m = 0.6", "avoidance_radius_m = -1\ndetection_radius_m = 0.6", 1
        )
    )
    out = tmp_path / "out"
    deep = tmp_path / "deep.toml"
    deep.write_text("[" + ".".join(["a"] * 40000) + "]\n")
    nested = tmp_path / "nested.toml"
    nested.write_text("x = " + "[" * 100000 + "]" * 100000 + "\n")
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    paths = {
        "small": small,
        "bad": bad,
        "missing": tmp_path / "nope.toml",
        "deep": deep,
        "nested": nested,
        "folder": folder,
    }
    argv = [a.format(**paths) for a in args]
    proc = run_cli(*argv, *(["--out", out] if argv[0] == "run" else []))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert fragment in proc.stderr
    error_lines = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(error_lines) == 1
    assert not out.exists()


def test_out_pointing_at_a_file_is_a_user_error(run_cli, small_scenario_path, tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("keep me")
    proc = run_cli("run", small_scenario_path, "--out", target, "--t-max", "1")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert target.read_text() == "keep me"


SWEEP_OF_SMALL = 'name = "tiny"\nscenario = "small.toml"\n[overrides]\nsimulation.t_max_s = 1.0\n[[trials]]\nid = 1\n'


@pytest.mark.parametrize(
    "args, fragment",
    [
        # An output folder that cannot be made: refused before anything runs, with the name shortened.
        (["run", "{small}", "--out", "{long}"], "at most 255"),
        (["sweep", "{sweep}", "--out", "{long}", "--no-progress"], "at most 255"),
        (["launch", "{small}", "--out", "{long}"], "at most 255"),
        (["replay", "{log}", "--out", "{long}"], "at most 255"),
        (["run", "{small}", "--out", "{file}/sub"], "is not a directory"),
        # LCM URLs the launcher cannot open: refused before any folder or process exists.
        (["launch", "{small}", "--out", "{out}", "--lcm-url", "garbage://x"], "not an LCM provider URL"),
        (["launch", "{small}", "--out", "{out}", "--lcm-url", "udpm://no-such-address:7667"], "LCM cannot open it"),
        (["view", "{small}", "--lcm-url", "garbage://x"], "not an LCM provider URL"),
        # Replay checks its options before it reads the log or writes anything.
        (["replay", "{log}", "--out", "{out}", "--set", "domain.c_star=0.9"], "--set applies to --scenario"),
        (["replay", "{log}", "--out", "{out}", "--video", "{out}.avi"], "use a .gif or .mp4"),
        (["replay", "{log}", "--out", "{out}", "--video", "{long}.gif"], "at most 255"),
        (["view", "{small}", "--frames", "{long}"], "at most 255"),
    ],
)
def test_outputs_and_urls_that_cannot_work_are_one_line_before_anything_runs(run_cli, tmp_path, args, fragment):
    small = tmp_path / "small.toml"
    small.write_text(SMALL_SCENARIO)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP_OF_SMALL)
    log = tmp_path / "run.lcmlog"
    log.write_bytes(b"not looked at")
    file = tmp_path / "file.txt"
    file.write_text("keep me")
    long = tmp_path / ("x" * 300)
    out = tmp_path / "out"
    paths = {"small": small, "sweep": sweep, "log": log, "file": file, "long": long, "out": out}
    argv = [a.format(**paths) for a in args]
    if argv[0] == "view":
        argv[1:2] = ["--scenario", argv[1]]
    proc = run_cli(*argv)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and fragment in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and len(proc.stderr) < 400, proc.stderr
    names = {p.name for p in tmp_path.iterdir()}  # (stat of the 300-byte name itself raises)
    assert "out" not in names and long.name not in names and file.read_text() == "keep me"
    assert not list(tmp_path.glob(".partial-*")) and not list(tmp_path.glob("*.avi"))


def test_a_robot_outside_the_domain_runs_with_one_warning(run_cli, small_scenario_path, tmp_path):
    proc = run_cli(
        "run",
        small_scenario_path,
        "--set",
        "robots[0].position_m=[5.0, 1.0]",
        "--t-max",
        "1",
        "--no-plots",
        "--out",
        tmp_path / "out",
    )
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "robots[0].position_m = [5, 1] is outside the domain [0, 4] x [0, 4]" in warnings[0]
    proc = run_cli("run", small_scenario_path, "--t-max", "1", "--no-plots", "--out", tmp_path / "inside")
    assert proc.returncode == 0 and "warning" not in proc.stderr
