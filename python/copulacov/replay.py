"""Rebuilding a run's arrays, summary and figures from an LCM log of the distributed system."""

from __future__ import annotations

import json
import math
import os
import struct
import sys
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from copulacov import run_record as rr
from copulacov._core import CoverageGrid, Scenario, ScenarioError, evaluate_record
from copulacov.scenario import scenario_difference
from copulacov.simulation import Result, copula_summary, scenario_arrays, uncertainty_summary

if TYPE_CHECKING:  # for annotations only: imported where a replay needs them
    from copulacov_msgs import mocap_poses_t, robot_status_t

    from copulacov.signing import Verifier

__all__ = [
    "SCENARIO_CHANNEL",
    "TRUTH_CHANNEL",
    "SensedCoverage",
    "carries_control_output",
    "log_events",
    "replay",
    "scenario_from_log",
    "skipped_problems",
]

# The launcher publishes the scenario (text, source and overrides, JSON) so that a log is self-contained.
SCENARIO_CHANNEL = "COPULACOV_SCENARIO"
# copulacov-mocap-sim's true poses under the testbed's uncertainty (COPULACOV_MOCAP carries the measurements).
TRUTH_CHANNEL = "COPULACOV_TRUTH"


# LCM's log format (lcm/eventlog.c): per event a sync word, the event number (int64), the timestamp in µs
# (int64), the channel's and the data's lengths (int32), the channel, the data; big-endian throughout.
_SYNC = b"\xed\xa1\xda\x01"
_HEADER = struct.Struct(">IqqII")
_MAX_CHANNEL = 256  # LCM's own limit on a channel name


@dataclass
class Event:
    timestamp: int
    channel: str
    data: bytes


@dataclass
class LogReading:
    """What reading a log met: events whose header was sound, and the bytes skipped to find the next one."""

    events: int = 0
    skipped_bytes: int = 0
    skipped_stretches: int = 0
    size: int = 0


def _read_events(path: Path, reading: LogReading | None = None) -> Iterator[Event]:
    """The events of an LCM log. LCM's own reader stops at the first damaged header; this one skips to the next
    sync word whose header is plausible (a channel of 1 to 256 printable characters, data within the file), so a
    damaged stretch costs only the events in it. LCM logs carry no checksums: a damaged payload inside a sound
    event is caught by the messages' own validation, not here."""
    reading = reading if reading is not None else LogReading()
    try:
        with open(path, "rb") as f:
            blob = f.read()
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read the LCM log ({e.strerror or e})") from None
    reading.size = len(blob)
    pos = 0
    last_good_end = 0
    while True:
        at = blob.find(_SYNC, pos)
        if at < 0:
            break
        if at + _HEADER.size <= len(blob):
            _, _, timestamp, channel_len, data_len = _HEADER.unpack_from(blob, at)
            start = at + _HEADER.size
            end = start + channel_len + data_len
            if 0 < channel_len <= _MAX_CHANNEL and end <= len(blob) and timestamp >= 0:
                channel_bytes = blob[start : start + channel_len]
                if all(32 < c < 127 for c in channel_bytes):
                    if at > last_good_end:
                        reading.skipped_bytes += at - last_good_end
                        reading.skipped_stretches += 1
                    reading.events += 1
                    last_good_end = end
                    pos = end
                    yield Event(timestamp, channel_bytes.decode("ascii"), blob[start + channel_len : end])
                    continue
        pos = at + 1
    if len(blob) > last_good_end:
        reading.skipped_bytes += len(blob) - last_good_end
        reading.skipped_stretches += 1


