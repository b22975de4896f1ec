"""Helpers of the multi-process tests: every run happens inside a private network namespace."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
MOCAP_RATE_HZ = 100.0  # copulacov-mocap-sim's real-time frame rate for a scenario without [uncertainty]


def _namespaces_work() -> bool:
    if not shutil.which("unshare"):
        return False
    flags = "-n" if os.geteuid() == 0 else "-rn"
    probe = subprocess.run(["unshare", flags, "sh", "-c", "ip link set lo up"], capture_output=True)
    return probe.returncode == 0


requires_namespaces = pytest.mark.skipif(
    not _namespaces_work(), reason="private network namespaces (unshare -n / -rn) are not available here"
)


def run_copulacov(*args: object, timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m copulacov ARGS`` with its output captured (``launch --isolated`` makes its own namespace)."""
    return subprocess.run(
        [sys.executable, "-m", "copulacov", *map(str, args)], capture_output=True, text=True, timeout=timeout
    )


def in_namespace(argv: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    """Runs argv inside a fresh private network namespace with multicast routed over loopback."""
    from copulacov.nodes import isolated_command

    return subprocess.run(isolated_command(argv), capture_output=True, text=True, timeout=timeout)


def assert_launch_equals_run(out: Path, scenario_path: Path, overrides: list[str], t_max: float | None):
    """Asserts that the lockstep launch in ``out`` recorded what ``copulacov run`` of the same scenario computes,
    to the bit; returns that run's Result and the launch's summary.json."""
    import copulacov

    expected = copulacov.simulate(copulacov.load_scenario(scenario_path, overrides), t_max=t_max)
    got = np.load(out / "run.npz")
    assert got["poses"].shape == expected.poses.shape
    # To the bit: the same floating-point operations in the same order, in one process or in many.
    for name in ("poses", "goal", "controls", "values", "covered_fraction", "sensed_covered_fraction"):
        np.testing.assert_array_equal(got[name], expected.arrays[name], err_msg=name)
    if expected.scenario.uncertainty.active(expected.scenario.dt_s):
        np.testing.assert_array_equal(got["measured_poses"], expected.measured_poses)
        np.testing.assert_array_equal(got["acting"], expected.acting)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coverage_time_s"] == expected.summary["coverage_time_s"]
    assert summary["collisions"] == expected.summary["collisions"]
    assert summary["safety_interventions"] == expected.summary["safety_interventions"]
    # The launch records the scenario it ran, as `copulacov run` does.
    assert summary["scenario_sha256"] == expected.summary["scenario_sha256"]
    assert summary["scenario_toml"] == str(got["scenario_toml"]) == expected.scenario.to_toml()
    np.testing.assert_array_equal(got["safety_intervened"], expected.safety_intervened)
    assert (out / "run.lcmlog").stat().st_size > 0
    return expected, summary


def read_statuses(log_path: Path):
    """The robots' statuses and the motion-capture frames of a launch's log: two lists of (log time in µs,
    message)."""
    from copulacov_msgs import mocap_poses_t, robot_status_t

    from copulacov.replay import log_events

    statuses, frames = [], []
    for event in log_events(log_path):  # a signed run's log, verified with the team.toml beside it
        if event.channel.startswith("COPULACOV_STATUS_"):
            statuses.append((event.timestamp, robot_status_t.decode(event.data)))
        elif event.channel == "COPULACOV_MOCAP":
            frames.append((event.timestamp, mocap_poses_t.decode(event.data)))
    return statuses, frames


def status_table(statuses, n, step_s=0.1):
    """Each robot's latest status on a regular time grid: (times, [per grid time: list of status or None])."""
    t0 = min(t for t, _ in statuses)
    t1 = max(t for t, _ in statuses)
    grid = np.arange(t0, t1, step_s * 1e6)
    by_robot = [sorted((t, st) for t, st in statuses if st.robot_id == i) for i in range(n)]
    rows, pointers = [], [0] * n
    for g in grid:
        row = []
        for i in range(n):
            seq = by_robot[i]
            while pointers[i] + 1 < len(seq) and seq[pointers[i] + 1][0] <= g:
                pointers[i] += 1
            row.append(seq[pointers[i]] if seq and seq[pointers[i]][0] <= g else None)
        rows.append(row)
    return (grid - t0) / 1e6, rows


def assert_connected_maps_agree(statuses, scenario) -> None:
    """Asserts that robots linked for half a second hold nearly the same map despite lost datagrams: their
    layer versions (in the statuses of a real-time launch's log) lag by about one map-sync period."""
    n = len(scenario.robots)
    times, rows = status_table(statuses, n)
    r_hat = scenario.robots[0].communication_radius_m
    steps_per_sync = round(0.1 / scenario.dt_s)
    # A layer's version counts its owner's sensing credits, one per motion-capture frame that tracked it (the
    # simulator's default 100 Hz): a lag of versions over MOCAP_RATE_HZ / (1 / dt) is a lag of control steps.
    frames_per_step = MOCAP_RATE_HZ * scenario.dt_s
    lags = []
    connected_for = {}
    for row in rows:
        for i in range(n):
            for j in range(i + 1, n):
                a, b = row[i], row[j]
                if a is None or b is None:
                    continue
                close = np.hypot(a[1].x_m - b[1].x_m, a[1].y_m - b[1].y_m) <= r_hat
                connected_for[(i, j)] = connected_for.get((i, j), 0) + 1 if close else 0
                if connected_for[(i, j)] >= 5:  # linked for half a second: several sync periods
                    lag = max(abs(x - y) for x, y in zip(a[1].layer_versions, b[1].layer_versions))
                    lags.append(lag / frames_per_step)
    assert len(lags) > 20
    # One sync period plus one control tick of status skew on each side for the typical sample despite 20 %
    # loss; a longer lag only where consecutive updates were lost. The lag of a sample is the worst of several
    # layers in both directions, and a map update of several datagrams is lost with any of them, so such
    # samples are not rare: 0–8 % of them in eight runs, whose 95th percentiles (4 to 8) crossed 2·sync + 2
    # in two, and in a ninth; hence a bound of 20 %.
    lags = np.asarray(lags)
    assert np.median(lags) <= steps_per_sync + 2, np.percentile(lags, [50, 90, 99])
    assert np.mean(lags > 2 * steps_per_sync + 2) <= 0.2, np.percentile(lags, [50, 90, 95, 99])
