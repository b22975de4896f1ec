"""The per-robot LCM system against the in-process simulator, and its behaviour in real time."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import copulacov
from netns_helpers import (
    MOCAP_RATE_HZ,
    SCENARIOS,
    assert_connected_maps_agree,
    assert_launch_equals_run,
    in_namespace,
    read_statuses,
    requires_namespaces,
)

pytestmark = requires_namespaces


@pytest.mark.parametrize(
    "scenario, t_max, overrides",
    [
        ("paper_simulation.toml", None, []),  # all the way to full coverage
        ("experiment2.toml", 10.0, ["robot_defaults.communication_radius_m=1.6"]),  # multi-hop map relay
        # A wide safety margin makes the safety layer shorten commands (53): the robots apply it alike.
        (Path(__file__).parent / "scenarios" / "small_team.toml", None, ["safety.margin_m=0.12"]),
        # The testbed's uncertainty (docs/uncertainty.md): 10 frames a step with noise, dropouts, latency and
        # slip, drawn alike by copulacov-mocap-sim and the in-process world.
        (
            "paper_simulation.toml",
            40.0,
            [
                "uncertainty.profile=optitrack_lab",
                "uncertainty.seed=3",
                "uncertainty.dropout_probability=0.2",
                "uncertainty.estimate_timeout_s=0.02",
            ],
        ),
    ],
)
def test_lockstep_reproduces_copulacov_run(copulacov_cli, tmp_path, scenario, t_max, overrides):
    path = SCENARIOS / scenario
    args = ["launch", path, "--mode", "lockstep", "--isolated", "--out", tmp_path / "launch", "--no-plots"]
    for o in overrides:
        args += ["--set", o]
    if t_max:
        args += ["--t-max", t_max]
    proc = copulacov_cli(*args)
    assert proc.returncode == 0, proc.stderr
    expected, summary = assert_launch_equals_run(tmp_path / "launch", path, overrides, t_max)
    if expected.scenario.uncertainty.active(expected.scenario.dt_s):
        assert not expected.acting.all()  # the dropouts made some robot stop
        assert not np.array_equal(expected.measured_poses, expected.poses)
    assert (summary["safety_interventions"] > 0) == any("safety" in o for o in overrides)


def test_replay_rebuilds_the_same_outputs(copulacov_cli, tmp_path):
    out = tmp_path / "launch"
    proc = copulacov_cli(
        "launch",
        SCENARIOS / "experiment1.toml",
        "--mode",
        "lockstep",
        "--isolated",
        "--out",
        out,
        "--t-max",
        "3",
        "--no-plots",
    )
    assert proc.returncode == 0, proc.stderr
    proc = copulacov_cli("replay", out / "run.lcmlog", "--out", tmp_path / "replay")
    assert proc.returncode == 0, proc.stderr
    a, b = np.load(out / "run.npz"), np.load(tmp_path / "replay" / "run.npz")
    np.testing.assert_array_equal(a["poses"], b["poses"])
    assert (tmp_path / "replay" / "trajectories.png").exists()


@pytest.mark.parametrize("name, robots", [("experiment1.toml", 3), ("experiment2.toml", 4)])
def test_realtime_run_respects_limits_and_covers(copulacov_cli, tmp_path, name, robots):
    out = tmp_path / "rt"
    proc = copulacov_cli(
        "launch", SCENARIOS / name, "--isolated", "--out", out, "--t-max", "6", "--no-plots", "--mocap-noise-m", "0.002"
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "realtime"
    assert summary["covered_fraction"] > 0.02
    assert all(b > 0 for b in summary["map_sync_bytes_per_robot"])
    statuses, frames = read_statuses(out / "run.lcmlog")
    scenario = copulacov.load_scenario(SCENARIOS / name)
    for _, st in statuses:
        robot = scenario.robots[st.robot_id]
        assert abs(st.u1_mps) <= robot.speed_gain_mps + 1e-12
        assert abs(st.u2_radps) <= robot.turn_gain_radps + 1e-12
    # The simulator sends a frame every 10 ms for 6 s of wall-clock time, each step once (the last one marked, and
    # repeated).
    sent = {f.step for _, f in frames}
    last_frame = max(f.step for _, f in frames if f.last_frame)
    assert sent == set(range(last_frame + 1)) and 300 <= last_frame <= 601, last_frame
    for i in range(robots):
        answered = [st.step for _, st in statuses if st.robot_id == i]
        # A robot controls at most once per period (dt = 0.01 s): when late it skips ticks, never bursts. How many
        # it skips, and how soon after the simulator it starts, depend on the machine's load, so only the bound is
        # asserted, and that once started it never stopped for a whole second.
        assert len(answered) <= 620, (i, len(answered))
        assert set(answered) <= sent and answered == sorted(answered), i
        assert answered[-1] == last_frame, i  # it ran to the end, and stopped on the last frame
        seconds = {s // 100 for s in answered}
        assert seconds >= set(range(min(seconds), last_frame // 100 + 1)), (i, sorted(seconds))


def test_robots_stop_while_motion_capture_is_paused(copulacov_cli, tmp_path):
    out = tmp_path / "pause"
    proc = copulacov_cli(
        "launch",
        SCENARIOS / "experiment1.toml",
        "--isolated",
        "--out",
        out,
        "--t-max",
        "5",
        "--no-plots",
        "--mocap-pause-at",
        "2",
        "--mocap-pause-for",
        "1",
    )
    assert proc.returncode == 0, proc.stderr
    statuses, frames = read_statuses(out / "run.lcmlog")
    frame_times = np.array([t for t, _ in frames]) / 1e6
    gap = np.argmax(np.diff(frame_times))
    pause_start, pause_end = frame_times[gap], frame_times[gap + 1]
    assert pause_end - pause_start > 0.9
    for robot in range(3):
        times = np.array([t / 1e6 for t, st in statuses if st.robot_id == robot])
        active = np.array([st.active for _, st in statuses if st.robot_id == robot])
        moving = np.array([st.u1_mps != 0.0 for _, st in statuses if st.robot_id == robot])
        # Within 200 ms (plus one control tick) of the last frame every command is zero ...
        late = (times > pause_start + 0.21) & (times < pause_end)
        assert late.any() and not moving[late].any() and not active[late].any()
        # ... and the robot drives again once poses return.
        after = times > pause_end + 0.1
        assert active[after].any()
    # run.npz records the pause as it happened: nobody tracked during it, and the true poses throughout, which
    # the simulator keeps publishing on COPULACOV_TRUTH while motion capture is silent.
    from copulacov_msgs import mocap_poses_t

    from copulacov.replay import log_events

    truth = [
        (e.timestamp, mocap_poses_t.decode(e.data))
        for e in log_events(out / "run.lcmlog")
        if e.channel == "COPULACOV_TRUTH"
    ]
    truth_times = np.array([ts for ts, _ in truth]) / 1e6
    assert ((truth_times > pause_start + 0.1) & (truth_times < pause_end - 0.1)).sum() > 50  # 100 Hz through it
    run = np.load(out / "run.npz")
    t = run["t"]
    start, end = pause_start - frame_times[0], pause_end - frame_times[0]
    inside = np.flatnonzero((t > start + 0.05) & (t < end - 0.05))
    assert inside.size and not run["tracked"][inside].any()
    assert run["tracked"][(t > 0.5) & (t < start - 0.1)].mean() > 0.9  # (a loaded machine may delay a frame)
    assert np.isfinite(run["poses"]).all()
    during = [np.asarray(m.x_m) for ts, m in truth if pause_start <= ts / 1e6 <= pause_end]
    for k in inside:  # each pause sample is one of the pause's true frames, not the first frame after it
        assert any(np.array_equal(run["poses"][k, :, 0], x) for x in during), t[k]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["faults"]["mocap_sim"] == {"pause_at_s": 2.0, "pause_for_s": 1.0}


GARBAGE = r"""
import json, random, sys, threading, time
sys.path[:0] = [{paths!r}]
import lcm
from copulacov.launch import launch
from copulacov_msgs import mocap_poses_t, map_sync_t, velocity_command_t

