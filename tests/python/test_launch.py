"""Launch options that cannot work are refused before anything starts, whether launch() is called from Python or
by the command line."""

import pytest

from copulacov.launch import LaunchOptionError, launch


@pytest.mark.parametrize(
    "options, fragment",
    [
        ({"mode": "lockstep", "faults": [("kill", 0, 1.0)]}, "apply to --mode realtime only"),
        ({"mode": "lockstep", "sim_args": ["--dropout", "0.1"]}, "--mocap-dropout"),
        ({"faults": [("restart", 3, 1.0)]}, "--restart-robot 3@1: robot must be 0..2"),
        ({"faults": [("kill", 0, -2.0)]}, "time >= 0"),
        ({"loss_percent": 10.0}, "--emulate-loss needs --isolated"),
        ({"mode": "fast"}, "choose realtime or lockstep"),
        ({"lcm_url": "garbage://x"}, "not an LCM provider URL"),
        # small_scenario_path has 3 robots: a fourth one's place would be silently unused.
        ({"command_prefixes": {"robot3": ["nsenter"]}}, r"command prefix for robot3: no such process"),
    ],
)
def test_launch_refuses_options_that_cannot_work(small_scenario_path, tmp_path, monkeypatch, options, fragment):
    monkeypatch.delenv("COPULACOV_ISOLATED", raising=False)  # not in copulacov's private network namespace
    out = tmp_path / "out"
    with pytest.raises(LaunchOptionError, match=fragment):
        launch(small_scenario_path, out, **options)
    assert not out.exists()


def test_launch_refuses_an_output_folder_that_cannot_be_made(small_scenario_path, tmp_path):
    (tmp_path / "file").write_text("keep me")
    with pytest.raises(LaunchOptionError, match="is not a directory"):
        launch(small_scenario_path, tmp_path / "file" / "out")
    assert (tmp_path / "file").read_text() == "keep me"


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--kill-robot", "one@2"], "--kill-robot one@2: expected ROBOT@SECONDS"),
        (["--kill-robot", "5@2"], "--kill-robot 5@2: robot must be 0..2"),
        (["--mode", "lockstep", "--mocap-noise-m", "0.01"], "apply to --mode realtime only"),
        (["--emulate-loss", "10"], "--emulate-loss needs --isolated"),
        (["--t-max", "1e19"], "--t-max 1e+19"),
    ],
)
def test_cli_launch_refuses_options_in_one_line(run_cli, small_scenario_path, tmp_path, args, fragment):
    out = tmp_path / "out"
    proc = run_cli("launch", small_scenario_path, "--out", out, *args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert fragment in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda lab: (lab / "team.toml").write_text("[[senders]]\nid = 'x'\n"), "team.toml"),
        (lambda lab: (lab / "keys" / "robot1.key").unlink(), "no key file"),
        (lambda lab: (lab / "keys" / "mocap.key").write_text("sender = 3\n"), "mocap.key: expected sender"),
        (lambda lab: (lab / "keys" / "launcher.key").write_bytes(b"\xff\xfe"), "launcher.key: not a key file"),
    ],
)
def test_cli_launch_refuses_a_lab_folder_it_cannot_use(run_cli, small_scenario_path, tmp_path, damage, fragment):
    lab = tmp_path / "lab"
    proc = run_cli("keys", "--robots", "3", "--out", lab)
    assert proc.returncode == 0, proc.stderr
    damage(lab)
    out = tmp_path / "out"
    proc = run_cli("launch", small_scenario_path, "--out", out, "--keys", lab)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert fragment in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not out.exists()  # nothing made: no staging folder, no copy of the team file