def _opened_events(path: Path, reading: LogReading | None = None, verifier: Verifier | None = None) -> Iterator[Event]:
    """The events of a log with their messages as the nodes take them: with a team's ``verifier`` (a signed run,
    docs/security.md) only the payloads of genuine, fresh envelopes, refusals counted in ``verifier.refused``;
    without one, the bare messages (a log of signed envelopes then needs the team file)."""
    from copulacov.signing import Refused, is_envelope

    for event in _read_events(path, reading):
        if verifier is not None and not event.channel.startswith("COPULACOV_"):
            continue  # not the team's traffic (LCM's own LCM_SELF_TEST, another program's channels)
        if verifier is None:
            if is_envelope(event.data):
                raise ScenarioError(
                    f"{path}: the log holds signed messages; pass the run's team file (--team; "
                    "copulacov launch writes team.toml beside run.lcmlog)"
                )
            yield event
            continue
        try:
            payload, _ = verifier.open(event.channel, event.data)
        except Refused:
            continue
        yield Event(event.timestamp, event.channel, payload)


def log_events(log_path: str | os.PathLike[str], team: str | os.PathLike[str] | None = None) -> Iterator[Event]:
    """The events of a launch's log with each message's bytes as the nodes take them: in a signed log (one with
    team.toml beside it, or ``team``) only the payloads of the team's genuine, fresh envelopes. Decode them with
    the types of ``copulacov_msgs``, e.g. ``robot_status_t.decode(event.data)``."""
    path = Path(log_path)
    yield from _opened_events(path, None, team_verifier(path, team))


def team_verifier(log_path: str | os.PathLike[str], team: str | os.PathLike[str] | None = None) -> Verifier | None:
    """A Verifier for a log: of ``team`` (a team file), else of the team.toml beside the log, else None."""
    from copulacov.signing import Verifier, load_team

    path = Path(team) if team is not None else Path(log_path).parent / "team.toml"
    if team is None and not path.is_file():
        return None
    try:
        return Verifier(load_team(path))
    except ValueError as e:
        raise ScenarioError(str(e)) from None


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _check_frame(m: mocap_poses_t, n: int) -> str | None:
    """Why a decoded mocap_poses_t is not a frame of this team (the robots' own checks), or None."""
    ids = list(m.robot_id)
    if m.num_robots != n or sorted(ids) != list(range(n)):
        return f"robot ids {ids[:8]} are not 0..{n - 1} once each"
    if m.step < 0 or m.utime < 0:
        return f"frame {m.step} at {m.utime} µs"
    for k in range(n):
        if m.tracked[k] and not _finite(m.x_m[k], m.y_m[k], m.theta_rad[k]):
            return f"robot {ids[k]} has a non-finite pose"
    if not (math.isnan(m.covered_fraction) or 0.0 <= m.covered_fraction <= 1.0):
        return f"covered_fraction = {m.covered_fraction!r}"
    return None


def carries_control_output(status: robot_status_t) -> bool:
    """Whether a robot status holds the output of a control step. A robot that ends (its last frame, SIGTERM)
    publishes a stop message: active 0, a zero command, and the zeros of an empty output as values, goal, nearest
    uncovered point (0, 0) and coverage error; as does one whose pose went stale before its first control step.
    Those zeros are no controller's values and are not drawn or recorded as such."""
    if status.active:
        return True
    outputs = (status.goal, status.coverage_error, status.nearest_x_m, status.nearest_y_m, *status.values)
    return any(v != 0.0 for v in outputs)


def _check_status(st: robot_status_t, channel: str, n: int) -> str | None:
    """Why a decoded robot_status_t cannot be a robot's status, or None."""
    if not (0 <= st.robot_id < n) or channel != f"COPULACOV_STATUS_{st.robot_id}":
        return f"robot id {st.robot_id} on {channel}"
    if st.num_robots != n:
        return f"{st.num_robots} layer versions for a team of {n}"
    if st.active not in (0, 1) or st.step < 0 or st.utime < 0:
        return f"active = {st.active}, step {st.step}"
    if not _finite(st.x_m, st.y_m, st.theta_rad, st.u1_mps, st.u2_radps):
        return "a non-finite pose or command"
    if not (0.0 <= st.covered_fraction <= 1.0):
        return f"covered_fraction = {st.covered_fraction!r}"
    if any(v < 0 for v in st.layer_versions):
        return "a negative layer version"
    return None