def spam():
    lc = lcm.LCM()
    rng = random.Random(3)
    channels = ["COPULACOV_MOCAP", "COPULACOV_MAP"] + [f"COPULACOV_CMD_{{i}}" for i in range(3)]
    time.sleep(1.0)
    end = time.time() + 3.0
    while time.time() < end:
        for ch in channels:
            lc.publish(ch, bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300))))
        m = mocap_poses_t(); m.num_robots = 2; m.robot_id = [0, 7]; m.x_m = [float("nan"), 1.0]
        m.y_m = [0.0, 0.0]; m.theta_rad = [0.0, 0.0]; m.tracked = [1, 1]
        lc.publish("COPULACOV_MOCAP", m.encode())
        s = map_sync_t(); s.sender_id = 1; s.num_robots = 3; s.versions = [0, 10**9, 0]; s.num_layers = 1
        s.layer_id = [5]; s.layer_version = [1]; s.layer_base_version = [0]; s.layer_cells = [1]
        s.num_cells = 1; s.cell = [-4]; s.value = [1e300]
        s.grid_nx = 160; s.grid_ny = 160
        lc.publish("COPULACOV_MAP", s.encode())
        c = velocity_command_t(); c.robot_id = 42; c.u1_mps = float("inf")
        lc.publish("COPULACOV_CMD_0", c.encode())
        # Channels only the logger and the launcher read: statuses, the truth and the scenario (a forged one
        # that parses, too: the launcher evaluates the scenario it ran, not the log's copy).
        for ch in [f"COPULACOV_STATUS_{{i}}" for i in range(3)] + ["COPULACOV_TRUTH", "COPULACOV_SCENARIO"]:
            lc.publish(ch, bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300))))
        lc.publish("COPULACOV_SCENARIO", json.dumps({{"text": "name = 1", "overrides": []}}).encode())
        time.sleep(0.01)

