"""A distributed run's LCM log as an MCAP file for robotics viewers (Foxglove, Lichtblick), docs/mcap.md.

Every message is JSON with a JSON schema (MCAP message encoding ``json``, schema encoding ``jsonschema``):
Foxglove's well-known schemas (``foxglove.FrameTransforms``, ``foxglove.PoseInFrame``, ``foxglove.Grid``,
``foxglove.SceneUpdate``) for what its 3D panel draws, and the LCM types' own fields for the robots' statuses
and commands. JSON keeps the file readable by any MCAP reader with a JSON parser; the Foxglove schemas are
written here from their published definitions, restricted to the fields this export fills.

Topics, with ``i`` a robot's scenario index and the frames ``world`` and ``robot_<i>``:

- ``/tf`` (foxglove.FrameTransforms): per motion-capture frame, ``world`` to ``robot_<i>`` for every robot the
  frame tracked;
- ``/robot_<i>/pose`` (foxglove.PoseInFrame): robot i's measured pose, per frame that tracked it;
- ``/robot_<i>/true_pose`` (foxglove.PoseInFrame): its true pose (runs with ``[uncertainty]`` only);
- ``/robot_<i>/status`` and ``/robot_<i>/command``: every robot_status_t and velocity_command_t as JSON;
- ``/robot_<i>/nearest_uncovered`` (foxglove.SceneUpdate): per status, the nearest uncovered point of
  Algorithm 1 and a line to it (deleted once the robot reports none);
- ``/scene`` (foxglove.SceneUpdate), once: the domain, the obstacles' regions and each robot's avoidance,
  detection, communication and sensing circles, locked to its frame ``robot_<i>``;
- ``/coverage`` (foxglove.Grid): the team's fused coverage, ``grid_rate_hz`` times per second of mission time
  and once after the last message;
- ``/scenario``: the launcher's scenario message (text, source, overrides) as JSON.

Log and publish times are the LCM log's event timestamps (nanoseconds since 1970), never decreasing; the
messages' own ``timestamp`` fields carry the same instant, and mission time is in the statuses' ``utime``.
"""

from __future__ import annotations

import base64
import json
import math
import os
import sys
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from copulacov._core import Scenario
from copulacov.replay import SensedCoverage, skipped_problems

if TYPE_CHECKING:
    from mcap.writer import Writer

__all__ = ["DEFAULT_GRID_RATE_HZ", "WORLD_FRAME", "write_mcap"]

# Two fused-coverage grids per second of mission time: enough to watch the map fill, small beside the poses.
DEFAULT_GRID_RATE_HZ = 2.0
WORLD_FRAME = "world"
# Points of each circle or ellipse drawn as a line loop.
_OUTLINE_POINTS = 72

# --- JSON schemas -------------------------------------------------------------------------------------------
# Built from a few parts, as Foxglove defines them (field names, types and enumerations of its schemas).