def scenario_from_log(
    path: str | os.PathLike[str], verifier: Verifier | None = None
) -> tuple[Scenario | None, dict[str, Any]]:
    """The scenario a log ran (the launcher publishes it on COPULACOV_SCENARIO: text, source, overrides) and
    that message's fields, or (None, {}) for a log without one. In a signed log only the launcher's counts."""
    from copulacov._core import parse_scenario

    path = Path(path)
    refused: ScenarioError | None = None
    for event in _opened_events(path, None, verifier):
        if event.channel == SCENARIO_CHANNEL:
            try:
                info = json.loads(event.data.decode())
                text, overrides = info["text"], [str(o) for o in info.get("overrides", [])]
                if not isinstance(text, str):
                    raise TypeError
            except (ValueError, KeyError, TypeError, AttributeError):
                continue  # a damaged copy: look for another
            source = f"{path} (its scenario, from {info.get('source', '?')})"
            try:
                return parse_scenario(text, source, overrides), info
            except ScenarioError as e:
                refused = refused or e  # a damaged or forged copy: look for another
    if refused is not None:
        raise refused
    return None, {}


def _matching_scenario(
    path: Path, given: Scenario | None, check: bool = True, verifier: Verifier | None = None
) -> tuple[Scenario, dict[str, Any]]:
    """The scenario to replay ``path`` with: the log's own, or ``given``, which must be the same scenario unless
    ``check`` is false (the launcher, which ran ``given`` itself: a message on the log's scenario channel is
    not authenticated, so a forged one must not stop it from evaluating its own run)."""
    if given is not None and not check:
        return given, {}
    from copulacov.signing import Verifier

    # A verifier of its own: the main pass must not take the scenario's envelope for a replay of this pass's.
    embedded, info = scenario_from_log(path, Verifier(verifier.team) if verifier else None)
    if given is None:
        if embedded is None:
            raise ScenarioError(
                f"{path}: the log holds no {SCENARIO_CHANNEL} message; pass the scenario with --scenario"
            )
        return embedded, info
    if embedded is not None:
        difference = scenario_difference(embedded, given, ignore=("name", "description"))
        if difference is not None:
            key, logged, other = difference
            raise ScenarioError(
                f"{given.source}: is not the scenario {path} ran: {key} = {other!r}, the log's is {logged!r}"
                " (replay without --scenario uses the log's own)"
            )
    return given, info


