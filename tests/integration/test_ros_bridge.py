"""The LCM robot controllers driving ROS 1 robots through copulacov-ros-bridge (docs/ros.md), in real time
inside a private network namespace: roscore on loopback, copulacov-ros-unicycle-sim, the bridge and one
copulacov-robot per robot (ros_loop.py).

Experiment 1 does not reach full coverage in real time within the paper's 500 s with the faithful controller
(about 75 %, README), so "coverage completes" is asserted on a small team that cannot stall short of it
(tests/integration/scenarios/wide_sensing_team.toml; test_small_team_covers_its_domain_under_ros says why),
and Experiment 1 runs for 12 s for the speed limits, the stale-pose stop, malformed input and the fused
map."""

from __future__ import annotations

import bisect
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from statistics import median

import pytest

import copulacov
from netns_helpers import SCENARIOS, in_namespace, requires_namespaces
from ros_loop import BAD_INPUT_REPORTS, FORGED_SPEED_MPS

HERE = Path(__file__).resolve().parent
PACKAGE_DIR = os.environ.get("COPULACOV_ROS_PACKAGE_DIR", "")


def _ros_missing() -> str:
    if not PACKAGE_DIR or not (Path(PACKAGE_DIR) / "copulacov-ros-bridge").exists():
        return (
            "the ROS 1 bridge is not built (COPULACOV_ROS_PACKAGE_DIR unset or empty): install ROS 1 with "
            "tools/setup.sh --ros and build with COPULACOV_BUILD_NODES=ON (docs/ros.md)"
        )
    if not shutil.which("roslaunch", path="/usr/bin"):
        return "roslaunch is not installed (Debian package python3-roslaunch; tools/setup.sh --ros)"
    probe = subprocess.run(
        ["/usr/bin/python3", "-c", "import rospy, nav_msgs.msg, geometry_msgs.msg"], capture_output=True
    )
    if probe.returncode != 0:
        return "rospy or the message modules are missing from /usr/bin/python3 (tools/setup.sh --ros)"
    return ""


pytestmark = [requires_namespaces, pytest.mark.skipif(bool(_ros_missing()), reason=_ros_missing())]

STALE_TIMEOUT_S = 0.2
STOP_MARGIN_S = 0.05  # the bridge's loop (~2 ms), TCP delivery and the recorder's own scheduling
MOCAP_PERIOD_S = 0.01  # the bridge's ~mocap_rate_hz, 100 Hz


def run_loop(tmp_path: Path, scenario: Path, *args: str) -> dict:
    tmp_path.mkdir(parents=True, exist_ok=True)
    out = tmp_path / "loop.json"
    proc = in_namespace(
        [
            sys.executable,
            str(HERE / "ros_loop.py"),
            "--package-dir",
            PACKAGE_DIR,
            "--scenario",
            str(scenario),
            "--out",
            str(out),
            *args,
        ],
        timeout=300,
    )
    logs = "".join(f"\n--- {p.name}\n{p.read_text()[-3000:]}" for p in tmp_path.glob("*.log"))
    assert proc.returncode == 0, proc.stdout + proc.stderr + logs
    return json.loads(out.read_text())


def check_speed_limits(result: dict, scenario) -> int:
    """Every cmd_vel within |linear.x| <= k, |angular.z| <= k_theta; returns how many moved the robot."""
    moving = 0
    for _, robot, u1, u2 in result["ros"]["twists"]:
        config = scenario.robots[robot]
        assert abs(u1) <= config.speed_gain_mps * (1 + 1e-9), (robot, u1)
        assert abs(u2) <= config.turn_gain_radps * (1 + 1e-9), (robot, u2)
        moving += u1 != 0.0 or u2 != 0.0
    return moving


def bridge_frames(result: dict) -> list[tuple[float, int]]:
    """The bridge's mocap frames that the robots answered: (the bridge's wall clock when it sent the frame,
    the frame's number), in order."""
    return sorted({(t, step) for t, _, _, _, step, _ in result["statuses"]})


