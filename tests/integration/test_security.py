"""Only the team drives the robots (docs/security.md): in a signed lockstep run, forged and replayed messages on
every channel change nothing (the trajectories are bit for bit those of a clean run) and are counted by kind.

Every run here is inside a private network namespace (netns_helpers), so nothing reaches a real network.
"""

import json
import sys
from pathlib import Path

import numpy as np

from netns_helpers import in_namespace, requires_namespaces, run_copulacov

pytestmark = requires_namespaces

SMALL_TEAM = Path(__file__).parent / "scenarios" / "small_team.toml"

FORGER = r"""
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
# The team's own messages, the newest of each channel, to replay. The forger hears its own publications too (one
# bus): those are skipped, so every replay is of a genuine message, whatever the machine's load.
genuine = {{}}
published = set()

def frame():
    m = mocap_poses_t(); m.num_robots = 3; m.robot_id = [0, 1, 2]; m.x_m = [0.1, 0.2, 0.3]; m.y_m = [0.1, 0.2, 0.3]
    m.theta_rad = [0.0] * 3; m.tracked = [1, 1, 1]; m.step = 1
    return m

def command(robot):
    c = velocity_command_t(); c.robot_id = robot; c.u1_mps = 0.5; c.u2_radps = 1.0; c.step = 1
    return c

def heard(channel, data):
    if data not in published:
        genuine[channel] = data

def forge():
    lc = lcm.LCM()
    lc.subscribe("COPULACOV_(MOCAP|MAP|CMD_.*)", heard)
    def publish(channel, data):
        published.add(data)
        lc.publish(channel, data)
    end = time.time() + 60.0
    while time.time() < end and not done.is_set():
        lc.handle_timeout(5)
        while lc.handle_timeout(0) > 0:  # everything heard so far: the backlog never grows
            pass
        publish("COPULACOV_MOCAP", frame().encode())                                    # unsigned
        publish("COPULACOV_CMD_1", command(1).encode())
        publish("COPULACOV_MOCAP", stranger.wrap("COPULACOV_MOCAP", frame().encode()))  # bad signature
        publish("COPULACOV_MOCAP", robot0.wrap("COPULACOV_MOCAP", frame().encode()))    # wrong role
        publish("COPULACOV_CMD_1", robot0.wrap("COPULACOV_CMD_1", command(1).encode()))
        s = robot_status_t(); s.robot_id = 2; s.num_robots = 3; s.layer_versions = [0, 0, 0]; s.covered_fraction = 1.0
        publish("COPULACOV_STATUS_2", robot0.wrap("COPULACOV_STATUS_2", s.encode()))
        for channel, data in list(genuine.items()):  # replays: every robot hears the frames (MOCAP) replayed
            lc.publish(channel, data)

done = threading.Event()
threading.Thread(target=forge, daemon=True).start()
result = launch({scenario!r}, {out!r}, mode="lockstep", t_max=8.0, plots=False, keys_dir=lab)
done.set()
"""


def test_forged_and_replayed_messages_change_nothing_and_are_counted(tmp_path):
    import copulacov as pkg
    from copulacov.signing import make_team

    clean = tmp_path / "clean"
    proc = run_copulacov(
        "launch",
        str(SMALL_TEAM),
        "--mode",
        "lockstep",
        "--isolated",
        "--out",
        str(clean),
        "--t-max",
        "8",
        "--no-plots",
    )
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
    script.write_text(
        FORGER.format(
            paths=str(Path(pkg.__file__).parents[1]),
            lab=str(lab),
            tmp=str(tmp_path),
            scenario=str(SMALL_TEAM),
            out=str(out),
        )
    )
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
    proc = run_copulacov(
        "replay",
        str(out / "run.lcmlog"),
        "--out",
        str(tmp_path / "again"),
        "--no-plots",
    )
    assert proc.returncode == 0, proc.stderr
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert again["coverage_time_s"] == summary["coverage_time_s"] and again["samples"] == summary["samples"]


def test_a_restarted_robot_starts_a_new_epoch_and_is_accepted(tmp_path):
    out = tmp_path / "restart"
    proc = run_copulacov(
        "launch",
        str(SMALL_TEAM),
        "--isolated",
        "--out",
        str(out),
        "--t-max",
        "8",
        "--no-plots",
        "--set",
        "simulation.stop_at_full_coverage=false",
        "--kill-robot",
        "1@2",
        "--restart-robot",
        "1@3",
    )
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


