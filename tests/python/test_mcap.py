"""MCAP export of a distributed run's log (docs/mcap.md): every topic, schema and message count read back with
mcap's own reader and checked against counts taken from the LCM log directly; the fused-coverage grid against
replay's union map; forged and malformed messages skipped as replay skips them."""

from __future__ import annotations

import base64
import json
import math
import shutil
import sys
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import lcm
import numpy as np
import pytest
from mcap.reader import make_reader

from scenario_texts import SMALL_SCENARIO

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
from netns_helpers import requires_namespaces, run_copulacov  # noqa: E402

pytestmark = requires_namespaces

T_MAX_S = 5.0
GRID_RATE_HZ = 2.0


@pytest.fixture(scope="session")
def lockstep_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short signed lockstep launch of three robots that also writes run.mcap (launch --mcap)."""
    root = tmp_path_factory.mktemp("mcap_run")
    scenario = root / "small.toml"
    scenario.write_text(SMALL_SCENARIO)
    out = root / "launch"
    proc = run_copulacov(
        "launch", scenario, "--mode", "lockstep", "--isolated", "--t-max", T_MAX_S, "--out", out, "--no-plots",
        "--mcap", root / "run.mcap",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (out / "team.toml").is_file()  # a signed run
    return out


@pytest.fixture(scope="session")
def uncertain_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short lockstep launch under the testbed's uncertainty: measured poses with dropouts, and the truth."""
    root = tmp_path_factory.mktemp("mcap_uncertain")
    scenario = root / "small.toml"
    scenario.write_text(SMALL_SCENARIO)
    out = root / "launch"
    proc = run_copulacov(
        "launch", scenario, "--mode", "lockstep", "--isolated", "--t-max", 3, "--out", out, "--no-plots",
        "--set", "uncertainty.profile=optitrack_lab", "--set", "uncertainty.seed=5",
        "--set", "uncertainty.dropout_probability=0.3",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def read_mcap(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, int, Any]]], list[int]]:
    """Schema name per topic; per topic (log time, publish time, decoded JSON) in file order; every log time."""
    schemas: dict[str, str] = {}
    messages: dict[str, list[tuple[int, int, Any]]] = defaultdict(list)
    log_times = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json"
            assert schema is not None and schema.encoding == "jsonschema"
            json.loads(schema.data)  # a JSON schema
            schemas[channel.topic] = schema.name
            messages[channel.topic].append((message.log_time, message.publish_time, json.loads(message.data)))
            log_times.append(message.log_time)
    return schemas, messages, log_times


def log_messages(path: Path, signed: bool = True) -> list[tuple[int, str, bytes]]:
    """The log's events as lcm.EventLog reads them, envelopes unwrapped (not verified): (µs, channel, bytes)."""
    from copulacov_msgs import signed_envelope_t

    out = []
    for event in lcm.EventLog(str(path), "r"):
        if not event.channel.startswith("COPULACOV_"):
            continue
        data = signed_envelope_t.decode(event.data).payload if signed else event.data
        out.append((event.timestamp, event.channel, bytes(data)))
    return out