def replay(
    log_path: str | os.PathLike[str],
    scenario: Scenario | None = None,
    wall_s: float | None = None,
    mode: str | None = None,
    check_scenario: bool = True,
    team: str | os.PathLike[str] | None = None,
) -> Result:
    """Reads a log written by ``copulacov launch`` and returns the same kind of Result as ``simulate``.

    Samples are the simulator's frames: in lockstep mode one per control step (so a lockstep run gives
    exactly the arrays of ``copulacov run``); in real time the frames nearest to each multiple of dt, each
    robot's controller values taken from its latest status at that time.
    """
    from copulacov_msgs import mocap_poses_t, robot_status_t

    path = Path(log_path)
    verifier = team_verifier(path, team)
    scenario, info = _matching_scenario(path, scenario, check_scenario, verifier)
    n = len(scenario.robots)
    reading = LogReading()
    rejected: Counter[str] = Counter()  # messages of the log that failed validation, by type
    first_reason: dict[str, str] = {}  # why the first of each type was refused
    frames: list[tuple[int, int, np.ndarray]] = []  # (utime, step, poses (N, 3))
    truth: list[tuple[int, int, np.ndarray]] = []  # the simulator's true poses, under uncertainty
    world_covered: list[float] = []  # the simulator's true covered share, per frame
    truth_covered: list[float] = []  # the same, per true frame (these go on while motion capture pauses)
    frame_tracked: list[np.ndarray] = []  # per frame: which robots motion capture measured
    statuses: list[list[tuple[int, int, Any]]] = [[] for _ in range(n)]  # per robot: (utime, step, status)
    final_status: list[Any] = [None] * n  # per robot: the last status it sent (its counters' final values)
    for event in _opened_events(path, reading, verifier):
        if event.channel == SCENARIO_CHANNEL and not info:
            try:
                info = json.loads(event.data.decode())
            except ValueError:
                continue
        elif event.channel in ("COPULACOV_MOCAP", TRUTH_CHANNEL):
            try:
                m = mocap_poses_t.decode(event.data)
            except Exception:
                rejected["mocap_poses_t"] += 1
                continue
            why = _check_frame(m, n)
            if why is not None:
                rejected["mocap_poses_t"] += 1
                first_reason.setdefault("mocap_poses_t", why)
                continue
            poses = np.full((n, 3), np.nan)
            seen = np.zeros(n, dtype=bool)
            for k, rid in enumerate(m.robot_id):
                if 0 <= rid < n:
                    poses[rid] = (m.x_m[k], m.y_m[k], m.theta_rad[k])
                    seen[rid] = bool(m.tracked[k])
            if event.channel == TRUTH_CHANNEL:
                truth.append((m.utime, m.step, poses))
                truth_covered.append(m.covered_fraction)
            else:
                frames.append((m.utime, m.step, poses))
                frame_tracked.append(seen)
                world_covered.append(m.covered_fraction)
        elif event.channel.startswith("COPULACOV_STATUS_"):
            try:
                st = robot_status_t.decode(event.data)
            except Exception:
                rejected["robot_status_t"] += 1
                continue
            why = _check_status(st, event.channel, n)
            if why is not None:
                rejected["robot_status_t"] += 1
                first_reason.setdefault("robot_status_t", why)
                continue
            final_status[st.robot_id] = st
            seq = statuses[st.robot_id]
            if not carries_control_output(st) and seq and seq[-1][1] == st.step:
                continue  # the robot's stop message for a frame it already answered: that answer is its sample
            seq.append((st.utime, st.step, st))
    if not frames:
        if rejected["mocap_poses_t"]:
            raise ScenarioError(
                f"{path}: none of its {rejected['mocap_poses_t']} motion-capture frames fits the scenario of "
                f"{n} robots (the first: {first_reason.get('mocap_poses_t', 'undecodable')})"
            )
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
        for _, step, poses in true_frames:
            by_step.setdefault(step, poses)
        last = max(by_step)
        status_at = [{st[1]: st[2] for st in statuses[i]} for i in range(n)]
        # A sample per control step: the frames k·frames_per_step, which the robots answered.
        control = range(0, last + 1, per_step)
        complete = [s for s in control if s in by_step and all(s in status_at[i] for i in range(n))]
        damaged = reading.skipped_bytes > 0 or bool(rejected)
        if damaged and complete:
            # A damaged log: the steps before the first one it lost (the result is marked partial).
            prefix = next((j for j, s in enumerate(complete) if s != control[j]), len(complete))
            complete = complete[:prefix]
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
        tracked_at = {step: seen for (_, step, _), seen in zip(frames, frame_tracked)}
        sample_tracked = np.array([tracked_at.get(s, np.zeros(n, dtype=bool)) for s in steps])
        sample_reporting = np.ones((len(steps), n), dtype=bool)
    else:
        t0 = frames[0][0]
        times = np.array([f[0] for f in true_frames], dtype=float)
        horizon = (times[-1] - t0) / 1e6
        grid = np.arange(0.0, horizon + 1e-9, dt)
        idx = np.searchsorted(times, t0 + grid * 1e6).clip(0, len(true_frames) - 1)
        sample_poses = np.array([true_frames[k][2] for k in idx])
        reference = [true_frames[k][0] for k in idx]  # the time each sample stands for (true frames go on in a pause)
        true_idx = idx
        if uncertain:
            # The true poses at every frame period h = dt / frames_per_step, nearest in time.
            fine = np.arange(0.0, (len(grid) - 1) * dt + 1e-9, dt / per_step)[: (len(grid) - 1) * per_step + 1]
            fine_idx = np.searchsorted(times, t0 + fine * 1e6).clip(0, len(true_frames) - 1)
            frame_poses = np.array([true_frames[k][2] for k in fine_idx])
        times = np.array([f[0] for f in frames], dtype=float)
        idx = np.searchsorted(times, t0 + grid * 1e6).clip(0, len(frames) - 1)
        if truth and len(truth_covered) == len(truth):
            sample_world = np.array([truth_covered[k] for k in true_idx])
        else:
            sample_world = np.array([world_covered[k] for k in idx])
        # Motion capture measured a robot at a sample if a frame at most 1.5 periods old tracked it.
        period = float(np.median(np.diff(times))) if len(times) > 1 else dt * 1e6
        latest = (np.searchsorted(times, np.asarray(reference, dtype=float), side="right") - 1).clip(0, len(frames) - 1)
        fresh = np.asarray(reference, dtype=float) - times[latest] <= 1.5 * period
        sample_tracked = np.array([frame_tracked[k] & f for k, f in zip(latest, fresh)])
        # A robot reports at a sample if its latest status is at most STATUS_STALE_S old (a killed robot does not).
        stale_us = max(STATUS_STALE_STEPS * dt, STATUS_STALE_S) * 1e6
        sample_status = []
        reporting_rows = []
        pointers = [0] * n
        for ref in reference:
            row, fresh_row = [], []
            for i in range(n):
                seq = statuses[i]
                while pointers[i] + 1 < len(seq) and seq[pointers[i] + 1][0] <= ref:
                    pointers[i] += 1
                ok = bool(seq) and seq[pointers[i]][0] <= ref
                row.append(seq[pointers[i]][2] if ok else None)
                fresh_row.append(ok and ref - seq[pointers[i]][0] <= stale_us)
            sample_status.append(row)
            reporting_rows.append(fresh_row)
        keep = [j for j, row in enumerate(sample_status) if all(r is not None for r in row)]
        if uncertain and keep and keep != list(range(keep[0], keep[0] + len(keep))):
            keep = keep[: next(j for j in range(1, len(keep)) if keep[j] != keep[j - 1] + 1)]
        if uncertain and frame_poses is not None and keep:
            frame_poses = frame_poses[keep[0] * per_step : (keep[-1]) * per_step + 1]
        sample_poses = sample_poses[keep]
        sample_world = sample_world[keep]
        sample_status = [sample_status[j] for j in keep]
        sample_tracked = sample_tracked[keep] if len(keep) else np.zeros((0, n), dtype=bool)
        sample_reporting = np.array([reporting_rows[j] for j in keep], dtype=bool).reshape(len(keep), n)
    if len(sample_status) == 0:
        raise ScenarioError(f"{path}: no step where every robot reported its status")
    s_count = len(sample_status)
    controls = np.array([[(st.u1_mps, st.u2_radps) for st in row] for row in sample_status])
    values = np.array([[list(st.values) for st in row] for row in sample_status])
    goal = np.array([[st.goal for st in row] for row in sample_status])
    nearest = np.array([[(st.nearest_x_m, st.nearest_y_m) for st in row] for row in sample_status])
    coverage_error = np.array([[st.coverage_error for st in row] for row in sample_status])
    safety = np.array([[bool(st.safety_intervened) for st in row] for row in sample_status]) & sample_reporting
    measured = np.array([[(st.x_m, st.y_m, st.theta_rad) for st in row] for row in sample_status])
    acting = np.array([[bool(st.active) for st in row] for row in sample_status])
    arrays, metrics = evaluate_record(
        scenario,
        sample_poses,
        controls,
        values,
        goal,
        nearest,
        coverage_error,
        safety,
        frame_poses=frame_poses if uncertain else None,
        measured_poses=measured if uncertain else None,
        acting=acting if uncertain else None,
    )
    arrays.update(scenario_arrays(scenario))
    # What was not measured or not reported is not recorded as if it were (docs/run_format.md).
    arrays[rr.TRACKED.name] = sample_tracked
    arrays[rr.REPORTING.name] = sample_reporting
    silent = ~sample_reporting
    # A stop message without a control step's output (a robot stopped before its first one) holds a command but
    # no values, goal, nearest uncovered point or coverage error.
    no_output = np.array([[not carries_control_output(st) for st in row] for row in sample_status], dtype=bool)
    for entry in (rr.CONTROLS, rr.VALUES, rr.GOAL, rr.NEAREST_UNCOVERED, rr.COVERAGE_ERROR):
        arrays[entry.name] = np.asarray(arrays[entry.name], dtype=float)
        arrays[entry.name][silent] = np.nan
        if entry is not rr.CONTROLS:
            arrays[entry.name][no_output] = np.nan
    if not lockstep and np.all(np.isfinite(world_covered)):
        # Real time: the coverage is the simulator's truth at its frame rate, not a re-integration at dt.
        arrays[rr.COVERED_FRACTION.name] = sample_world
        metrics["covered_fraction"] = float(world_covered[-1])
        # Full coverage: the world's truth only, never a robot's claim.
        reached = [f[0] for f, c in zip(frames, world_covered) if c >= 1.0]
        metrics["coverage_time_s"] = (min(reached) - frames[0][0]) / 1e6 if reached else None
    cov = metrics["coverage_time_s"]
    arrays[rr.COVERAGE_TIME_S.name] = np.asarray(np.nan if cov is None else cov)
    # Signed runs (docs/security.md): the envelopes this replay refused (and, below, those each robot refused).
    refused_envelopes = {k: v for k, v in verifier.refused.items() if v} if verifier is not None else {}
    log_summary = _log_summary(
        path, reading, rejected, first_reason, refused_envelopes, statuses, frames, world_covered, s_count, dt
    )
    log_summary["signed"] = verifier is not None
    # Map traffic as each robot counted it (its last status), per second of the run's own time.
    last_status = final_status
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
        "refused_envelopes": _refused_by_robot(last_status),
        "log": log_summary,
        "uncertainty": uncertainty_summary(scenario),
        "robots": copula_summary(scenario),
    }
    if wall_s and wall_s > 0:
        summary["realtime_factor"] = metrics["simulated_s"] / wall_s
    summary["overrides"] = list(info.get("overrides", []))
    return Result(
        scenario,
        arrays,
        {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()},
        rr.REPLAY,
    )


