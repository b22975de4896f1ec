"""Rebuilding a run's arrays, summary and figures from an LCM log of the distributed system."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from copulacov._core import ScenarioError, evaluate_record
from copulacov.scenario import load_scenario
from copulacov.simulation import Result, copula_summary, scenario_arrays, uncertainty_summary

__all__ = ["SCENARIO_CHANNEL", "TRUTH_CHANNEL", "replay"]

# The launcher publishes the scenario (text, source and overrides, JSON) so that a log is self-contained.
SCENARIO_CHANNEL = "COPULACOV_SCENARIO"
# copulacov-mocap-sim's true poses under the testbed's uncertainty (COPULACOV_MOCAP carries the measurements).
TRUTH_CHANNEL = "COPULACOV_TRUTH"


def _read_events(path: Path):
    import lcm

    try:
        log = lcm.EventLog(str(path), "r")
    except (OSError, ValueError) as e:
        raise ScenarioError(f"{path}: cannot read the LCM log ({e})") from None
    yield from log


def _scenario_from_log(path: Path):
    import tempfile

    for event in _read_events(path):
        if event.channel == SCENARIO_CHANNEL:
            info = json.loads(event.data.decode())
            with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
                f.write(info["text"])
                name = f.name
            try:
                scenario = load_scenario(name, info.get("overrides", []))
            finally:
                os.unlink(name)
            return scenario, info
    raise ScenarioError(f"{path}: the log holds no {SCENARIO_CHANNEL} message; pass the scenario with --scenario")


def replay(
    log_path: str | os.PathLike, scenario=None, wall_s: float | None = None, mode: str | None = None
) -> Result:
    """Reads a log written by ``copulacov launch`` and returns the same kind of Result as ``simulate``.

    Samples are the simulator's frames: in lockstep mode one per control step (so a lockstep run gives
    exactly the arrays of ``copulacov run``); in real time the frames nearest to each multiple of dt, each
    robot's controller values taken from its latest status at that time.
    """
    from copulacov_msgs import mocap_poses_t, robot_status_t

    path = Path(log_path)
    info: dict[str, Any] = {}
    if scenario is None:
        scenario, info = _scenario_from_log(path)
    n = len(scenario.robots)
    frames: list[tuple[int, int, np.ndarray]] = []  # (utime, step, poses (N, 3))
    truth: list[tuple[int, int, np.ndarray]] = []  # the simulator's true poses, under uncertainty
    world_covered: list[float] = []  # the simulator's true covered share, per frame
    statuses: list[list[tuple[int, int, Any]]] = [[] for _ in range(n)]  # per robot: (utime, step, status)
    for event in _read_events(path):
        if event.channel == SCENARIO_CHANNEL and not info:
            try:
                info = json.loads(event.data.decode())
            except ValueError:
                continue
        elif event.channel in ("COPULACOV_MOCAP", TRUTH_CHANNEL):
            try:
                m = mocap_poses_t.decode(event.data)
            except Exception:
                continue
            if m.num_robots != n:
                continue
            poses = np.full((n, 3), np.nan)
            for k, rid in enumerate(m.robot_id):
                if 0 <= rid < n:
                    poses[rid] = (m.x_m[k], m.y_m[k], m.theta_rad[k])
            if event.channel == TRUTH_CHANNEL:
                truth.append((m.utime, m.step, poses))
            else:
                frames.append((m.utime, m.step, poses))
                world_covered.append(m.covered_fraction)
        elif event.channel.startswith("COPULACOV_STATUS_"):
            try:
                st = robot_status_t.decode(event.data)
            except Exception:
                continue
            if 0 <= st.robot_id < n:
                statuses[st.robot_id].append((st.utime, st.step, st))
    if not frames:
        raise ScenarioError(f"{path}: the log holds no motion-capture frames")
    if mode is None:
        mode = info.get("mode", "realtime")
    lockstep = mode == "lockstep"
    dt = scenario.dt_s
    # Under the testbed's uncertainty the motion-capture frames carry measurements; the truth has its own channel.
    uncertain = scenario.uncertainty.active(dt)
    per_step = scenario.uncertainty.frames_per_step(dt)
    if uncertain and not truth:
        raise ScenarioError(f"{path}: the scenario has [uncertainty] but the log holds no {TRUTH_CHANNEL} frames")
    true_frames = truth or frames  # (the simulator's noise flags alone also give a truth channel)
    frame_poses = None
    if lockstep:
        by_step: dict[int, np.ndarray] = {}
        for utime, step, poses in true_frames:
            by_step.setdefault(step, poses)
        last = max(by_step)
        status_at = [{st[1]: st[2] for st in statuses[i]} for i in range(n)]
        # A sample per control step: the frames k·frames_per_step, which the robots answered.
        control = range(0, last + 1, per_step)
        complete = [s for s in control if s in by_step and all(s in status_at[i] for i in range(n))]
        if complete != list(control)[: len(complete)] or not complete:
            missing = sorted(set(control) - set(complete))[:5]
            raise ScenarioError(
                f"{path}: the lockstep log lacks frames or statuses of steps {missing}"
                " (datagrams dropped while logging?)"
            )
        if uncertain:
            needed = range(complete[-1] + 1)
            lost = [f for f in needed if f not in by_step]
            if lost:
                raise ScenarioError(f"{path}: the lockstep log lacks true frames {lost[:5]} (datagrams dropped?)")
            frame_poses = np.array([by_step[f] for f in needed])
        steps = complete
        sample_poses = np.array([by_step[s] for s in steps])
        sample_status = [[status_at[i][s] for i in range(n)] for s in steps]
    else:
        t0 = frames[0][0]
        times = np.array([f[0] for f in true_frames], dtype=float)
        horizon = (times[-1] - t0) / 1e6
        grid = np.arange(0.0, horizon + 1e-9, dt)
        idx = np.searchsorted(times, t0 + grid * 1e6).clip(0, len(true_frames) - 1)
        sample_poses = np.array([true_frames[k][2] for k in idx])
        if uncertain:
            # The true poses at every frame period h = dt / frames_per_step, nearest in time.
            fine = np.arange(0.0, (len(grid) - 1) * dt + 1e-9, dt / per_step)[: (len(grid) - 1) * per_step + 1]
            fine_idx = np.searchsorted(times, t0 + fine * 1e6).clip(0, len(true_frames) - 1)
            frame_poses = np.array([true_frames[k][2] for k in fine_idx])
        times = np.array([f[0] for f in frames], dtype=float)
        idx = np.searchsorted(times, t0 + grid * 1e6).clip(0, len(frames) - 1)
        sample_world = np.array([world_covered[k] for k in idx])
        sample_status = []
        pointers = [0] * n
        for k in idx:
            row = []
            for i in range(n):
                seq = statuses[i]
                while pointers[i] + 1 < len(seq) and seq[pointers[i] + 1][0] <= frames[k][0]:
                    pointers[i] += 1
                row.append(seq[pointers[i]][2] if seq else None)
            sample_status.append(row)
        keep = [j for j, row in enumerate(sample_status) if all(r is not None for r in row)]
        if uncertain and keep and keep != list(range(keep[0], keep[0] + len(keep))):
            keep = keep[: next(j for j in range(1, len(keep)) if keep[j] != keep[j - 1] + 1)]
        if uncertain and frame_poses is not None and keep:
            frame_poses = frame_poses[keep[0] * per_step : (keep[-1]) * per_step + 1]
        sample_poses = sample_poses[keep]
        sample_world = sample_world[keep]
        sample_status = [sample_status[j] for j in keep]
    if len(sample_status) == 0:
        raise ScenarioError(f"{path}: no step where every robot reported its status")
    s_count = len(sample_status)
    controls = np.array([[(st.u1_mps, st.u2_radps) for st in row] for row in sample_status])
    values = np.array([[list(st.values) for st in row] for row in sample_status])
    goal = np.array([[st.goal for st in row] for row in sample_status])
    nearest = np.array([[(st.nearest_x_m, st.nearest_y_m) for st in row] for row in sample_status])
    coverage_error = np.array([[st.coverage_error for st in row] for row in sample_status])
    safety = np.array([[bool(st.safety_intervened) for st in row] for row in sample_status])
    measured = np.array([[(st.x_m, st.y_m, st.theta_rad) for st in row] for row in sample_status])
    acting = np.array([[bool(st.active) for st in row] for row in sample_status])
    arrays, metrics = evaluate_record(
        scenario, sample_poses, controls, values, goal, nearest, coverage_error, safety,
        frame_poses=frame_poses if uncertain else None,
        measured_poses=measured if uncertain else None,
        acting=acting if uncertain else None,
    )
    arrays.update(scenario_arrays(scenario))
    if not lockstep and np.all(np.isfinite(world_covered)):
        # Real time: the coverage is the simulator's truth at its frame rate, not a re-integration at dt.
        arrays["covered_fraction"] = sample_world
        metrics["covered_fraction"] = float(world_covered[-1])
        # Full coverage: the world's union, or (reported by the simulator in its frames, and seen in the
        # robots' statuses) the first robot whose fused map is complete: its copies never exceed their owners'
        # layers, so the team's own sensing covers everything then.
        reached = [f[0] for f, c in zip(frames, world_covered) if c >= 1.0]
        reached += [t for i in range(n) for t, _, st in statuses[i] if st.active and st.covered_fraction >= 1.0]
        metrics["coverage_time_s"] = (min(reached) - frames[0][0]) / 1e6 if reached else None
        if reached:
            metrics["covered_fraction"] = 1.0
    cov = metrics["coverage_time_s"]
    arrays["coverage_time_s"] = np.asarray(np.nan if cov is None else cov)
    # Map traffic as each robot counted it (its last status), per second of the run's own time.
    last_status = [statuses[i][-1][2] for i in range(n)]
    map_bytes = [int(st.map_bytes_sent) for st in last_status]
    span_s = (frames[-1][0] - frames[0][0]) / 1e6
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "source": info.get("source", scenario.source),
        **metrics,
        "wall_s": wall_s,
        "mode": "lockstep" if lockstep else "realtime",
        "samples": s_count,
        "map_sync_bytes_per_robot": map_bytes,
        "map_sync_bytes_per_s_per_robot": [b / span_s for b in map_bytes] if span_s > 0 else None,
        "rejected_messages": [int(st.rejected_messages) for st in last_status],
        "uncertainty": uncertainty_summary(scenario),
        "robots": copula_summary(scenario),
    }
    if wall_s and wall_s > 0:
        summary["realtime_factor"] = metrics["simulated_s"] / wall_s
    summary["overrides"] = list(info.get("overrides", []))
    return Result(scenario, arrays, {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()})