def check_stop_on_stale_poses(result: dict) -> list[float]:
    """After the pose stream stopped, every robot stopped for good (zero Twists only, repeated) within the
    stale timeout (+ margin), having driven before the stop. Returns the measured delays.

    The bridge's own scheduling is not the test's to bound: when a loaded machine does not run it for a while
    (for 2 s once, seen as a gap between its mocap frames), its stop comes that much later. The allowance
    grows by the longest gap between its frames from the stop to the robot's first zero Twist, beyond the
    frame period."""
    stopped = result["poses_stopped_at"]
    frames = [t for t, _ in bridge_frames(result)]
    delays = []
    for robot in range(len(result["names"])):
        mine = [(t, u1 != 0.0 or u2 != 0.0) for t, r, u1, u2 in result["ros"]["twists"] if r == robot]
        assert any(moving for t, moving in mine if t <= stopped), f"robot {robot} was not driving"
        after = [(t, moving) for t, moving in mine if t > stopped]
        last_moving = max((t for t, moving in after if moving), default=stopped)
        zeros = [t for t, moving in after if not moving and t > last_moving]
        assert len(zeros) >= 10, f"robot {robot}: not stopped for good, or zero Twist not repeated ({len(zeros)})"
        delays.append(zeros[0] - stopped)
        gaps = [b - a for a, b in zip(frames, frames[1:]) if b > stopped and a < zeros[0]]
        frozen = max(0.0, max(gaps, default=0.0) - MOCAP_PERIOD_S)
        assert delays[-1] <= STALE_TIMEOUT_S + STOP_MARGIN_S + frozen, (
            f"robot {robot} stopped {delays[-1]:.3f} s after its poses (the bridge's frames paused "
            f"{frozen:.3f} s beyond their period meanwhile)"
        )
    return delays


def check_commands_forwarded(result: dict, robots: int) -> list[tuple[int, int]]:
    """The bridge forwards a robot's commands as they come: every one that arrives while it holds a fresh pose
    of the robot (else it stops the robot). Such are the nonzero commands a robot sent while active (it had a
    tracked frame) and that it followed with active statuses only for 0.3 s (the bridge's frames kept showing
    its pose fresh, and the command had arrived): at least that many nonzero Twists must have come out.
    Returns (such commands, nonzero Twists) per robot.

    Not a rate: a loaded machine left the robots without fresh poses 40 % of one run, when they stop
    (58 commands a second reached ROS instead of 100), and the count of such commands shrinks with it."""
    t0, stopped = result["t0"], result["poses_stopped_at"]
    counts = []
    for k in range(robots):
        details = sorted((d for d in result["status_details"] if d[1] == k), key=lambda d: d[0])
        inactive = [d[0] for d in details if not d[2]]
        sent = 0
        for t, _, active, _, _, _, u1, u2, *_ in details:
            if not active or (u1 == 0.0 and u2 == 0.0) or not t0 <= t <= stopped - 0.3:
                continue
            i = bisect.bisect_right(inactive, t)
            if i == len(inactive) or inactive[i] > t + 0.3:
                sent += 1
        twists = sum(1 for t, r, u1, u2 in result["ros"]["twists"] if r == k and t >= t0 and (u1 or u2))
        counts.append((sent, twists))
    assert all(sent <= twists for sent, twists in counts), f"(commands, nonzero Twists) per robot: {counts}"
    return counts


def check_fused_map(result: dict, cells_expected: int) -> tuple[float, int]:
    """The OccupancyGrid's covered share against the robots' own fused maps (robot_status_t): it never falls
    (coverage only grows, in the robots' maps and in the bridge's sums) and it rose while the robots drove;
    once they stood still and synchronised, it is at least every share a robot ever reported and equal to the
    best-informed robot among those whose digest shows every layer at its owner's final version (their maps
    are then the union). Returns the final share and the number of such robots.

    While the robots drive, the grid lags their maps by the time their statuses take to reach the bridge,
    which a loaded machine stretches without bound (beyond 0.1 s, seen): how far behind it is then is not
    checked, only that it catches up.

    Only the best of them: robots with equal digests do not always hold equal maps (seen here: one robot a
    few cells short of the others with the same versions, an issue of the robots' map synchronisation, not of
    the bridge), so a robot's map can fall short of the union but never exceed it."""
    grids = sorted(result["ros"]["grids"])  # by time stamp
    statuses = result["statuses"]
    assert grids and statuses
    assert all(cells == cells_expected for _, _, cells, *_ in grids), {g[2] for g in grids}
    shares = [covered / cells for _, covered, cells, *_ in grids]
    falls = [(grids[i + 1][0], a, b) for i, (a, b) in enumerate(zip(shares, shares[1:])) if b < a]
    assert not falls, f"the grid's covered share fell: {falls}"
    driving = [share for (t, *_), share in zip(grids, shares) if t < result["poses_stopped_at"]]
    assert driving and max(driving) > shares[0], f"the grid did not grow while the robots drove: {shares}"
    final_grid = shares[-1]
    best = max(s[2] for s in statuses)
    assert final_grid >= best - 1e-12, f"final grid {final_grid} below a robot's map {best}"
    last = {robot: (share, versions) for _, robot, share, _, _, versions in statuses}
    assert len(last) == len(result["names"])
    own = [last[k][1][k] for k in range(len(last))]
    complete = [share for share, versions in last.values() if versions == own]
    if complete:
        assert abs(final_grid - max(complete)) <= 0.5 / cells_expected, (final_grid, last)
    return final_grid, len(complete)


