"""Results that cannot lie: forged messages on the network and damaged logs never turn into a false summary.

Every run here is inside a private network namespace (netns_helpers), so nothing reaches a real network.
"""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from netns_helpers import in_namespace, requires_namespaces, run_copulacov

pytestmark = requires_namespaces

SMALL_TEAM = Path(__file__).parent / "scenarios" / "small_team.toml"

# A forger on the network claims, as robot 1, that the domain is covered: once impossibly (500 %), once
# plausibly in form (99 %) but far beyond the truth.
FORGER = r"""
import sys, threading, time
sys.path[:0] = [{paths!r}]
import lcm
from copulacov.launch import launch
from copulacov_msgs import robot_status_t

def forge():
    # Through the whole run, however long a loaded machine takes to start it (claims before the first frame have
    # no truth to be checked against).
    lc = lcm.LCM()
    time.sleep(0.5)
    while not done.is_set():
        for claim in (5.0, 0.99):
            s = robot_status_t()
            s.robot_id = 1; s.active = 1; s.step = 1; s.utime = int(time.time() * 1e6)
            s.x_m = 1.0; s.y_m = 1.0; s.covered_fraction = claim
            s.num_robots = 3; s.layer_versions = [0, 0, 0]
            lc.publish("COPULACOV_STATUS_1", s.encode())
        time.sleep(0.05)

done = threading.Event()
threading.Thread(target=forge, daemon=True).start()
# Unsigned, so that the claims reach the launcher's checks (a signed run refuses them before: test_security.py).
result = launch({scenario!r}, {out!r}, mode="realtime", t_max=8.0, plots=False, signed=False)
done.set()
"""


def frames_of(log_path):
    from copulacov_msgs import mocap_poses_t

    from copulacov.replay import log_events

    out = []
    for event in log_events(log_path):
        if event.channel == "COPULACOV_MOCAP":
            m = mocap_poses_t.decode(event.data)
            out.append((m.utime, m.covered_fraction))
    return out


def test_a_robots_claim_never_ends_a_run_or_reports_coverage(tmp_path):
    import copulacov as pkg

    script = tmp_path / "forger.py"
    out = tmp_path / "out"
    script.write_text(FORGER.format(paths=str(Path(pkg.__file__).parents[1]), scenario=str(SMALL_TEAM), out=str(out)))
    proc = in_namespace([sys.executable, str(script)])
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    frames = frames_of(out / "run.lcmlog")
    span_s = (frames[-1][0] - frames[0][0]) / 1e6
    truly_covered = [(t - frames[0][0]) / 1e6 for t, c in frames if c >= 1.0]
    # The run ended on the truth (full coverage or t_max), not at the forger's first claim (0.5 s in).
    assert span_s >= 7.5 or truly_covered, (span_s, summary["coverage_time_s"])
    if truly_covered:
        assert summary["coverage_time_s"] is not None
        assert abs(summary["coverage_time_s"] - truly_covered[0]) < 1e-6
    else:
        assert summary["coverage_time_s"] is None
        assert summary["covered_fraction"] == frames[-1][1] < 1.0
    # The impossible claims are refused as malformed, the plausible-looking ones counted as implausible.
    assert summary["log"]["rejected"].get("robot_status_t", 0) >= 10, summary["log"]
    assert summary["log"]["implausible_coverage_claims"] >= 10, summary["log"]


@pytest.fixture(scope="module")
def clean_lockstep(tmp_path_factory):
    """One clean lockstep run of SMALL_TEAM, shared (read only) by the tests of damaged and forged logs. Unsigned:
    these tests are of the log reader's own checks, which a signed log's envelopes would shield."""
    out = tmp_path_factory.mktemp("lockstep") / "clean"
    proc = run_copulacov(
        "launch",
        str(SMALL_TEAM),
        "--mode",
        "lockstep",
        "--isolated",
        "--out",
        str(out),
        "--t-max",
        "6",
        "--no-plots",
        "--insecure",
    )
    assert proc.returncode == 0, proc.stderr
    return out


def replay_summary(copulacov_cli, log, out):
    proc = copulacov_cli("replay", log, "--out", out, "--no-plots")
    return proc, (json.loads((out / "summary.json").read_text()) if proc.returncode == 0 else None)