def _refused_by_robot(last_status: Sequence[robot_status_t]) -> list[dict[str, int]]:
    from copulacov.signing import REFUSALS

    return [{k: int(n) for k, n in zip(REFUSALS, st.envelope_refused) if n} for st in last_status]


# A robot reports every control step; a status older than this many steps (and this many seconds) at a sample
# means the robot was not reporting (killed, or its process stalled): its columns of that sample are NaN.
STATUS_STALE_STEPS = 5
STATUS_STALE_S = 0.25

# A robot's own map may trail the truth (it has not heard every copy yet) and, with the nominal sensing credit,
# run a little ahead of it; a claim beyond this share of the grid's points above the truth is implausible.
CLAIM_TOLERANCE = 0.01


class SensedCoverage:
    """The union Σ_k Σ_j h_kj·S_k(p_kj) of every robot's own sensing credits, which robot_status_t lists in
    order with the layer version of the first (what the team's merged maps converge to), rebuilt from the
    statuses an observer hears: the MCAP export's fused grid and the live view's heat map. ``grid`` holds it;
    ``changed`` says whether a credit was added since the caller last cleared it; ``gaps`` counts lost statuses.

    A status seen before (the same step and first version) is not added twice. A robot whose process restarted
    reports versions from 0 again, then jumps to the version of its layer that its peers kept: both lives'
    credits are added, and the jump is not a gap. Any other jump ahead is a lost status: the credits after it
    are added and the gap counted."""

    def __init__(self, scenario: Scenario) -> None:
        d = scenario.domain
        self.scenario = scenario
        self.grid = CoverageGrid(d.grid_origin, d.grid_spacing, d.grid_shape)
        n = len(scenario.robots)
        self.versions = [0] * n  # per robot: the version its next credit raises its layer from
        self.seen: list[set[tuple[int, int]]] = [set() for _ in range(n)]  # (step, first version) of its statuses
        self.recovering = [False] * n  # restarted, its layer not yet recovered from its peers
        self.gaps = 0
        self.changed = True

    def add_status(self, status: Any) -> None:
        if status.num_sensed == 0:
            return  # its sensed_from_version is that of an earlier status
        i = status.robot_id
        first = status.sensed_from_version
        key = (status.step, first)
        if key in self.seen[i]:
            return
        self.seen[i].add(key)
        if first < self.versions[i]:
            self.recovering[i] = True  # a new process, with empty maps
        elif first > self.versions[i]:
            if not self.recovering[i]:
                self.gaps += 1
            self.recovering[i] = False
        robot = self.scenario.robots[i]
        for j in range(status.num_sensed):
            h = status.sensed_dt_s[j]
            position = np.array([status.sensed_x_m[j], status.sensed_y_m[j]])
            if math.isfinite(h) and h > 0 and np.all(np.isfinite(position)):
                self.grid.add_sensing(position, robot.sensing_peak, robot.sensing_radius_m, h)
                self.changed = True
        self.versions[i] = first + status.num_sensed


