"""Only the team drives the robots (docs/security.md): in a signed lockstep run, forged and replayed messages on
every channel change nothing (the trajectories are bit for bit those of a clean run) and are counted by kind.

Every run here is inside a private network namespace (netns_helpers), so nothing reaches a real network.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from netns_helpers import in_namespace, requires_namespaces

pytestmark = requires_namespaces

SMALL_TEAM = Path(__file__).parent / "scenarios" / "small_team.toml"

FORGER = r'''
import sys, threading, time
sys.path[:0] = [{paths!r}]
import lcm
from copulacov.launch import launch
from copulacov.signing import Signer, load_key, load_team, make_team
from copulacov_msgs import mocap_poses_t, robot_status_t, velocity_command_t

lab = {lab!r}
team = load_team(lab + "/team.toml")
robot0 = Signer(team, load_key(lab + "/keys/robot0.key"))  # a team member, forging for others
strangers, stranger_keys = make_team(3, {tmp!r} + "/strangers")
stranger = Signer(load_team(strangers), load_key(stranger_keys["mocap"]))  # the right ids, the wrong keys
captured = []

def frame():
    m = mocap_poses_t(); m.num_robots = 3; m.robot_id = [0, 1, 2]; m.x_m = [0.1, 0.2, 0.3]; m.y_m = [0.1, 0.2, 0.3]
    m.theta_rad = [0.0] * 3; m.tracked = [1, 1, 1]; m.step = 1
    return m

def command(robot):
    c = velocity_command_t(); c.robot_id = robot; c.u1_mps = 0.5; c.u2_radps = 1.0; c.step = 1
    return c

def forge():
    lc = lcm.LCM()
    lc.subscribe("COPULACOV_(MOCAP|MAP|CMD_.*)", lambda ch, data: captured.append((ch, data)))
    end = time.time() + 60.0
    while time.time() < end and not done.is_set():
        lc.handle_timeout(5)
        lc.publish("COPULACOV_MOCAP", frame().encode())                                    # unsigned
        lc.publish("COPULACOV_CMD_1", command(1).encode())
        lc.publish("COPULACOV_MOCAP", stranger.wrap("COPULACOV_MOCAP", frame().encode()))  # bad signature
        lc.publish("COPULACOV_MOCAP", robot0.wrap("COPULACOV_MOCAP", frame().encode()))    # wrong role
        lc.publish("COPULACOV_CMD_1", robot0.wrap("COPULACOV_CMD_1", command(1).encode()))
        s = robot_status_t(); s.robot_id = 2; s.num_robots = 3; s.layer_versions = [0, 0, 0]; s.covered_fraction = 1.0
        lc.publish("COPULACOV_STATUS_2", robot0.wrap("COPULACOV_STATUS_2", s.encode()))
        for channel, data in captured[-6:]:                                                # replays
            lc.publish(channel, data)

done = threading.Event()
threading.Thread(target=forge, daemon=True).start()
result = launch({scenario!r}, {out!r}, mode="lockstep", t_max=8.0, plots=False, keys_dir=lab)
done.set()
'''


def test_forged_and_replayed_messages_change_nothing_and_are_counted(tmp_path):
    import copulacov as pkg
    from copulacov.signing import make_team

    clean = tmp_path / "clean"
    proc = subprocess.run([sys.executable, "-m", "copulacov", "launch", str(SMALL_TEAM), "--mode", "lockstep",
                           "--isolated", "--out", str(clean), "--t-max", "8", "--no-plots"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    clean_summary = json.loads((clean / "summary.json").read_text())
    assert clean_summary["signed"] is True and (clean / "team.toml").is_file()
    # A clean signed run refuses nothing (LCM's own LCM_SELF_TEST datagrams in the log are not the team's).
    assert clean_summary["log"]["refused_envelopes"] == {}
    assert all(r == {} for r in clean_summary["refused_envelopes"]), clean_summary["refused_envelopes"]
    assert not list(clean.rglob("*.key"))  # the run's private keys do not outlive it

    lab = tmp_path / "lab"
    make_team(3, lab)
    out = tmp_path / "forged"
    script = tmp_path / "forger.py"
    script.write_text(FORGER.format(paths=str(Path(pkg.__file__).parents[1]), lab=str(lab), tmp=str(tmp_path),
                                    scenario=str(SMALL_TEAM), out=str(out)))
    proc = in_namespace([sys.executable, str(script)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    a, b = np.load(clean / "run.npz"), np.load(out / "run.npz")
    np.testing.assert_array_equal(a["poses"], b["poses"])
    np.testing.assert_array_equal(a["controls"], b["controls"])
    assert summary["coverage_time_s"] == clean_summary["coverage_time_s"]
    # Each robot refused every kind the forger sent it (poses: unsigned, bad signature, wrong role; replays).
    for refused in summary["refused_envelopes"]:
        for kind in ("unsigned", "bad signature", "wrong role for the channel", "replay"):
            assert refused.get(kind, 0) > 0, summary["refused_envelopes"]
    # The log's reader refused them too, the forged status among them.
    assert summary["log"]["signed"] is True
    for kind in ("unsigned", "bad signature", "wrong role for the channel", "replay"):
        assert summary["log"]["refused_envelopes"].get(kind, 0) > 0, summary["log"]
    # A later replay verifies the log with the team file beside it and gives the same result.
    proc = subprocess.run([sys.executable, "-m", "copulacov", "replay", str(out / "run.lcmlog"), "--out",
                           str(tmp_path / "again"), "--no-plots"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert again["coverage_time_s"] == summary["coverage_time_s"] and again["samples"] == summary["samples"]


def test_a_restarted_robot_starts_a_new_epoch_and_is_accepted(tmp_path):
    out = tmp_path / "restart"
    proc = subprocess.run([sys.executable, "-m", "copulacov", "launch", str(SMALL_TEAM), "--isolated", "--out",
                           str(out), "--t-max", "8", "--no-plots", "--set", "simulation.stop_at_full_coverage=false",
                           "--kill-robot", "1@2", "--restart-robot", "1@3"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    run = np.load(out / "run.npz")
    t = run["t"]
    assert summary["signed"] is True
    assert run["reporting"][t > 4.5, 1].mean() > 0.9  # its signed statuses count again after the restart
    assert all(r.get("stale epoch", 0) == 0 for r in summary["refused_envelopes"])


def test_without_keys_an_lcm_url_that_leaves_the_machine_is_refused(tmp_path):
    from copulacov.nodes import node_executable

    url = "udpm://239.255.76.67:7667?ttl=1"
    for node, args in (("copulacov-robot", ["--robot", "0"]), ("copulacov-mocap-sim", [])):
        proc = in_namespace([node_executable(node), "--scenario", str(SMALL_TEAM), *args, "--lcm-url", url])
        assert proc.returncode == 2 and "ttl > 0" in proc.stderr and "--insecure" in proc.stderr, proc.stderr
