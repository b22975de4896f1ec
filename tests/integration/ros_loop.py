"""One closed loop under ROS 1 for test_ros_bridge.py, run inside a private network namespace: roslaunch
starts roscore, copulacov-ros-bridge, one copulacov-robot per robot (real time) and
copulacov-ros-unicycle-sim; ros_recorder.py (Debian's /usr/bin/python3) records the ROS side and this
process the robots' LCM status.
The loop runs until a robot reports full coverage (--until-covered) or for --run-s seconds; then the pose
stream stops (the simulator is frozen with SIGSTOP) and the robots must stop. Writes one JSON file.

With --start-sim-after-ready the simulator is started by this process, not by copulacov.launch, once the
recorder is subscribed to every topic: the robots have no poses, and do not move, before the recording
starts. With --inject-bad-input, malformed LCM messages are sent while the robots drive and malformed poses
while the simulator is frozen (ros_recorder.py says why then), and the loop waits until the bridge has
reported each kind (BAD_INPUT_REPORTS) before it shuts the bridge down. With --keys DIR (copulacov keys
--bridge) the team runs signed (copulacov.launch keys:=DIR): the statuses are opened with DIR/team.toml, and
--forge publishes, while the robots drive, an unsigned command for robot 0 and one for robot 1 signed with
robot 0's key, both with the speed FORGED_SPEED_MPS."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import lcm
from copulacov_msgs import robot_status_t, velocity_command_t

import copulacov

HERE = Path(__file__).resolve().parent
LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
MAP_LCM_URL = "udpm://239.255.76.67:7668?ttl=0&recv_buf_size=4194304"

# What the bridge reports (once per kind, "copulacov-ros-bridge: ignoring <kind> (...)") for the malformed
# input of --inject-bad-input; {name} is the first robot's ROS name.
BAD_INPUT_REPORTS = (
    "PoseStamped of {name} with a non-finite position",
    "PoseStamped of {name} with a bad quaternion",
    "PoseStamped of {name} in another frame",
    "undecodable bytes on COPULACOV_CMD_1",
    "undecodable bytes on COPULACOV_STATUS_2",
    "malformed velocity_command_t (command: unknown robot id 7)",
    "velocity_command_t beyond the speed limits",
)
FORGED_SPEED_MPS = 0.0123  # no genuine command of the test scenarios has it; a Twist with it was forged
REPORT_DEADLINE_S = 30.0  # generous: the bridge reports within milliseconds unless the machine is starved


def children(pid: int) -> dict[str, int]:
    """Our child processes of roslaunch by command name (as /proc shows it, at most 15 characters)."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        name = stat[stat.index("(") + 1 : stat.rindex(")")]
        ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
        if ppid == pid:
            found[name] = int(entry.name)
    return found


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_for(condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--package-dir", required=True, help="the copulacov ROS package (build tree)")
    parser.add_argument("--scenario", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--until-covered", type=float, default=0.0, help="run until full coverage, at most S s")
    parser.add_argument("--run-s", type=float, default=0.0, help="run for S seconds")
    parser.add_argument("--inject-bad-input", action="store_true")
    parser.add_argument("--start-sim-after-ready", action="store_true")
    parser.add_argument("--stop-phase-s", type=float, default=2.0)
    parser.add_argument("--keys", help="the team's keys: run signed")
    parser.add_argument("--forge", action="store_true", help="with --keys: publish forged commands")
    args = parser.parse_args()
    verifier = forger = None
    if args.keys:
        from copulacov.signing import Signer, Verifier, load_key, load_team

        team = load_team(Path(args.keys) / "team.toml")
        verifier = Verifier(team)
        forger = Signer(team, load_key(Path(args.keys) / "keys" / "robot0.key"))

    scenario = copulacov.load_scenario(args.scenario)
    names = [r.ros_name for r in scenario.robots]
    work = Path(args.out).parent
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PATH"] = "/usr/bin:/bin:/usr/sbin:/sbin"
    env.update(
        ROS_MASTER_URI="http://127.0.0.1:11311",
        ROS_IP="127.0.0.1",
        ROS_HOSTNAME="127.0.0.1",
        ROS_HOME=str(work / "ros_home"),
        ROS_LOG_DIR=str(work / "ros_log"),
        ROS_PACKAGE_PATH=f"{Path(args.package_dir).parent}:/usr/share",
    )

    statuses = []
    details = []  # where each robot was and was heading for, to explain a run that does not cover
    lc = lcm.LCM(LCM_URL)

    def on_status(channel, data):
        # Stamped with the time of the poses it answers (the bridge's wall clock), not with its arrival here:
        # under load this listener may fall behind. s.step: the mocap frame counter.
        try:
            if verifier:
                data = verifier.open(channel, data)[0]
            s = robot_status_t.decode(data)
        except ValueError:
            return  # the test's own malformed message (--inject-bad-input), or a refused envelope
        statuses.append((s.utime / 1e6, s.robot_id, s.covered_fraction, s.active, s.step, list(s.layer_versions)))
        details.append(
            (
                s.utime / 1e6,
                s.robot_id,
                s.active,
                s.x_m,
                s.y_m,
                s.theta_rad,
                s.u1_mps,
                s.u2_radps,
                s.nearest_x_m,
                s.nearest_y_m,
                list(s.values),
                s.goal,
            )
        )

    lc.subscribe("COPULACOV_STATUS_.*", on_status)
    listening = threading.Event()
    listening.set()

    def listen():
        while listening.is_set():
            lc.handle_timeout(50)

    listener = threading.Thread(target=listen, daemon=True)
    listener.start()

    launch_log = open(work / "roslaunch.log", "w")
    launch = subprocess.Popen(
        [
            "/usr/bin/roslaunch",
            "copulacov",
            "copulacov.launch",
            f"scenario:={Path(args.scenario).resolve()}",
            f"robots:={len(names)}",
            f"sim:={'false' if args.start_sim_after_ready else 'true'}",
            f"lcm_url:={LCM_URL}",
            f"map_lcm_url:={MAP_LCM_URL}",
            *([f"keys:={Path(args.keys).resolve()}"] if args.keys else []),
        ],
        env=env,
        stdout=launch_log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    ready = work / "recorder.ready"
    injected_file = work / "recorder.injected"
    recorder = subprocess.Popen(
        [
            "/usr/bin/python3",
            str(HERE / "ros_recorder.py"),
            "--names",
            ",".join(names),
            "--out",
            str(work / "ros_record.json"),
            "--ready",
            str(ready),
            "--injected",
            str(injected_file),
        ],
        env=env,
        stdout=open(work / "recorder.log", "w"),
        stderr=subprocess.STDOUT,
    )
    result: dict = {"names": names}
    sim = None
    sim_process = None
    try:
        deadline = time.monotonic() + 60
        while not ready.exists():
            if launch.poll() is not None or recorder.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("the ROS loop did not start: see roslaunch.log and recorder.log")
            time.sleep(0.1)
        if args.start_sim_after_ready:
            # As copulacov.launch would start it (sim:=true), with the same parameters.
            sim_process = subprocess.Popen(
                [
                    str(Path(args.package_dir) / "copulacov-ros-unicycle-sim"),
                    "__name:=copulacov_unicycle_sim",
                    f"_scenario:={Path(args.scenario).resolve()}",
                ],
                env=env,
                stdout=open(work / "sim.log", "w"),
                stderr=subprocess.STDOUT,
            )
            sim = sim_process.pid
        nodes = children(launch.pid)
        bridge = nodes.get("copulacov-ros-b")
        if not args.start_sim_after_ready:
            sim = nodes.get("copulacov-ros-u")
        if not bridge or not sim:
            raise RuntimeError(f"bridge or simulator not among roslaunch's children: {sorted(nodes)}")
        t0, cpu0 = time.time(), cpu_seconds(bridge)
        result["t0"] = t0
        injected = forged = False
        limit = args.until_covered or args.run_s
        while time.time() - t0 < limit:
            if args.until_covered and any(s[2] >= 1.0 for s in statuses):
                result["covered_at_s"] = time.time() - t0
                break
            if args.inject_bad_input and not injected and time.time() - t0 > 2.0:
                injected = True
                lc.publish("COPULACOV_CMD_1", b"\x00not a velocity_command_t")
                lc.publish("COPULACOV_STATUS_2", b"\x01\x02\x03")
                wrong = velocity_command_t()
                wrong.robot_id, wrong.u1_mps, wrong.u2_radps = 7, 0.1, 0.1
                lc.publish("COPULACOV_CMD_0", wrong.encode())
                huge = velocity_command_t()
                huge.robot_id, huge.u1_mps = 0, 50.0
                lc.publish("COPULACOV_CMD_0", huge.encode())
            if args.forge and not forged and time.time() - t0 > 1.0:
                forged = True
                for robot in (0, 1):
                    c = velocity_command_t()
                    c.robot_id, c.u1_mps = robot, FORGED_SPEED_MPS
                    channel = f"COPULACOV_CMD_{robot}"
                    lc.publish(channel, c.encode() if robot == 0 else forger.wrap(channel, c.encode()))
            if launch.poll() is not None:
                raise RuntimeError("roslaunch ended during the run (a required node died): see roslaunch.log")
            if sim_process and sim_process.poll() is not None:
                raise RuntimeError("the simulator ended during the run: see sim.log")
            time.sleep(0.02)
        time.sleep(1.0)
        result["run_s"] = time.time() - t0
        result["bridge_cpu_share"] = (cpu_seconds(bridge) - cpu0) / (time.time() - t0)
        os.kill(sim, signal.SIGSTOP)  # the pose stream stops
        result["poses_stopped_at"] = time.time()
        if args.inject_bad_input:
            # Malformed poses while no other pose is queued at the bridge: all of them arrive
            # (ros_recorder.py).
            time.sleep(args.stop_phase_s / 2)
            recorder.send_signal(signal.SIGUSR1)
            wait_for(lambda: injected_file.exists() or recorder.poll() is not None, REPORT_DEADLINE_S)
            time.sleep(args.stop_phase_s / 2)
            reports = [f"copulacov-ros-bridge: ignoring {k.format(name=names[0])}" for k in BAD_INPUT_REPORTS]
            # Each is reported once, as soon as the bridge handled it; a missing one is the test's to report.
            log = work / "roslaunch.log"
            wait_for(lambda: all(r in log.read_text() for r in reports), REPORT_DEADLINE_S)
        else:
            time.sleep(args.stop_phase_s)
        result["bridge_alive"] = launch.poll() is None and Path(f"/proc/{bridge}").exists()
        # Let the LCM listener catch up with the statuses of the stopped phase (the bridge still sends
        # frames).
        caught_up = time.monotonic() + 30
        while time.monotonic() < caught_up:
            newest = {}
            for t, robot, *_ in list(statuses):
                newest[robot] = max(t, newest.get(robot, 0.0))
            if len(newest) == len(names) and min(newest.values()) >= time.time() - 0.5:
                break
            time.sleep(0.1)
    finally:
        recorder.send_signal(signal.SIGTERM)  # before the poses resume: it records the stopped phase only
        try:
            recorder.wait(timeout=20)
        except subprocess.TimeoutExpired:
            recorder.kill()
        listening.clear()  # and so does the LCM listener
        listener.join()
        if sim:
            os.kill(sim, signal.SIGCONT)
        if sim_process:
            sim_process.send_signal(signal.SIGINT)
            try:
                sim_process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                sim_process.kill()
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
            try:
                launch.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)
        launch_log.close()
    result["statuses"] = statuses
    result["refused_statuses"] = verifier.refused if verifier else {}
    result["status_details"] = details
    result["ros"] = json.loads((work / "ros_record.json").read_text())
    result["roslaunch_log"] = (work / "roslaunch.log").read_text()
    Path(args.out).write_text(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