def expected_counts(events: list[tuple[int, str, bytes]]) -> dict[str, int]:
    """The MCAP topics' message counts that the log's own events imply (docs/mcap.md)."""
    from copulacov_msgs import mocap_poses_t

    counts: Counter[str] = Counter()
    frame_utimes = []
    for _, channel, data in events:
        if channel == "COPULACOV_MOCAP":
            frame = mocap_poses_t.decode(data)
            frame_utimes.append(frame.utime)
            tracked = [rid for k, rid in enumerate(frame.robot_id) if frame.tracked[k]]
            for rid in tracked:
                counts[f"/robot_{rid}/pose"] += 1
            counts["/tf"] += bool(tracked)
        elif channel == "COPULACOV_TRUTH":
            frame = mocap_poses_t.decode(data)
            for k, rid in enumerate(frame.robot_id):
                counts[f"/robot_{rid}/true_pose"] += bool(frame.tracked[k])
        elif channel.startswith("COPULACOV_STATUS_"):
            robot = channel.rsplit("_", 1)[1]
            counts[f"/robot_{robot}/status"] += 1
            counts[f"/robot_{robot}/nearest_uncovered"] += 1
        elif channel.startswith("COPULACOV_CMD_"):
            counts[f"/robot_{channel.rsplit('_', 1)[1]}/command"] += 1
        elif channel == "COPULACOV_SCENARIO":
            counts["/scenario"] += 1
    counts["/scene"] = 1
    # A grid at every multiple of the grid period of mission time that a frame reaches, and one at the end.
    span_us = max(frame_utimes) - min(frame_utimes)
    counts["/coverage"] = int(span_us * GRID_RATE_HZ // 1_000_000) + 1 + 1
    return dict(counts)


def grid_values(grid: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """A foxglove.Grid's ``coverage`` and ``covered`` fields indexed [i along x, j along y]."""
    fields = {f["name"]: f for f in grid["fields"]}
    assert fields["coverage"]["type"] == 8 and fields["covered"]["type"] == 1  # FLOAT64, UINT8
    raw = np.frombuffer(base64.b64decode(grid["data"]), dtype=np.uint8)
    nx = grid["column_count"]
    rows = raw.reshape(-1, grid["row_stride"])[:, : nx * grid["cell_stride"]].reshape(-1, nx, grid["cell_stride"])
    offset = fields["coverage"]["offset"]
    coverage = rows[:, :, offset : offset + 8].copy().view("<f8")[:, :, 0]
    covered = rows[:, :, fields["covered"]["offset"]]
    return coverage.T, covered.T


def test_launch_mcap_holds_every_topic_with_the_logs_counts(lockstep_run):
    from copulacov_msgs import mocap_poses_t, robot_status_t

    import copulacov

    log = lockstep_run / "run.lcmlog"
    events = log_messages(log)
    schemas, messages, log_times = read_mcap(lockstep_run.parent / "run.mcap")
    want = expected_counts(events)
    assert {topic: len(m) for topic, m in messages.items()} == want
    assert want["/robot_0/pose"] == int(round(T_MAX_S / 0.1)) + 1  # a frame per step: the run was not cut short
    n = 3
    expected_schemas = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate"}
    expected_schemas |= {"/coverage": "foxglove.Grid", "/scenario": "copulacov.ScenarioMessage"}
    for i in range(n):
        expected_schemas |= {
            f"/robot_{i}/pose": "foxglove.PoseInFrame",
            f"/robot_{i}/status": "copulacov_msgs.robot_status_t",
            f"/robot_{i}/command": "copulacov_msgs.velocity_command_t",
            f"/robot_{i}/nearest_uncovered": "foxglove.SceneUpdate",
        }
    assert schemas == expected_schemas
    # Log and publish times: the LCM events' timestamps, in order.
    assert log_times == sorted(log_times)
    for i in range(n):
        status_times = [t * 1000 for t, channel, _ in events if channel == f"COPULACOV_STATUS_{i}"]
        assert [m[0] for m in messages[f"/robot_{i}/status"]] == status_times
        assert [m[1] for m in messages[f"/robot_{i}/status"]] == status_times
    # The statuses as the robots sent them, field by field (NaN as null).
    logged = [robot_status_t.decode(d) for _, channel, d in events if channel == "COPULACOV_STATUS_1"]
    for st, (_, _, js) in zip(logged, messages["/robot_1/status"]):
        assert (js["step"], js["robot_id"], js["x_m"], js["goal"]) == (st.step, 1, st.x_m, st.goal)
        assert js["sensed_dt_s"] == list(st.sensed_dt_s)
        assert js["values"] == [v if math.isfinite(v) else None for v in st.values]
    # Poses: position and heading (a rotation about z) of each frame; /tf names the robots' frames.
    frames = [mocap_poses_t.decode(d) for _, channel, d in events if channel == "COPULACOV_MOCAP"]
    for frame, (_, _, js) in zip(frames, messages["/robot_2/pose"]):
        k = list(frame.robot_id).index(2)
        q = js["pose"]["orientation"]
        assert js["frame_id"] == "world"
        assert (js["pose"]["position"]["x"], js["pose"]["position"]["y"]) == (frame.x_m[k], frame.y_m[k])
        assert q["x"] == q["y"] == 0.0
        assert math.isclose((2 * math.atan2(q["z"], q["w"])) % (2 * math.pi), frame.theta_rad[k], abs_tol=1e-12)
    children = {t["child_frame_id"] for t in messages["/tf"][0][2]["transforms"]}
    assert children == {"robot_0", "robot_1", "robot_2"}
    # The radii of every robot, drawn in its own frame.
    scenario = copulacov.load_scenario(lockstep_run.parent / "small.toml")
    entities = {e["id"]: e for e in messages["/scene"][0][2]["entities"]}
    for i, robot in enumerate(scenario.robots):
        entity = entities[f"robot_{i}"]
        assert entity["frame_id"] == f"robot_{i}" and entity["frame_locked"]
        drawn = sorted(round(math.hypot(line["points"][0]["x"], line["points"][0]["y"]), 9) for line in entity["lines"])
        radii = (robot.avoidance_radius_m, robot.detection_radius_m, robot.communication_radius_m)
        assert drawn == sorted(round(r, 9) for r in (*radii, robot.sensing_radius_m))
    assert "obstacle_0" in entities and "domain" in entities
    # The nearest uncovered point of each status.
    st = logged[-1]
    sphere = messages["/robot_1/nearest_uncovered"][-1][2]["entities"][0]["spheres"][0]
    assert (sphere["pose"]["position"]["x"], sphere["pose"]["position"]["y"]) == (st.nearest_x_m, st.nearest_y_m)


def test_grid_ends_at_replays_union_map(lockstep_run):
    from copulacov.replay import replay

    _, messages, _ = read_mcap(lockstep_run.parent / "run.mcap")
    result = replay(lockstep_run / "run.lcmlog")
    union = result.arrays["union_map"]
    grids = messages["/coverage"]
    coverage, covered = grid_values(grids[-1][2])
    assert coverage.shape == union.shape
    assert union.max() > 0
    # The same credits summed in another order (per robot here, per step in the simulator's union).
    np.testing.assert_allclose(coverage, union, rtol=1e-9, atol=1e-9 * union.max())
    np.testing.assert_array_equal(covered, union >= result.scenario.domain.c_star)
    # The grid's corner cell is centred on grid point (0, 0).
    d = result.scenario.domain
    origin = grids[-1][2]["pose"]["position"]
    assert math.isclose(origin["x"] + d.grid_spacing / 2, d.grid_origin[0])
    assert math.isclose(origin["y"] + d.grid_spacing / 2, d.grid_origin[1])
    # The team's coverage only grows; the first grid, at the start, is empty.
    first, _ = grid_values(grids[0][2])
    assert not first.any()
    previous = first
    for _, _, grid in grids[1:]:
        values, _ = grid_values(grid)
        assert np.all(values >= previous - 1e-12)
        previous = values


def test_write_mcap_returns_what_it_wrote(lockstep_run, tmp_path):
    from copulacov.mcap_export import write_mcap

    out = tmp_path / "again.mcap"
    counts = write_mcap(lockstep_run / "run.lcmlog", out)
    _, messages, _ = read_mcap(out)
    assert counts == {topic: len(m) for topic, m in messages.items()}
    assert counts == expected_counts(log_messages(lockstep_run / "run.lcmlog"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again.mcap"]  # no temporary file left


def test_measured_and_true_poses_under_uncertainty(uncertain_run, tmp_path):
    from copulacov.mcap_export import write_mcap

    events = log_messages(uncertain_run / "run.lcmlog")
    counts = write_mcap(uncertain_run / "run.lcmlog", tmp_path / "run.mcap")
    schemas, messages, log_times = read_mcap(tmp_path / "run.mcap")
    assert counts == {topic: len(m) for topic, m in messages.items()} == expected_counts(events)
    assert log_times == sorted(log_times)
    truth_frames = sum(channel == "COPULACOV_TRUTH" for _, channel, _ in events)
    for i in range(3):
        assert schemas[f"/robot_{i}/true_pose"] == "foxglove.PoseInFrame"
        assert counts[f"/robot_{i}/true_pose"] == truth_frames
        assert counts[f"/robot_{i}/pose"] < counts["/tf"]  # frames that lost robot i have no pose of it
    for _, _, message in messages["/tf"]:
        assert message["transforms"]  # a frame that tracked no robot has no message


def write_log(path: Path, events: list[tuple[int, str, bytes]]) -> None:
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for timestamp, channel, data in events:
        log.write_event(timestamp, channel, data)
    log.close()


def test_forged_messages_in_a_signed_log_are_skipped(lockstep_run, tmp_path, capsys):
    from copulacov.mcap_export import write_mcap

    genuine = [(e.timestamp, e.channel, bytes(e.data)) for e in lcm.EventLog(str(lockstep_run / "run.lcmlog"), "r")]
    at = next(k for k, e in enumerate(genuine) if e[1] == "COPULACOV_STATUS_1" and k > len(genuine) // 2)
    timestamp, channel, envelope = genuine[at]
    corrupted = bytearray(envelope)
    corrupted[len(corrupted) // 2] ^= 0xFF  # a byte of the payload: its digest no longer matches the signature
    bare = next(d for t, c, d in log_messages(lockstep_run / "run.lcmlog") if c == "COPULACOV_STATUS_0")
    forged = [
        (timestamp, channel, bytes(corrupted)),
        (timestamp, channel, envelope),  # a replay
        (timestamp, "COPULACOV_STATUS_0", bare),  # unsigned
    ]
    log = tmp_path / "run.lcmlog"
    write_log(log, genuine[: at + 1] + forged + genuine[at + 1 :])
    shutil.copy(lockstep_run / "team.toml", tmp_path / "team.toml")
    counts = write_mcap(log, tmp_path / "forged.mcap")
    assert counts == expected_counts(log_messages(lockstep_run / "run.lcmlog"))  # the genuine messages only
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1 and "refused envelopes" in warning[0], warning
    assert all(kind in warning[0] for kind in ("1 unsigned", "1 bad signature", "1 replay")), warning


def test_malformed_messages_in_an_unsigned_log_are_skipped(lockstep_run, tmp_path, capsys):
    from copulacov_msgs import robot_status_t

    from copulacov.mcap_export import write_mcap

    events = log_messages(lockstep_run / "run.lcmlog")  # the payloads alone: an unsigned log
    at = next(k for k, e in enumerate(events) if e[1] == "COPULACOV_STATUS_2")
    timestamp, _, data = events[at]
    wrong_robot = robot_status_t.decode(data)
    wrong_robot.robot_id = 1  # robot 1's id on robot 2's channel
    malformed = [
        (timestamp, "COPULACOV_STATUS_2", data[:-7]),  # truncated
        (timestamp, "COPULACOV_STATUS_2", wrong_robot.encode()),
        (timestamp, "COPULACOV_MOCAP", b"\x00" * 12),
    ]
    log = tmp_path / "run.lcmlog"
    write_log(log, events[: at + 1] + malformed + events[at + 1 :])
    counts = write_mcap(log, tmp_path / "malformed.mcap")
    assert counts == expected_counts(events)
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1, warning
    assert "2 robot_status_t" in warning[0] and "1 mocap_poses_t" in warning[0], warning


def final_grid(path: Path) -> np.ndarray:
    _, messages, _ = read_mcap(path)
    return grid_values(messages["/coverage"][-1][2])[0]


def test_fused_coverage_takes_each_credit_once_across_repeats_and_restarts(lockstep_run, tmp_path, capsys):
    from copulacov_msgs import robot_status_t

    from copulacov.mcap_export import write_mcap
    from copulacov.replay import replay

    union = replay(lockstep_run / "run.lcmlog").arrays["union_map"]
    capsys.readouterr()
    events = log_messages(lockstep_run / "run.lcmlog")  # unsigned, so that statuses can be rewritten
    statuses_1 = [k for k, e in enumerate(events) if e[1] == "COPULACOV_STATUS_1"]
    # Robot 1's process restarts a third of the way in: its layer versions start from 0 again for five statuses,
    # then jump to its old layer's (recovered from its peers); the credits themselves are the run's.
    restarted = statuses_1[len(statuses_1) // 3 :][:5]
    for new_first, k in enumerate(restarted):
        st = robot_status_t.decode(events[k][2])
        assert st.num_sensed == 1
        st.sensed_from_version = new_first
        events[k] = (events[k][0], events[k][1], st.encode())
    # A status of robot 0 logged twice.
    repeated = next(k for k, e in enumerate(events) if e[1] == "COPULACOV_STATUS_0" and k > len(events) // 2)
    events.insert(repeated + 1, events[repeated])
    log = tmp_path / "run.lcmlog"
    write_log(log, events)
    write_mcap(log, tmp_path / "run.mcap")
    assert capsys.readouterr().err == ""  # nothing skipped, no gap
    np.testing.assert_allclose(final_grid(tmp_path / "run.mcap"), union, rtol=1e-9, atol=1e-9 * union.max())


def test_a_lost_status_is_a_gap_in_the_fused_coverage(lockstep_run, tmp_path, capsys):
    from copulacov.mcap_export import write_mcap
    from copulacov.replay import replay

    union = replay(lockstep_run / "run.lcmlog").arrays["union_map"]
    capsys.readouterr()
    events = log_messages(lockstep_run / "run.lcmlog")
    lost = [k for k, e in enumerate(events) if e[1] == "COPULACOV_STATUS_2"][len(events) // 40]
    del events[lost]
    log = tmp_path / "run.lcmlog"
    write_log(log, events)
    write_mcap(log, tmp_path / "run.mcap")
    warning = capsys.readouterr().err.strip().splitlines()
    assert len(warning) == 1 and "1 gap" in warning[0], warning
    grid = final_grid(tmp_path / "run.mcap")
    assert np.all(grid <= union + 1e-9 * union.max()) and np.any(grid < union - 1e-6 * union.max())


@pytest.mark.parametrize("where", ["dir", "under_file"])
def test_cli_refuses_an_mcap_path_it_cannot_write(lockstep_run, run_cli, tmp_path, where):
    (tmp_path / "file").write_text("keep me")
    target = tmp_path if where == "dir" else tmp_path / "file" / "run.mcap"
    proc = run_cli("replay", lockstep_run / "run.lcmlog", "--out", tmp_path / "replay", "--mcap", target)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("copulacov: error: --mcap "), proc.stderr
    assert not (tmp_path / "replay").exists()  # refused before anything was written
    assert (tmp_path / "file").read_text() == "keep me"


def test_cli_replay_writes_the_mcap(lockstep_run, run_cli, tmp_path):
    out = tmp_path / "replayed.mcap"
    proc = run_cli("replay", lockstep_run / "run.lcmlog", "--out", tmp_path / "replay", "--no-plots", "--mcap", out)
    assert proc.returncode == 0, proc.stderr
    _, messages, _ = read_mcap(out)
    assert {topic: len(m) for topic, m in messages.items()} == expected_counts(
        log_messages(lockstep_run / "run.lcmlog")
    )


def test_cli_launch_refuses_an_mcap_path_before_it_starts(run_cli, small_scenario_path, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("launch", small_scenario_path, "--isolated", "--out", out, "--mcap", tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("copulacov: error: --mcap "), proc.stderr
    assert lines[0].endswith(": is a directory"), proc.stderr
    assert not out.exists()