CLIENT = r"""
import json, math, subprocess, sys, time
sys.path[:0] = [{paths!r}]
import lcm
from copulacov.nodes import node_executable
from copulacov.signing import MocapSource, Refused, Signer, Verifier, load_key, load_team
from copulacov_msgs import mocap_poses_t, robot_status_t, velocity_command_t

lab, scenario, starts = {lab!r}, {scenario!r}, {starts!r}
team = load_team(lab + "/team.toml")
robots = [subprocess.Popen([node_executable("copulacov-robot"), "--scenario", scenario, "--robot", str(k),
                            "--team", lab + "/team.toml", "--key", lab + f"/keys/robot{{k}}.key"],
                           stderr=subprocess.DEVNULL) for k in range(len(starts))]
source = MocapSource(lab + "/team.toml", lab + "/keys/mocap.key", robots=len(starts))  # the lab's client
verifier = Verifier(team)
robot0 = Signer(team, load_key(lab + "/keys/robot0.key"))
poses = {{k: tuple(p) for k, p in enumerate(starts)}}
sent = {{k: set() for k in poses}}
commands = {{k: (0.0, 0.0) for k in poses}}
statuses, refused_here = [], []

def on_message(channel, data):
    try:
        payload, sender = verifier.open(channel, data)
    except Refused as e:
        refused_here.append(e.kind)
        return
    if channel.startswith("COPULACOV_CMD_"):
        c = velocity_command_t.decode(payload)
        commands[c.robot_id] = (c.u1_mps, c.u2_radps)
    else:
        s = robot_status_t.decode(payload)
        statuses.append((s.robot_id, s.active, s.x_m, s.y_m, s.u1_mps, list(s.envelope_refused)))

source.lcm.subscribe("COPULACOV_(CMD|STATUS)_.*", on_message)
stranger = lcm.LCM()
def forged_frame():  # every robot 5 m east of where it is
    m = mocap_poses_t(); m.utime = time.time_ns() // 1000; m.num_robots = len(poses); m.robot_id = list(poses)
    m.x_m = [p[0] + 5.0 for p in poses.values()]; m.y_m = [p[1] for p in poses.values()]
    m.theta_rad = [p[2] for p in poses.values()]; m.tracked = [1] * len(poses); m.covered_fraction = 0.0
    return m

last = time.monotonic()
end = last + 6.0
while time.monotonic() < end:
    now = time.monotonic()
    h, last = now - last, now
    for k, (x, y, theta) in poses.items():  # the unicycles (17) on the latest commands
        u1, u2 = commands[k]
        poses[k] = (x + h * u1 * math.cos(theta), y + h * u1 * math.sin(theta), (theta + h * u2) % (2 * math.pi))
        sent[k].add(poses[k][:2])
    source.publish(poses)
    stranger.publish("COPULACOV_MOCAP", forged_frame().encode())                                   # unsigned
    stranger.publish("COPULACOV_MOCAP", robot0.wrap("COPULACOV_MOCAP", forged_frame().encode()))  # wrong role
    deadline = now + 0.01
    while (left := deadline - time.monotonic()) > 0:
        source.lcm.handle_timeout(max(1, int(1000 * left)))
for r in robots:
    r.terminate()
    r.wait(timeout=30)
print(json.dumps({{"statuses": statuses, "refused_here": refused_here, "final": poses, "starts": starts,
                   "sent": {{k: sorted(v) for k, v in sent.items()}}}}))
"""


def test_a_third_party_motion_capture_client_drives_the_robots(tmp_path):
    """A lab's own tracker client (here a Python loop integrating the unicycles) publishes its frames with
    copulacov.signing.MocapSource; real-time robots act on them and on nothing else: every pose a robot reports
    is one the client sent, though a stranger publishes frames 5 m away, unsigned and signed with a robot's key."""
    import copulacov as pkg
    from copulacov.signing import make_team

    lab = tmp_path / "lab"
    make_team(3, lab)
    scenario = pkg.load_scenario(SMALL_TEAM)
    starts = [(float(r.position_m[0]), float(r.position_m[1]), float(r.heading_rad)) for r in scenario.robots]
    script = tmp_path / "client.py"
    script.write_text(
        CLIENT.format(paths=str(Path(pkg.__file__).parents[1]), lab=str(lab), scenario=str(SMALL_TEAM), starts=starts)
    )
    proc = in_namespace([sys.executable, str(script)])
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["refused_here"] == [], "the client refused a robot's message"
    sent = {int(k): {tuple(p) for p in v} for k, v in result["sent"].items()}
    for k in range(3):
        mine = [s for s in result["statuses"] if s[0] == k]
        active = [s for s in mine if s[1]]
        assert len(active) > 20, f"robot {k}: {len(active)} active statuses"
        # Every pose it reports while acting is one of the client's (exactly: the frames' own doubles).
        assert all((s[2], s[3]) in sent[k] for s in active), f"robot {k} reported a pose the client never sent"
        assert any(s[4] != 0.0 for s in active), f"robot {k} never drove"
        # And it counted the stranger's frames by kind (robot_status_t.envelope_refused: unsigned, …, wrong role).
        assert mine[-1][5][0] > 0 and mine[-1][5][3] > 0, mine[-1][5]
        moved = np.hypot(
            result["final"][str(k)][0] - result["starts"][k][0], result["final"][str(k)][1] - result["starts"][k][1]
        )
        assert moved > 0.1, f"robot {k} moved {moved:.3f} m on the client's frames"