def _obj(title: str, properties: dict[str, Any], description: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {"title": title, "type": "object", "properties": properties}
    if description:
        out["description"] = description
    return out


def _numbers(title: str, names: str) -> dict[str, Any]:
    return _obj(title, {n: {"type": "number"} for n in names})


_TIME = _obj(
    "time",
    {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
)
_DURATION = _obj("duration", {"sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0}})
_VECTOR3 = _numbers("foxglove.Vector3", "xyz")
_VECTOR2 = _numbers("foxglove.Vector2", "xy")
_POINT3 = _numbers("foxglove.Point3", "xyz")
_QUATERNION = _numbers("foxglove.Quaternion", "xyzw")
_COLOR = _numbers("foxglove.Color", "rgba")
_POSE = _obj("foxglove.Pose", {"position": _VECTOR3, "orientation": _QUATERNION})
_KEY_VALUE = _obj("foxglove.KeyValuePair", {"key": {"type": "string"}, "value": {"type": "string"}})


def _enum(title: str, values: Iterable[tuple[str, int]]) -> dict[str, Any]:
    return {"title": title, "oneOf": [{"title": name, "const": value} for name, value in values]}


_LINE = _obj(
    "foxglove.LinePrimitive",
    {
        "type": _enum("foxglove.LineType", (("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2))),
        "pose": _POSE,
        "thickness": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": _POINT3},
        "color": _COLOR,
        "colors": {"type": "array", "items": _COLOR},
        "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}},
    },
)
_SPHERE = _obj("foxglove.SpherePrimitive", {"pose": _POSE, "size": _VECTOR3, "color": _COLOR})
_ARROW = _obj(
    "foxglove.ArrowPrimitive",
    {
        "pose": _POSE,
        "shaft_length": {"type": "number"},
        "shaft_diameter": {"type": "number"},
        "head_length": {"type": "number"},
        "head_diameter": {"type": "number"},
        "color": _COLOR,
    },
)
_TEXT = _obj(
    "foxglove.TextPrimitive",
    {
        "pose": _POSE,
        "billboard": {"type": "boolean"},
        "font_size": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "color": _COLOR,
        "text": {"type": "string"},
    },
)
_ENTITY = _obj(
    "foxglove.SceneEntity",
    {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": _DURATION,
        "frame_locked": {"type": "boolean"},
        "metadata": {"type": "array", "items": _KEY_VALUE},
        "arrows": {"type": "array", "items": _ARROW},
        "spheres": {"type": "array", "items": _SPHERE},
        "lines": {"type": "array", "items": _LINE},
        "texts": {"type": "array", "items": _TEXT},
    },
)
_DELETION = _obj(
    "foxglove.SceneEntityDeletion",
    {
        "timestamp": _TIME,
        "type": _enum("foxglove.SceneEntityDeletionType", (("MATCHING_ID", 0), ("ALL", 1))),
        "id": {"type": "string"},
    },
)
_NUMERIC_TYPES = (
    ("UNKNOWN", 0),
    ("UINT8", 1),
    ("INT8", 2),
    ("UINT16", 3),
    ("INT16", 4),
    ("UINT32", 5),
    ("INT32", 6),
    ("FLOAT32", 7),
    ("FLOAT64", 8),
)
_FRAME_TRANSFORM = _obj(
    "foxglove.FrameTransform",
    {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VECTOR3,
        "rotation": _QUATERNION,
    },
)

_FOXGLOVE_SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.FrameTransforms": _obj(
        "foxglove.FrameTransforms", {"transforms": {"type": "array", "items": _FRAME_TRANSFORM}}
    ),
    "foxglove.PoseInFrame": _obj(
        "foxglove.PoseInFrame", {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}
    ),
    "foxglove.SceneUpdate": _obj(
        "foxglove.SceneUpdate",
        {
            "deletions": {"type": "array", "items": _DELETION},
            "entities": {"type": "array", "items": _ENTITY},
        },
    ),
    "foxglove.Grid": _obj(
        "foxglove.Grid",
        {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "pose": _POSE,
            "column_count": {"type": "integer", "minimum": 0},
            "cell_size": _VECTOR2,
            "row_stride": {"type": "integer", "minimum": 0},
            "cell_stride": {"type": "integer", "minimum": 0},
            "fields": {
                "type": "array",
                "items": _obj(
                    "foxglove.PackedElementField",
                    {
                        "name": {"type": "string"},
                        "offset": {"type": "integer", "minimum": 0},
                        "type": _enum("foxglove.NumericType", _NUMERIC_TYPES),
                    },
                ),
            },
            "data": {"type": "string", "contentEncoding": "base64"},
        },
    ),
}
_FLOAT64 = 8
_UINT8 = 1


def _lcm_type_schema(lcm_type: Any) -> dict[str, Any]:
    """The JSON schema of an LCM type's messages as :func:`_lcm_json` writes them: one property per field,
    integers as integers, doubles as numbers (``null`` where not finite), arrays as arrays."""
    properties: dict[str, Any] = {}
    for name, typename, dims in zip(lcm_type.__slots__, lcm_type.__typenames__, lcm_type.__dimensions__):
        scalar: dict[str, Any] = (
            {"type": ["number", "null"]} if typename in ("double", "float") else {"type": "integer"}
        )
        properties[name] = {"type": "array", "items": scalar} if dims else scalar
    package = lcm_type.__module__.split(".")[0]
    return _obj(f"{package}.{lcm_type.__name__}", properties)


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def _lcm_json(message: Any) -> dict[str, Any]:
    """An LCM message's fields as JSON values (NaN and infinities, which JSON lacks, as ``null``)."""
    return {name: _finite_or_none(getattr(message, name)) for name in message.__slots__}


# --- Geometry -----------------------------------------------------------------------------------------------


def _time(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _pose(x: float, y: float, heading_rad: float = 0.0) -> dict[str, Any]:
    """A planar pose: heading as a rotation about z."""
    return {
        "position": {"x": x, "y": y, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(heading_rad / 2), "w": math.cos(heading_rad / 2)},
    }


def _rgba(hex_colour: str, alpha: float = 1.0) -> dict[str, float]:
    value = hex_colour.lstrip("#")
    r, g, b = (int(value[k : k + 2], 16) / 255 for k in (0, 2, 4))
    return {"r": r, "g": g, "b": b, "a": alpha}


def _outline(
    radius_m: float, centre: tuple[float, float] = (0.0, 0.0), weight: np.ndarray | None = None
) -> list[dict[str, float]]:
    """Points of {p : (p − c)ᵀ P (p − c) = r²} (a circle for P = I), for a line loop."""
    phi = np.linspace(0.0, 2 * math.pi, _OUTLINE_POINTS, endpoint=False)
    unit = np.stack([np.cos(phi), np.sin(phi)])
    if weight is not None:
        w, v = np.linalg.eigh(np.asarray(weight, dtype=float))
        unit = v @ np.diag(1.0 / np.sqrt(w)) @ v.T @ unit
    pts = radius_m * unit
    return [{"x": centre[0] + px, "y": centre[1] + py, "z": 0.0} for px, py in zip(pts[0], pts[1])]


def _loop(points: list[dict[str, float]], colour: dict[str, float], thickness_m: float) -> dict[str, Any]:
    return {
        "type": 1,  # LINE_LOOP
        "pose": _pose(0.0, 0.0),
        "thickness": thickness_m,
        "scale_invariant": False,
        "points": points,
        "color": colour,
        "colors": [],
        "indices": [],
    }


def _entity(ns: int, entity_id: str, frame_id: str, **primitives: Any) -> dict[str, Any]:
    metadata = primitives.pop("metadata", {})
    return {
        "timestamp": _time(ns),
        "frame_id": frame_id,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},  # until replaced
        "frame_locked": frame_id != WORLD_FRAME,
        "metadata": [{"key": k, "value": str(v)} for k, v in metadata.items()],
        "arrows": primitives.get("arrows", []),
        "spheres": primitives.get("spheres", []),
        "lines": primitives.get("lines", []),
        "texts": primitives.get("texts", []),
    }


def _static_scene(scenario: Scenario, ns: int) -> dict[str, Any]:
    """The domain, the obstacles' avoidance (solid) and detection (thin) regions, and each robot's circles in
    its own frame: avoidance r, detection R, communication R̂ and sensing radius."""
    from copulacov.viewer import COLOURS

    d = scenario.domain
    (x0, y0), (x1, y1) = d.min_m, d.max_m
    black = {"r": 0.0, "g": 0.0, "b": 0.0, "a": 1.0}
    corners = [{"x": x, "y": y, "z": 0.0} for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    entities = [_entity(ns, "domain", WORLD_FRAME, lines=[_loop(corners, black, 0.02)])]
    for k, o in enumerate(scenario.obstacles):
        centre = (float(o.position_m[0]), float(o.position_m[1]))
        entities.append(
            _entity(
                ns,
                f"obstacle_{k}",
                WORLD_FRAME,
                lines=[
                    _loop(_outline(o.avoidance_radius_m, centre, o.weight_matrix), black, 0.02),
                    _loop(_outline(o.detection_radius_m, centre, o.weight_matrix), black, 0.005),
                ],
                metadata={"avoidance_radius_m": o.avoidance_radius_m, "detection_radius_m": o.detection_radius_m},
            )
        )
    for i, robot in enumerate(scenario.robots):
        colour = COLOURS[i % len(COLOURS)]
        radii = {
            "avoidance_radius_m": (robot.avoidance_radius_m, 0.8, 0.02),
            "detection_radius_m": (robot.detection_radius_m, 0.8, 0.008),
            "communication_radius_m": (robot.communication_radius_m, 0.5, 0.005),
            "sensing_radius_m": (robot.sensing_radius_m, 0.5, 0.005),
        }
        entities.append(
            _entity(
                ns,
                f"robot_{i}",
                f"robot_{i}",
                lines=[_loop(_outline(r), _rgba(colour, a), t) for r, a, t in radii.values()],
                arrows=[
                    {
                        "pose": _pose(0.0, 0.0),
                        "shaft_length": 0.6 * robot.detection_radius_m,
                        "shaft_diameter": 0.2 * robot.avoidance_radius_m,
                        "head_length": 0.4 * robot.avoidance_radius_m,
                        "head_diameter": 0.6 * robot.avoidance_radius_m,
                        "color": _rgba(colour),
                    }
                ],
                texts=[
                    {
                        "pose": _pose(0.0, robot.avoidance_radius_m),
                        "billboard": True,
                        "font_size": 14.0,
                        "scale_invariant": True,
                        "color": _rgba(colour),
                        "text": robot.name,
                    }
                ],
                metadata={name: r for name, (r, _, _) in radii.items()},
            )
        )
    return {"deletions": [], "entities": entities}


# --- The fused coverage -------------------------------------------------------------------------------------


def _grid_message(fused: SensedCoverage, ns: int) -> dict[str, Any]:
    """A foxglove.Grid of the fused coverage Q (field ``coverage``) and whether it reaches C* (``covered``,
    0 or 1); cell (i, j) is centred on grid point (i, j), rows along y."""
    d = fused.scenario.domain
    h = d.grid_spacing
    q = fused.grid.values  # [i along x, j along y]
    nx = q.shape[0]
    cells = np.zeros(q.shape[::-1], dtype=[("coverage", "<f8"), ("covered", "u1")])
    cells["coverage"] = q.T
    cells["covered"] = q.T >= d.c_star
    fused.changed = False
    return {
        "timestamp": _time(ns),
        "frame_id": WORLD_FRAME,
        "pose": _pose(float(d.grid_origin[0]) - h / 2, float(d.grid_origin[1]) - h / 2),
        "column_count": nx,
        "cell_size": {"x": h, "y": h},
        "row_stride": nx * cells.itemsize,
        "cell_stride": cells.itemsize,
        "fields": [
            {"name": "coverage", "offset": 0, "type": _FLOAT64},
            {"name": "covered", "offset": 8, "type": _UINT8},
        ],
        "data": base64.b64encode(cells.tobytes()).decode("ascii"),
    }


# --- The writer ---------------------------------------------------------------------------------------------


class _Topics:
    """An MCAP writer's channels, registered on first use, with the messages written to each."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schema_ids: dict[str, int] = {}
        self.channel_ids: dict[str, int] = {}
        self.counts: Counter[str] = Counter()
        self.last_ns = 0

    def write(self, topic: str, schema: dict[str, Any], message: dict[str, Any], ns: int) -> None:
        name = schema["title"]
        if name not in self.schema_ids:
            data = json.dumps(schema, separators=(",", ":")).encode()
            self.schema_ids[name] = self.writer.register_schema(name=name, encoding="jsonschema", data=data)
        if topic not in self.channel_ids:
            self.channel_ids[topic] = self.writer.register_channel(
                topic=topic, message_encoding="json", schema_id=self.schema_ids[name]
            )
        self.last_ns = max(self.last_ns, ns)  # the log's clock, kept from going back
        self.writer.add_message(
            self.channel_ids[topic],
            log_time=self.last_ns,
            publish_time=self.last_ns,
            sequence=self.counts[topic],
            data=json.dumps(message, separators=(",", ":"), allow_nan=False).encode(),
        )
        self.counts[topic] += 1


def _check_command(command: Any, channel: str, n: int) -> str | None:
    """Why a decoded velocity_command_t cannot be a robot's command, or None."""
    if not (0 <= command.robot_id < n) or channel != f"COPULACOV_CMD_{command.robot_id}":
        return f"robot id {command.robot_id} on {channel}"
    if not all(math.isfinite(v) for v in (command.u1_mps, command.u2_radps)):
        return "a non-finite command"
    return None


def write_mcap(
    log_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    team: str | os.PathLike[str] | None = None,
    scenario: Scenario | None = None,
    grid_rate_hz: float = DEFAULT_GRID_RATE_HZ,
) -> dict[str, int]:
    """Converts a ``copulacov launch`` log into an MCAP file at ``out_path`` (written to a temporary file beside
    it and renamed) and returns the number of messages written per topic (the topics of the module's
    documentation and docs/mcap.md).

    ``team`` is a signed run's team file (default: the ``team.toml`` beside the log); in a signed log only the
    team's genuine, fresh envelopes are exported. ``scenario`` is the scenario the log ran (default: the one
    the log records); it sizes the coverage grid and the drawn radii. ``grid_rate_hz`` is the number of
    fused-coverage grids per second of mission time. Messages that fail the checks replay applies, refused
    envelopes and damaged stretches of the log are skipped and reported in one line on stderr.

    Raises :class:`copulacov.ScenarioError` for a log that cannot be read or names no usable scenario, and
    ``ValueError`` for a ``grid_rate_hz`` that is not a positive number.
    """
    from copulacov_msgs import mocap_poses_t, robot_status_t, velocity_command_t
    from mcap.writer import Writer

    from copulacov import __version__
    from copulacov.replay import (
        SCENARIO_CHANNEL,
        TRUTH_CHANNEL,
        LogReading,
        _check_frame,
        _check_status,
        _matching_scenario,
        _opened_events,
        team_verifier,
    )

    if not (grid_rate_hz > 0 and math.isfinite(grid_rate_hz)):
        raise ValueError(f"grid_rate_hz = {grid_rate_hz!r}: must be a positive number of grids per second")
    path = Path(log_path)
    out = Path(out_path)
    verifier = team_verifier(path, team)
    # A given scenario is taken as the run's (replay checks it against the log's; the launcher ran it itself).
    scenario, _ = _matching_scenario(path, scenario, scenario is None, verifier)
    n = len(scenario.robots)
    status_schema = _lcm_type_schema(robot_status_t)
    command_schema = _lcm_type_schema(velocity_command_t)
    scenario_schema = _obj(
        "copulacov.ScenarioMessage",
        {"text": {"type": "string"}, "source": {"type": "string"}, "overrides": {"type": "array"}},
        "the launcher's scenario message: the scenario's TOML text, its source and the overrides",
    )
    pose_schema = _FOXGLOVE_SCHEMAS["foxglove.PoseInFrame"]
    scene_schema = _FOXGLOVE_SCHEMAS["foxglove.SceneUpdate"]
    reading = LogReading()
    rejected: Counter[str] = Counter()
    first_reason: dict[str, str] = {}
    fused = SensedCoverage(scenario)
    grid_period_us = 1e6 / grid_rate_hz

    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name("." + out.name + ".partial")
    try:
        with open(partial, "wb") as stream:
            writer = Writer(stream)
            writer.start(profile="", library=f"copulacov {__version__}")
            topics = _Topics(writer)
            t0_us: int | None = None
            next_grid_us = 0.0

            def refuse(kind: str, why: str | None) -> None:
                rejected[kind] += 1
                if why is not None:
                    first_reason.setdefault(kind, why)

            def decoded(kind: str, decode: Callable[[bytes], Any], data: bytes) -> Any:
                try:
                    return decode(data)
                except Exception:  # LCM raises ValueError or struct.error for bytes of another shape
                    refuse(kind, None)
                    return None

            for event in _opened_events(path, reading, verifier):
                ns = event.timestamp * 1000
                if not topics.counts:
                    topics.write("/scene", scene_schema, _static_scene(scenario, ns), ns)
                channel = event.channel
                if channel == SCENARIO_CHANNEL:
                    try:
                        info = json.loads(event.data.decode())
                        if not isinstance(info, dict) or not isinstance(info.get("text"), str):
                            raise ValueError
                    except ValueError:
                        refuse("scenario", "not the launcher's JSON")
                        continue
                    topics.write("/scenario", scenario_schema, _finite_or_none(info), ns)
                elif channel in ("COPULACOV_MOCAP", TRUTH_CHANNEL):
                    frame = decoded("mocap_poses_t", mocap_poses_t.decode, event.data)
                    if frame is None:
                        continue
                    why = _check_frame(frame, n)
                    if why is not None:
                        refuse("mocap_poses_t", why)
                        continue
                    tracked = [(rid, k) for k, rid in enumerate(frame.robot_id) if frame.tracked[k]]
                    stamp = _time(ns)
                    if channel == TRUTH_CHANNEL:
                        for rid, k in tracked:
                            pose = _pose(frame.x_m[k], frame.y_m[k], frame.theta_rad[k])
                            message = {"timestamp": stamp, "frame_id": WORLD_FRAME, "pose": pose}
                            topics.write(f"/robot_{rid}/true_pose", pose_schema, message, ns)
                        continue
                    if t0_us is None:
                        t0_us = frame.utime
                    if frame.utime - t0_us >= next_grid_us:
                        topics.write("/coverage", _FOXGLOVE_SCHEMAS["foxglove.Grid"], _grid_message(fused, ns), ns)
                        while next_grid_us <= frame.utime - t0_us:
                            next_grid_us += grid_period_us
                    transforms = []
                    for rid, k in tracked:
                        pose = _pose(frame.x_m[k], frame.y_m[k], frame.theta_rad[k])
                        topics.write(
                            f"/robot_{rid}/pose",
                            pose_schema,
                            {"timestamp": stamp, "frame_id": WORLD_FRAME, "pose": pose},
                            ns,
                        )
                        transforms.append(
                            {
                                "timestamp": stamp,
                                "parent_frame_id": WORLD_FRAME,
                                "child_frame_id": f"robot_{rid}",
                                "translation": pose["position"],
                                "rotation": pose["orientation"],
                            }
                        )
                    if transforms:
                        topics.write(
                            "/tf", _FOXGLOVE_SCHEMAS["foxglove.FrameTransforms"], {"transforms": transforms}, ns
                        )
                elif channel.startswith("COPULACOV_STATUS_"):
                    status = decoded("robot_status_t", robot_status_t.decode, event.data)
                    if status is None:
                        continue
                    why = _check_status(status, channel, n)
                    if why is not None:
                        refuse("robot_status_t", why)
                        continue
                    i = status.robot_id
                    fused.add_status(status)
                    topics.write(f"/robot_{i}/status", status_schema, _lcm_json(status), ns)
                    topics.write(f"/robot_{i}/nearest_uncovered", scene_schema, _nearest_update(status, ns), ns)
                elif channel.startswith("COPULACOV_CMD_"):
                    command = decoded("velocity_command_t", velocity_command_t.decode, event.data)
                    if command is None:
                        continue
                    why = _check_command(command, channel, n)
                    if why is not None:
                        refuse("velocity_command_t", why)
                        continue
                    topics.write(f"/robot_{command.robot_id}/command", command_schema, _lcm_json(command), ns)
            if fused.changed and topics.counts:
                topics.write(
                    "/coverage",
                    _FOXGLOVE_SCHEMAS["foxglove.Grid"],
                    _grid_message(fused, topics.last_ns),
                    topics.last_ns,
                )
            writer.finish()  # type: ignore[no-untyped-call]
        os.replace(partial, out)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    _report_skipped(path, reading, rejected, first_reason, verifier, fused.gaps)
    return dict(sorted(topics.counts.items()))


def _nearest_update(status: Any, ns: int) -> dict[str, Any]:
    """robot i's nearest uncovered point (a sphere) and a line from its pose to it; a deletion when it has none."""
    from copulacov.viewer import COLOURS

    entity_id = f"robot_{status.robot_id}_nearest_uncovered"
    x, y = status.nearest_x_m, status.nearest_y_m
    if not (math.isfinite(x) and math.isfinite(y)):
        return {"deletions": [{"timestamp": _time(ns), "type": 0, "id": entity_id}], "entities": []}
    colour = _rgba(COLOURS[status.robot_id % len(COLOURS)])
    size = {"x": 0.06, "y": 0.06, "z": 0.06}
    line = {
        "type": 0,  # LINE_STRIP
        "pose": _pose(0.0, 0.0),
        "thickness": 0.01,
        "scale_invariant": False,
        "points": [{"x": status.x_m, "y": status.y_m, "z": 0.0}, {"x": x, "y": y, "z": 0.0}],
        "color": colour,
        "colors": [],
        "indices": [],
    }
    sphere = {"pose": _pose(x, y), "size": size, "color": colour}
    return {"deletions": [], "entities": [_entity(ns, entity_id, WORLD_FRAME, spheres=[sphere], lines=[line])]}


def _report_skipped(
    path: Path,
    reading: Any,
    rejected: Counter[str],
    first_reason: dict[str, str],
    verifier: Any,
    gaps: int,
) -> None:
    """One line on stderr when the export skipped anything (as replay reports it), else nothing."""
    refused = dict(verifier.refused) if verifier is not None else {}
    problems = skipped_problems(reading, rejected, first_reason, refused)
    if gaps:
        problems.append(f"{gaps} gap(s) in the robots' sensing credits (the fused coverage lacks them)")
    if problems:
        print(f"copulacov mcap: {path}: " + "; ".join(problems), file=sys.stderr)