def skipped_problems(
    reading: LogReading, rejected: Counter[str], first_reason: dict[str, str], refused_envelopes: dict[str, int]
) -> list[str]:
    """What reading a log skipped, one phrase each, for the line a replay (or an export) prints: damaged stretches,
    messages refused by the checks (by type, with the first reason), and refused envelopes of a signed log."""
    problems = []
    if reading.skipped_bytes:
        problems.append(f"skipped {reading.skipped_bytes} damaged bytes in {reading.skipped_stretches} stretch(es)")
    if rejected:
        problems.append(
            "refused "
            + ", ".join(
                f"{v} {k}" + (f" (first: {first_reason[k]})" if k in first_reason else "")
                for k, v in sorted(rejected.items())
            )
        )
    refused = {k: n for k, n in refused_envelopes.items() if n}
    if refused:
        problems.append("refused envelopes: " + ", ".join(f"{n} {k}" for k, n in refused.items()))
    return problems


def _log_summary(
    path: Path,
    reading: LogReading,
    rejected: Counter[str],
    first_reason: dict[str, str],
    refused_envelopes: dict[str, int],
    statuses: list[list[tuple[int, int, Any]]],
    frames: list[tuple[int, int, np.ndarray]],
    world_covered: list[float],
    samples: int,
    dt: float,
) -> dict[str, Any]:
    """What of the log the replay used, and what it refused (summary["log"]); says so on stderr when the log
    was damaged or held messages that failed validation."""
    # Claims of coverage checked against the truth of the frame the status was computed from.
    utimes = np.array([f[0] for f in frames], dtype=float)
    truth = np.asarray(world_covered, dtype=float)
    implausible = 0
    if np.all(np.isfinite(truth)):
        for seq in statuses:
            for utime, _, st in seq:
                k = int(np.searchsorted(utimes, utime, side="right")) - 1
                if k >= 0 and st.covered_fraction > truth[k] + CLAIM_TOLERANCE:
                    implausible += 1
    log_span = (frames[-1][0] - frames[0][0]) / 1e6 if frames else 0.0
    used_span = max(samples - 1, 0) * dt
    # Damage, or samples that stop short of the log's frames by more than a step.
    partial = reading.skipped_bytes > 0 or used_span < log_span - 2 * dt
    out = {
        "events": reading.events,
        "bytes": reading.size,
        "skipped_bytes": reading.skipped_bytes,
        "skipped_stretches": reading.skipped_stretches,
        "rejected": dict(sorted(rejected.items())),
        "first_rejected": dict(sorted(first_reason.items())),  # why the first of each type was refused
        "refused_envelopes": refused_envelopes,  # a signed log's envelopes refused, by kind
        "implausible_coverage_claims": implausible,
        "span_s": log_span,
        "used_s": used_span,
        "partial": partial,
    }
    problems = skipped_problems(reading, rejected, first_reason, refused_envelopes)
    if implausible:
        problems.append(f"{implausible} robot status(es) claimed more coverage than the truth")
    if problems:
        print(
            f"copulacov replay: {path}: "
            + "; ".join(problems)
            + f"; used {used_span:.2f} s of the log's {log_span:.2f} s"
            + (" (partial result)" if partial else ""),
            file=sys.stderr,
        )
    return out