def test_small_team_covers_its_domain_under_ros(tmp_path):
    """The bridge carries a team to full coverage under ROS: the simulator's poses in, the robots' cmd_vel
    out, their statuses into the fused grid. The team runs signed (copulacov.launch keys:=DIR, docs/security.md):
    the bridge signs its frames as the bridge role, and a forged command (unsigned, or signed by robot 0 for
    robot 1) reaches no cmd_vel.

    The team (wide_sensing_team.toml) cannot stall short of full coverage, so the outcome does not depend on
    where real-time timing takes the chaotic closed loop. A run seen once on a 2.5 m team with R̃ = 0.6 m
    (every robot's map at 95.6 % for 110 s, all three robots chattering back and forth) fits the paper's
    law's rim balance (docs/progress.md, "Why the paper's law stalls"): a robot rests where (37) is zero, its
    nearest uncovered point x̃* being within R̃, and a_i of (35) nearly cancels between under-covered cells
    near the rim of its sensing disk, where S of (27) and S' are nearly zero, so those cells gain next to
    nothing. The team runs that law (progress = "paper"), and here:

    - a_i = 2 Σ h'(C* − Q)·(−S'(p))·(p̃ − x_i)·h² is a positive combination of the directions to the
      under-covered cells within R̃, so it can cancel only at a point of their convex hull, in the domain.
      There every cell is within the domain's diagonal, √2 m < R̃ = 1.6 m, and gains at least
      S(2 m²) = M (R̃² − 2)²/R̃⁴ ≈ 0.048 per second: a robot in the domain fills its whole map (its own
      layer alone) within C*/0.048 ≈ 21 s, whatever it does there.
    - Outside the domain, a_i and the gradient of (37) both point into it (every cell, and x̃*, lies beyond
      the line separating the robot from the domain), with positive weights c_k (46). Proximity (23) is zero
      (R̂ = 5 m exceeds every distance between the robots), and avoidance (18) acts only within 0.3 m of
      another robot; the robots start on three sides, 2.8 m apart (in the simulator no two came within
      0.74 m of each other before one entered the domain or coverage completed). So a robot outside the
      domain is driven into it.

    No robot can therefore rest with a cell left uncovered. The in-process simulator covers in 2.55 to 3.4 s
    from 500 perturbed starts (all headings, starts moved by up to 0.2 m); the limit of 60 s covers the
    argument's worst case (a drive of a few seconds, then 21 s) with room for a loaded machine.

    The test still fails if the bridge breaks: no start is within R̃ of the middle of the east edge, and
    robots standing at their starts cover no cell in 60 s (S at 1.5 m is too weak), so full coverage needs
    the robots to drive on the bridge's cmd_vel, with the bridge's poses (a robot without fresh poses neither
    moves nor senses). The grid has to show it, and every robot must have been sent moving Twists."""
    scenario_path = HERE / "scenarios" / "wide_sensing_team.toml"
    scenario = copulacov.load_scenario(scenario_path)
    limit = scenario.t_max_s
    from copulacov.signing import make_team

    make_team(len(scenario.robots), tmp_path / "lab", bridge=True)
    # The simulator starts once the recorder is subscribed: the recording begins before the robots move.
    result = run_loop(
        tmp_path,
        scenario_path,
        "--until-covered",
        str(limit),
        "--start-sim-after-ready",
        "--keys",
        str(tmp_path / "lab"),
        "--forge",
    )
    # Each robot's last status while driving: t, id, active, x, y, θ, u1, u2, its target, v, ρ.
    last = {d[1]: d for d in result["status_details"] if d[2]}
    assert "covered_at_s" in result, (
        f"no robot reported full coverage within {limit} s; covered shares "
        f"{sorted({s[1]: round(s[2], 4) for s in result['statuses']}.items())}; last statuses {last}"
    )
    nx, ny = scenario.domain.grid_shape
    final, complete = check_fused_map(result, nx * ny)
    assert final == 1.0 and complete >= 1
    check_speed_limits(result, scenario)
    # Every robot's first commands drive it (bang-bang, with the domain uncovered ahead of it).
    moving = [
        sum(1 for _, r, u1, u2 in result["ros"]["twists"] if r == k and (u1 != 0.0 or u2 != 0.0))
        for k in range(len(scenario.robots))
    ]
    assert all(moving), f"robots that were never sent a moving Twist: {moving}"
    # Signed: every status the listener took was the team's, and the forgeries were refused, not forwarded.
    assert result["refused_statuses"] == {kind: 0 for kind in result["refused_statuses"]}
    log = result["roslaunch_log"]
    for report in ("unsigned on COPULACOV_CMD_0", "wrong role for the channel on COPULACOV_CMD_1"):
        assert log.count(f"copulacov-ros-bridge: ignoring {report}") == 1, (
            f"'{report}' not reported once:\n{log[-3000:]}"
        )
    assert not [t for t in result["ros"]["twists"] if abs(t[2] - FORGED_SPEED_MPS) < 1e-12]
    assert "messages are not signed" not in log
    # (Once the domain is covered the robots stop by themselves, ∇ρ = 0: the stale-pose stop is checked on
    # Experiment 1, whose robots are still driving.)
    print(
        f"\ncovered at {result['covered_at_s']:.1f} s, moving Twists {moving}, "
        f"bridge CPU {100 * result['bridge_cpu_share']:.1f} %"
    )