def forge_scenario():
    # From the start, before the launcher publishes its own: the log's first scenario is another one.
    lc = lcm.LCM()
    end = time.time() + 2.0
    while time.time() < end:
        lc.publish("COPULACOV_SCENARIO", json.dumps({{"text": {other_text!r}, "overrides": []}}).encode())
        time.sleep(0.02)

threading.Thread(target=spam, daemon=True).start()
threading.Thread(target=forge_scenario, daemon=True).start()
result = launch({scenario!r}, {out!r}, mode="realtime", t_max=6.0, plots=False)
print("REJECTED", result.summary["rejected_messages"])
"""


def test_garbage_on_every_channel_is_survived(tmp_path):
    import copulacov as pkg

    script = tmp_path / "garbage.py"
    script.write_text(
        GARBAGE.format(
            paths=str(Path(pkg.__file__).parents[1]),
            scenario=str(SCENARIOS / "experiment1.toml"),
            out=str(tmp_path / "out"),
            other_text=(SCENARIOS / "experiment2.toml").read_text(),
        )
    )
    proc = in_namespace([sys.executable, str(script)])
    assert proc.returncode == 0, proc.stderr[-2000:]
    rejected = eval(proc.stdout.split("REJECTED", 1)[1].strip())
    assert all(r > 0 for r in rejected), rejected
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["covered_fraction"] > 0.0 and summary["scenario"] == "experiment1"
    # The garbage that reached the (signed) log was refused by its reader too, and counted; and by every robot.
    assert summary["log"]["refused_envelopes"].get("unsigned", 0) > 0, summary["log"]
    assert all(r.get("unsigned", 0) > 0 for r in summary["refused_envelopes"]), summary["refused_envelopes"]


SMALL_TEAM = Path(__file__).parent / "scenarios" / "small_team.toml"


def test_lossy_links_still_cover_and_connected_maps_agree(copulacov_cli, tmp_path):
    out = tmp_path / "loss"
    proc = copulacov_cli(
        "launch", SMALL_TEAM, "--isolated", "--emulate-loss", "20", "--out", out, "--t-max", "90", "--no-plots"
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coverage_time_s"] is not None, summary
    statuses, _ = read_statuses(out / "run.lcmlog")
    assert_connected_maps_agree(statuses, copulacov.load_scenario(SMALL_TEAM))


def test_killed_robot_restarts_and_recovers_the_team_map(copulacov_cli, tmp_path):
    out = tmp_path / "kill"
    proc = copulacov_cli(
        "launch",
        SMALL_TEAM,
        "--isolated",
        "--out",
        out,
        "--t-max",
        "14",
        "--no-plots",
        "--set",
        "simulation.stop_at_full_coverage=false",
        "--set",
        "robot_defaults.communication_radius_m=5",
        "--kill-robot",
        "1@4",
        "--restart-robot",
        "1@7",
    )
    assert proc.returncode == 0, proc.stderr
    statuses, _ = read_statuses(out / "run.lcmlog")
    t0 = min(t for t, _ in statuses)
    rel = [((t - t0) / 1e6, st) for t, st in statuses]
    during = [st.robot_id for t, st in rel if 5.0 < t < 6.5]
    assert 1 not in during and 0 in during and 2 in during  # the others carry on
    after = [(t, st) for t, st in rel if st.robot_id == 1 and t > 7.0]
    assert after
    restart_t = after[0][0]
    late = [(t, st) for t, st in after if t > restart_t + 2.0]
    assert late
    t, st = late[0]
    # Its own layer holds more sensing credits (one a frame) than it took since the restart: it came back from
    # the peers.
    assert st.layer_versions[1] > (t - restart_t) * MOCAP_RATE_HZ + 100

    # And it holds the team's coverage again: at some status after that, within 5 points of a peer in range
    # (a restarted map that learnt nothing from the peers trails theirs by seven seconds of team sensing).
    # Which peer is in range when depends on the real-time trajectories, so any linked peer will do.
    def agrees_with_a_linked_peer(time_s, status):
        for tt, s in rel:
            if s.robot_id != 1 and abs(tt - time_s) < 0.1 and np.hypot(s.x_m - status.x_m, s.y_m - status.y_m) <= 5.0:
                if abs(s.covered_fraction - status.covered_fraction) < 0.05:
                    return True
        return False

    assert any(agrees_with_a_linked_peer(tt, s) for tt, s in late[::10]), [
        (round(tt, 2), round(s.covered_fraction, 3)) for tt, s in late[::50]
    ]
    # The summary records the faults as they happened, and run.npz does not carry a dead robot's last command on.
    summary = json.loads((out / "summary.json").read_text())
    done = summary["faults"]["robot_processes"]
    assert [(f["action"], f["robot"], f["planned_s"]) for f in done] == [("kill", 1, 4.0), ("restart", 1, 7.0)]
    assert 4.0 <= done[0]["at_s"] < 4.5 and 7.0 <= done[1]["at_s"] < 7.5, done
    run = np.load(out / "run.npz")
    t = run["t"]
    dead = (t > 4.6) & (t < 6.5)
    assert dead.any() and not run["reporting"][dead, 1].any() and run["reporting"][dead][:, [0, 2]].mean() > 0.9
    assert np.isnan(run["controls"][dead, 1]).all() and np.isnan(run["goal"][dead, 1]).all()
    assert (np.isfinite(run["controls"][dead][:, [0, 2]]).all(axis=-1) == run["reporting"][dead][:, [0, 2]]).all()
    assert run["reporting"][t > restart_t + 1.0, 1].mean() > 0.9


@pytest.mark.parametrize(
    "node, args, fragment",
    [
        ("copulacov-robot", ["--robot", "0"], "--scenario"),
        ("copulacov-robot", ["--scenario", "{scenario}", "--robot", "9"], "--robot 9"),
        ("copulacov-robot", ["--scenario", "{bad}", "--robot", "0"], "dt_s"),
        ("copulacov-mocap-sim", ["--scenario", "{scenario}", "--mode", "sideways"], "--mode"),
        ("copulacov-mocap-sim", ["--scenario", "{scenario}", "--dropout", "2"], "--dropout"),
        # Not a number is not a positive number, nor is infinity.
        ("copulacov-mocap-sim", ["--scenario", "{scenario}", "--t-max", "nan"], "--t-max"),
        ("copulacov-mocap-sim", ["--scenario", "{scenario}", "--t-max", "inf"], "--t-max"),
        ("copulacov-mocap-sim", ["--scenario", "{scenario}", "--dropout", "nan"], "--dropout"),
        (
            "copulacov-robot",
            ["--scenario", "{scenario}", "--robot", "0", "--stale-timeout-s", "nan"],
            "--stale-timeout-s",
        ),
    ],
)
def test_node_command_line_mistakes_exit_2(tmp_path, node, args, fragment):
    import subprocess

    from copulacov.nodes import node_executable

    bad = tmp_path / "bad.toml"
    bad.write_text((SCENARIOS / "experiment1.toml").read_text().replace("dt_s = 0.01", "dt_s = -1"))
    argv = [a.format(scenario=SCENARIOS / "experiment1.toml", bad=bad) for a in args]
    proc = subprocess.run([node_executable(node), *argv], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert fragment in proc.stderr