def test_a_damaged_log_gives_the_clean_result_or_one_marked_partial(copulacov_cli, clean_lockstep, tmp_path):
    clean_out = clean_lockstep
    log = clean_out / "run.lcmlog"
    proc, clean = replay_summary(copulacov_cli, log, tmp_path / "clean-replay")
    assert proc.returncode == 0, proc.stderr
    assert clean["log"]["partial"] is False and clean["log"]["skipped_bytes"] == 0 and not clean["log"]["rejected"]
    blob = log.read_bytes()
    rng = random.Random(16)
    for trial in range(6):
        damaged = bytearray(blob)
        step = rng.choice([20_000, 50_000, 150_000])
        for at in range(rng.randrange(step), len(damaged) - 64, step):
            damaged[at : at + 64] = bytes(rng.getrandbits(8) for _ in range(64))
        path = tmp_path / f"damaged-{trial}.lcmlog"
        path.write_bytes(bytes(damaged))
        proc, got = replay_summary(copulacov_cli, path, tmp_path / f"replay-{trial}")
        if proc.returncode != 0:
            # Refused with one line, never a traceback.
            assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
            continue
        same = all(got[k] == clean[k] for k in ("coverage_time_s", "covered_fraction", "collisions", "samples"))
        assert same or got["log"]["partial"], (trial, got["log"])
        # Never more coverage than the clean log holds, never earlier.
        assert got["covered_fraction"] <= clean["covered_fraction"] + 1e-12
        if got["coverage_time_s"] is not None:
            assert clean["coverage_time_s"] is not None and got["coverage_time_s"] >= clean["coverage_time_s"] - 1e-9
        if got["log"]["skipped_bytes"] or got["log"]["rejected"]:
            assert "copulacov replay:" in proc.stderr and "used" in proc.stderr, proc.stderr[-500:]