def test_experiment1_limits_stale_stop_and_malformed_input(tmp_path):
    scenario_path = SCENARIOS / "experiment1.toml"
    scenario = copulacov.load_scenario(scenario_path)
    result = run_loop(tmp_path, scenario_path, "--run-s", "12", "--inject-bad-input")
    assert result["bridge_alive"], result["roslaunch_log"][-3000:]
    moving = check_speed_limits(result, scenario)
    assert moving > 200
    # Robot commands (1/dt) are forwarded as they come, and the robots drove on them for more than 1 s each.
    forwarded = check_commands_forwarded(result, len(scenario.robots))
    assert all(sent > 1.0 / scenario.dt_s for sent, _ in forwarded), forwarded
    # The bridge sends the robots a frame of poses every 10 ms by its own clock, which the frames carry (the
    # frame counter in the robots' statuses). A loaded machine delays some, and the bridge then skips rather
    # than bursts: the typical interval is checked, not the mean rate (77 Hz in one loaded run, whose median
    # interval was 10.0 ms).
    frames = [f for f in bridge_frames(result) if f[0] < result["poses_stopped_at"]]
    intervals = [(tb - ta) / (sb - sa) for (ta, sa), (tb, sb) in zip(frames, frames[1:])]
    assert abs(median(intervals) - MOCAP_PERIOD_S) <= 0.1 * MOCAP_PERIOD_S, median(intervals)
    assert all(any(r == k for _, r, *_ in result["statuses"]) for k in range(len(scenario.robots)))
    nx, ny = scenario.domain.grid_shape
    final, complete = check_fused_map(result, nx * ny)
    assert 0.0 < final < 1.0
    delays = check_stop_on_stale_poses(result)
    print(
        f"\ncovered {100 * final:.2f} % (as {complete} robots' maps); "
        f"stop delays {[round(d, 3) for d in delays]} s; (commands, nonzero Twists) {forwarded}; "
        f"bridge CPU {100 * result['bridge_cpu_share']:.1f} %"
    )
    # Malformed input: counted, reported once per kind, ignored. The malformed poses (three of each kind) were
    # published while the simulator was frozen, to the bridge's connected subscriber, so all of them arrived
    # (ros_recorder.py); none may count as a pose (a moving Twist after them fails check_stop_on_stale_poses).
    log = result["roslaunch_log"]
    assert result["ros"]["bad_pose_connections"] == 1, result["ros"]["bad_pose_connections"]
    assert result["ros"]["bad_poses_published"] == 9
    for kind in BAD_INPUT_REPORTS:
        kind = kind.format(name=result["names"][0])
        assert log.count(f"copulacov-ros-bridge: ignoring {kind}") == 1, f"'{kind}' not reported once:\n{log[-3000:]}"
    assert "norm 0" in log and "frame 'elsewhere'" in log