def test_a_broken_event_header_is_skipped_and_the_rest_of_the_log_is_used(copulacov_cli, clean_lockstep, tmp_path):
    clean_out = clean_lockstep
    log = clean_out / "run.lcmlog"
    proc, clean = replay_summary(copulacov_cli, log, tmp_path / "clean-replay")
    assert proc.returncode == 0, proc.stderr
    blob = bytearray(log.read_bytes())
    # Break the sync word of the first event past a tenth of the log: LCM's own reader stops there.
    sync = b"\xed\xa1\xda\x01"
    at = blob.find(sync, len(blob) // 10)
    blob[at : at + 4] = b"\x00\x00\x00\x00"
    path = tmp_path / "broken.lcmlog"
    path.write_bytes(bytes(blob))
    proc, got = replay_summary(copulacov_cli, path, tmp_path / "broken-replay")
    assert proc.returncode == 0, proc.stderr
    assert got["log"]["skipped_bytes"] > 0 and got["log"]["partial"] is True, got["log"]
    assert "partial" in proc.stderr
    # Only that event is lost: the events after it are read (far more than LCM's reader gets to).
    assert got["log"]["events"] >= clean["log"]["events"] - 1
    assert got["log"]["used_s"] > 0.0


def test_forged_messages_in_a_log_are_refused_not_counted(copulacov_cli, clean_lockstep, tmp_path):
    import lcm
    from copulacov_msgs import mocap_poses_t, robot_status_t

    clean_out = clean_lockstep
    proc, clean = replay_summary(copulacov_cli, clean_out / "run.lcmlog", tmp_path / "clean-replay")
    assert proc.returncode == 0, proc.stderr
    # A copy of the log with forged messages among the real ones: NaN poses and duplicate ids (which the
    # recorder once counted as collisions at 0 m) and a status decoded as covered_fraction = 1.5e223.
    source = lcm.EventLog(str(clean_out / "run.lcmlog"), "r")
    path = tmp_path / "forged.lcmlog"
    sink = lcm.EventLog(str(path), "w", overwrite=True)
    forged = 0
    for k, event in enumerate(source):
        sink.write_event(event.timestamp, event.channel, event.data)
        if k % 50 == 25:
            m = mocap_poses_t()
            m.num_robots = 3
            m.robot_id = [0, 0, 2]
            m.step = 7
            m.utime = event.timestamp
            m.x_m = [1.0, 1.0, float("nan")]
            m.y_m = [1.0, 1.0, 1.0]
            m.theta_rad = [0.0] * 3
            m.tracked = [1, 1, 1]
            sink.write_event(event.timestamp, "COPULACOV_MOCAP", m.encode())
            s = robot_status_t()
            s.robot_id = 1
            s.active = 1
            s.covered_fraction = 1.5e223
            s.num_robots = 3
            s.layer_versions = [0, 0, 0]
            sink.write_event(event.timestamp, "COPULACOV_STATUS_1", s.encode())
            forged += 2
    sink.close()
    proc, got = replay_summary(copulacov_cli, path, tmp_path / "forged-replay")
    assert proc.returncode == 0, proc.stderr
    assert sum(got["log"]["rejected"].values()) == forged, got["log"]
    for key in ("coverage_time_s", "covered_fraction", "collisions", "min_robot_distance", "samples"):
        assert got[key] == clean[key], key
    a, b = np.load(clean_out / "run.npz"), np.load(tmp_path / "forged-replay" / "run.npz")
    np.testing.assert_array_equal(a["poses"], b["poses"])


def test_replay_uses_the_logs_own_scenario_and_refuses_another(copulacov_cli, clean_lockstep, tmp_path):
    log = clean_lockstep / "run.lcmlog"
    proc, own = replay_summary(copulacov_cli, log, tmp_path / "own")
    assert proc.returncode == 0, proc.stderr
    # The same scenario given by its file: accepted, the same result.
    proc = copulacov_cli("replay", log, "--scenario", SMALL_TEAM, "--out", tmp_path / "same", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    same = json.loads((tmp_path / "same" / "summary.json").read_text())
    assert all(same[k] == own[k] for k in ("coverage_time_s", "covered_fraction", "samples", "collisions"))
    # Another scenario (a fourth robot; another C*) is refused in one line naming what differs; nothing is written.
    four = tmp_path / "four.toml"
    four.write_text(SMALL_TEAM.read_text() + "\n[[robots]]\nposition_m = [2.0, 2.0]\nheading_rad = 0.0\n")
    for args, fragment in (
        (["--scenario", four], "robots (entries) = 4, the log's is 3"),
        (["--scenario", SMALL_TEAM, "--set", "domain.c_star=0.9"], "domain.c_star = 0.9, the log's is 1.0"),
    ):
        out = tmp_path / "other"
        proc = copulacov_cli("replay", log, *args, "--out", out, "--no-plots")
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert fragment in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert not out.exists()


def test_a_launch_into_an_old_folder_leaves_only_its_own_results(copulacov_cli, tmp_path):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    # Staging folders of earlier launches: one whose launcher died (its lock free), one from before locks whose
    # launcher is long gone, and one of a launch still running (its lock held, here by this test).
    dead = out / ".partial-dead"
    dead.mkdir()
    (dead / ".lock").touch()
    (dead / "run.lcmlog").write_bytes(b"x" * 1_000_000)
    old = out / ".partial-old"
    old.mkdir()
    (old / "run.lcmlog").write_bytes(b"x" * 1000)
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    alive = out / ".partial-alive"
    alive.mkdir()
    held = os.open(alive / ".lock", os.O_CREAT | os.O_RDWR)
    fcntl.flock(held, fcntl.LOCK_EX)
    # An earlier run's figures: a run with --no-plots draws none, so none may be left beside its results.
    for name in ("trajectories.png", "goal.png", "coverage_map.png"):
        (out / name).write_bytes(b"an earlier run's figure")
    try:
        proc = run_copulacov(
            "launch", SMALL_TEAM, "--mode", "lockstep", "--isolated", "--out", out, "--t-max", "2", "--no-plots"
        )
        assert proc.returncode == 0, proc.stderr
        assert not dead.exists() and not old.exists() and alive.is_dir()
        assert {p.name for p in out.iterdir()} == {
            "summary.json",
            "run.npz",
            "run.lcmlog",
            "team.toml",
            ".partial-alive",
        }
    finally:
        os.close(held)


def processes_mentioning(text):
    """PIDs of the processes whose command line holds `text`."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmdline:
            found.append(int(entry.name))
    return found


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGINT])
def test_a_signal_to_the_launcher_leaves_no_process_behind(tmp_path, sig):
    # A copy of the scenario under a unique path: every process of this run has it on its command line.
    scenario = tmp_path / f"signal-{int(sig)}.toml"
    scenario.write_text(SMALL_TEAM.read_text())
    out = tmp_path / "out"
    launcher = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "copulacov",
            "launch",
            str(scenario),
            "--isolated",
            "--t-max",
            "120",
            "--out",
            str(out),
            "--no-plots",
            "--set",
            "simulation.stop_at_full_coverage=false",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        # Running: the launcher, the logger, three robots and the motion-capture simulator.
        while len(processes_mentioning(str(scenario))) < 5 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert launcher.poll() is None, launcher.stderr.read()
        time.sleep(2.0)
        os.kill(launcher.pid, sig)
        launcher.wait(60)
        deadline = time.monotonic() + 30
        while processes_mentioning(str(scenario)) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert processes_mentioning(str(scenario)) == []
    finally:
        for pid in processes_mentioning(str(scenario)):
            os.kill(pid, signal.SIGKILL)
    # The run was interrupted and says so; nothing was left half-written.
    assert not (out / "summary.json").exists()
    assert not list(out.glob(".partial-*"))
    kept = out / "interrupted-run"
    assert (kept / "run.lcmlog").stat().st_size > 0
    assert "interrupted by" in (kept / "INTERRUPTED").read_text()
    if sig != signal.SIGKILL:
        assert launcher.returncode != 0
