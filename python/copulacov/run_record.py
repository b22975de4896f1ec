"""The schema of a run's record, ``run.npz``: one table of its fields, through which every record is assembled,
written and read, and from which docs/run_format.md is generated (tools/gen_docs.py).

A field's shape is symbolic, e.g. ``("S", "N", 3)``: each letter is a dimension of the record (DIMENSIONS) and has
one value across all of its fields. :func:`conform` checks a record against the table and casts every field to
its dtype; a record that does not match is a programming error of whatever built it (:class:`RunRecordError`).
:func:`read` checks a file the same way and reports one that is not a record as the user's mistake
(``ScenarioError``, naming the file and the field).

Code that reads or writes a field names it through its entry here (``run_record.POSES.name``), so a field renamed
in the table is renamed everywhere, and one removed fails where it is used.

Only NumPy is needed at import (the compiled extension is imported where a user's file is refused), so that
tools/gen_docs.py can load this file from the source tree.
"""

from __future__ import annotations

import os
import zipfile
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DIMENSIONS",
    "FIELDS",
    "FIGURE_FILES",
    "FIGURE_FORMATS",
    "FIGURE_NAMES",
    "KINDS",
    "REPLAY",
    "RUN",
    "Field",
    "RunRecordError",
    "conform",
    "field",
    "figure_files",
    "figure_formats",
    "markdown_dimensions",
    "markdown_table",
    "read",
    "write",
]

#: The figures of a run, in the order :func:`copulacov.plots.plot_run` draws them (each a public function of
#: copulacov.plots of the same name).
FIGURE_NAMES: tuple[str, ...] = ("trajectories", "distances", "coverage_error", "coverage_map", "goal")

#: The file formats the figures are written in (``copulacov run --format``); png is the default.
FIGURE_FORMATS: tuple[str, ...] = ("png", "pdf", "svg")


def figure_files(formats: Sequence[str] = ("png",)) -> tuple[str, ...]:
    """The file names of the figures in ``formats``, figure by figure (``trajectories.png``,
    ``trajectories.pdf``, ``distances.png``, …): the order in which :func:`copulacov.plots.plot_run` returns
    them."""
    return tuple(f"{name}.{fmt}" for name in FIGURE_NAMES for fmt in formats)


def figure_formats(values: Iterable[str]) -> tuple[str, ...]:
    """The figure formats that ``values`` name, each a format or a comma-separated list of them (``"png,pdf"``),
    without repeats, in the order given. Raises ValueError naming a value that is not one of FIGURE_FORMATS, and
    for no format at all."""
    chosen: list[str] = []
    for value in values:
        for part in str(value).split(","):
            fmt = part.strip().lower().removeprefix(".")
            if fmt not in FIGURE_FORMATS:
                where = f" (in {str(value)!r})" if part.strip() != str(value).strip() else ""
                raise ValueError(f"figure format {part.strip()!r}{where}: not one of {', '.join(FIGURE_FORMATS)}")
            if fmt not in chosen:
                chosen.append(fmt)
    if not chosen:
        raise ValueError(f"no figure format given: name one or more of {', '.join(FIGURE_FORMATS)}")
    return tuple(chosen)


#: Every figure file a run's output folder may hold, in every format: Result.save and ``copulacov launch`` remove
#: those of an earlier run that a new save does not write.
FIGURE_FILES: tuple[str, ...] = figure_files(FIGURE_FORMATS)

#: The kinds of run that write a record: in process (``copulacov run``, :func:`copulacov.simulate`, a sweep's
#: runs), and rebuilt from an LCM log of the distributed system (``copulacov launch``, ``copulacov replay``).
RUN = "run"
REPLAY = "replay"
KINDS: tuple[str, ...] = (RUN, REPLAY)
_KIND_NAMES = {RUN: "`run`", REPLAY: "`launch`, `replay`"}  # in docs/run_format.md
_KIND_WRITERS = {RUN: "copulacov run", REPLAY: "copulacov launch and replay"}  # in messages

#: The symbolic dimensions of the fields' shapes.
DIMENSIONS: dict[str, str] = {
    "S": "samples (sample k is at time t[k] = k·dt; the last sample is the final state)",
    "N": "robots",
    "K": "obstacles",
    "P": "robot pairs, N(N−1)/2 (0 with `simulation.record_pair_distances = false`)",
    "E": "avoidance-region entries",
    "nx": "grid points along x",
    "ny": "grid points along y",
}

# The NumPy kinds (dtype.kind) a numeric field of each dtype is cast from; anything else is refused.
_CAST_FROM = {"float64": "fiu", "int32": "iu", "bool": "b"}


@dataclass(frozen=True)
class Field:
    """One array of the record."""

    name: str
    shape: tuple[str | int, ...]  # a letter of DIMENSIONS or a fixed length per axis; () for a scalar
    dtype: str  # "float64", "int32", "bool" or "str" (a NumPy unicode array)
    unit: str  # per component where they differ ("m, m, rad"); "–" for none
    description: str  # Markdown; cites the paper's equations where the field is one of its quantities
    kinds: tuple[str, ...] = KINDS  # the kinds of run that write it
    condition: str | None = None  # written only when this holds (Markdown); None: by every run of its kinds

    @property
    def shape_text(self) -> str:
        return _shape_text(self.shape)

    def cast(self, value: Any) -> np.ndarray:
        """``value`` as an array of this field's dtype (no copy when it is one already)."""
        a = np.asarray(value)
        if self.dtype == "str":
            if a.dtype.kind != "U":
                raise RunRecordError(self.name, "dtype str (NumPy unicode)", f"dtype {a.dtype}")
            return a
        # An empty array's dtype says nothing (np.zeros((0, 2)) for no robot pairs): any numeric one will do.
        if a.dtype.kind not in _CAST_FROM[self.dtype] and not (a.size == 0 and a.dtype.kind in "biuf"):
            raise RunRecordError(self.name, f"dtype {self.dtype}", f"dtype {a.dtype}")
        target = np.dtype(self.dtype)
        if target.kind == "i" and a.dtype != target and a.size:
            info = np.iinfo(target)
            if a.min() < info.min or a.max() > info.max:
                raise RunRecordError(self.name, f"values that fit {self.dtype}", f"{a.min()}…{a.max()}")
        return a.astype(target, copy=False)


class RunRecordError(ValueError):
    """A record that does not match the schema: names the field, what the schema expects and what it got."""

    def __init__(self, field: str, expected: str, got: str):
        super().__init__(f"run record field {field!r}: expected {expected}, got {got}")
        self.field = field
        self.expected = expected
        self.got = got


_TABLE: list[Field] = []


def _field(*args: Any, **kwargs: Any) -> Field:
    entry = Field(*args, **kwargs)
    _TABLE.append(entry)
    return entry


_UNDER_UNCERTAINTY = "under the scenario's `[uncertainty]` ([uncertainty.md](uncertainty.md))"

# The table, in the order of docs/run_format.md and of the arrays in run.npz.
T = _field("t", ("S",), "float64", "s", "sample times")
POSES = _field(
    "poses",
    ("S", "N", 3),
    "float64",
    "m, m, rad",
    "x, y, heading θ ∈ [0, 2π); the true poses (under `[uncertainty]` the robots act on `measured_poses`)",
)
CONTROLS = _field(
    "controls",
    ("S", "N", 2),
    "float64",
    "m/s, rad/s",
    "u1, u2 computed at that sample (eqs. 47–48), after the safety layer: the command applied",
)
SAFETY_INTERVENED = _field(
    "safety_intervened",
    ("S", "N"),
    "bool",
    "–",
    "the safety layer shortened u1 of that command ([safety.md](safety.md)); the summary's `safety_interventions` "
    "counts them over samples 0…S−2 (the last sample's command is never applied)",
)
VALUES = _field(
    "values",
    ("S", "N", 4),
    "float64",
    "–",
    "objective values v1 avoidance, v2 proximity, v3 coverage (as used: normalised or raw), v4 global coverage; "
    "NaN where a robot does not use that objective",
)
GOAL = _field("goal", ("S", "N"), "float64", "–", "goal function ρ_i (eq. 43)")
NEAREST_UNCOVERED = _field(
    "nearest_uncovered",
    ("S", "N", 2),
    "float64",
    "m",
    "each robot's nearest uncovered point x̃*_i (Algorithm 1)",
)
COVERAGE_ERROR = _field(
    "coverage_error",
    ("S", "N"),
    "float64",
    "–",
    "normalised coverage error e_i(t)/e_i(0) of robot i's own map Q_i (eq. 29, Fig. 5)",
)
COVERED_FRACTION = _field(
    "covered_fraction",
    ("S",),
    "float64",
    "–",
    "share of grid points whose union coverage ≥ C*: the true coverage (of the sensing at the true poses)",
)
SENSED_COVERED_FRACTION = _field(
    "sensed_covered_fraction",
    ("S",),
    "float64",
    "–",
    "the same share of the union of what the robots credited themselves with where they measured themselves "
    "([uncertainty.md](uncertainty.md)); equal to `covered_fraction` without uncertainty, at most it with the "
    "bounded credit",
)
MEASURED_POSES = _field(
    "measured_poses",
    ("S", "N", 3),
    "float64",
    "m, m, rad",
    "each robot's own estimate of its pose, on which it acted",
    condition=_UNDER_UNCERTAINTY,
)
ACTING = _field(
    "acting",
    ("S", "N"),
    "bool",
    "–",
    "robot i's estimate of its pose was fresh, so it drove; where false (the estimate older than "
    "`uncertainty.estimate_timeout_s`) it withheld its command (u = 0) and sensed nothing",
    condition=_UNDER_UNCERTAINTY,
)
ROBOT_PAIRS = _field(
    "robot_pairs",
    ("P", 2),
    "int32",
    "–",
    "robot indices (i, j), i < j, in order (0,1), (0,2), …, (1,2), …",
)
ROBOT_DISTANCES = _field(
    "robot_distances",
    ("S", "P"),
    "float64",
    "m",
    "Euclidean distance of each robot pair; with `simulation.record_pair_distances = false` (large teams) P = 0 "
    "and `robot_pairs` is empty",
)
NEAREST_ROBOT_DISTANCE = _field(
    "nearest_robot_distance",
    ("S", "N"),
    "float64",
    "m",
    "distance from robot i to its nearest other robot (+∞ for a single robot); optional for plots (older runs lack it)",
)
OBSTACLE_DISTANCES = _field(
    "obstacle_distances",
    ("S", "N", "K"),
    "float64",
    "m",
    "P-weighted distance ‖x_i − x_k‖_P of robot i to obstacle k",
)
CONNECTED = _field("connected", ("S",), "bool", "–", "link graph (‖x_i − x_j‖ ≤ R̂) connected")
ALL_WITHIN_RANGE = _field(
    "all_within_range",
    ("S",),
    "bool",
    "–",
    "every robot pair within communication range (‖x_i − x_j‖ ≤ R̂: the link graph is complete); the summary's "
    "`proximity_fraction` is its share of the samples",
)
TRACKED = _field(
    "tracked",
    ("S", "N"),
    "bool",
    "–",
    "motion capture measured robot i at that sample (a frame at most 1.5 frame periods old tracked it); false "
    "through a motion-capture pause and a dropout",
    kinds=(REPLAY,),
)
REPORTING = _field(
    "reporting",
    ("S", "N"),
    "bool",
    "–",
    "robot i's latest status at that sample is at most 5 control steps (and 0.25 s) old; where false (a killed or "
    "stalled robot process) its `controls`, `values`, `goal`, `nearest_uncovered` and `coverage_error` are NaN and "
    "`safety_intervened` is false, never its last report carried on; a robot that stopped before its first control "
    "step reports its zero command but no `values`, `goal`, `nearest_uncovered` or `coverage_error` (NaN)",
    kinds=(REPLAY,),
)
MAPS = _field(
    "maps",
    ("N", "nx", "ny"),
    "float64",
    "–",
    "final coverage map Q_i of each robot, indexed [robot, i, j], saturated at C* (robots store min(Q_i, C*) "
    "exactly: only max{0, C* − Q} enters (29), (35) and Algorithm 1); a log of the distributed system does not "
    "hold the robots' maps",
    kinds=(RUN,),
    condition="with `simulation.record_robot_maps = true` (the default)",
)
UNION_MAP = _field(
    "union_map",
    ("nx", "ny"),
    "float64",
    "–",
    "final true union coverage (sum of all robots' sensing)",
)
GRID_ORIGIN = _field("grid_origin", (2,), "float64", "m", "position of grid point (0, 0)")
GRID_SPACING = _field("grid_spacing", (), "float64", "m", "h")
C_STAR = _field("c_star", (), "float64", "–", "C*")
DOMAIN_MIN = _field("domain_min", (2,), "float64", "m", "domain bounds: lower corner")
DOMAIN_MAX = _field("domain_max", (2,), "float64", "m", "domain bounds: upper corner")
OBSTACLES = _field("obstacles", ("K", 2), "float64", "m", "obstacle positions")
OBSTACLE_AVOIDANCE_RADIUS = _field("obstacle_avoidance_radius", ("K",), "float64", "m", "r for robot–obstacle pairs")
OBSTACLE_DETECTION_RADIUS = _field("obstacle_detection_radius", ("K",), "float64", "m", "R for robot–obstacle pairs")
OBSTACLE_WEIGHT_MATRIX = _field(
    "obstacle_weight_matrix",
    ("K", 2, 2),
    "float64",
    "–",
    "P of each obstacle's weighted norm (optional for plots; identity if absent)",
)
AVOIDANCE_RADIUS = _field("avoidance_radius", ("N",), "float64", "m", "r of each robot")
DETECTION_RADIUS = _field("detection_radius", ("N",), "float64", "m", "R of each robot")
COMMUNICATION_RADIUS = _field("communication_radius", ("N",), "float64", "m", "R̂ of each robot")
SENSING_RADIUS = _field("sensing_radius", ("N",), "float64", "m", "R̃ of each robot")
ROBOT_NAMES = _field("robot_names", ("N",), "str", "–", "robot names")
SCENARIO_TOML = _field(
    "scenario_toml",
    (),
    "str",
    "–",
    "the resolved scenario the run ran, every key written out (`Scenario.to_toml()`; `summary.json` holds it too, "
    "with its SHA-256 `scenario_sha256`): `copulacov run` of the run's folder runs it again; optional for plots",
)
COVERAGE_TIME_S = _field("coverage_time_s", (), "float64", "s", "first time of full coverage, NaN when not reached")
ENTRIES_TIME = _field(
    "entries_time",
    ("E",),
    "float64",
    "s",
    "avoidance-region entries, one per entry: robot `entries_robot` came within its avoidance radius of robot / "
    "obstacle `entries_other` (closest distance `entries_distance`, P-weighted for obstacles); the start of the "
    "step in which it happened",
)
ENTRIES_ROBOT = _field("entries_robot", ("E",), "int32", "–", "the robot of each entry")
ENTRIES_OTHER = _field(
    "entries_other", ("E",), "int32", "–", "the other robot, or the obstacle where `entries_is_obstacle`"
)
ENTRIES_IS_OBSTACLE = _field(
    "entries_is_obstacle", ("E",), "bool", "–", "the entry is into an obstacle's avoidance region"
)
ENTRIES_DISTANCE = _field(
    "entries_distance",
    ("E",),
    "float64",
    "m",
    "closest distance along the step (P-weighted for obstacles)",
)

FIELDS: tuple[Field, ...] = tuple(_TABLE)
_BY_NAME: dict[str, Field] = {f.name: f for f in FIELDS}
if len(_BY_NAME) != len(FIELDS):
    raise RuntimeError("run_record: two fields of the table share a name")


def field(name: str) -> Field:
    """The field called ``name``; KeyError naming it for a name the schema does not have."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a field of the run record (docs/run_format.md)") from None


def _required(kind: str | None) -> list[str]:
    """The fields every record of ``kind`` holds (of any kind: those every kind writes unconditionally)."""
    kinds = KINDS if kind is None else (kind,)
    return [f.name for f in FIELDS if f.condition is None and all(k in f.kinds for k in kinds)]


def _shape_text(shape: Iterable[object]) -> str:
    items = [str(s) for s in shape]
    return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"


def conform(
    arrays: Mapping[str, Any],
    kind: str | None = None,
    required: Iterable[str] | None = None,
    needed_by: str = "the caller",
) -> dict[str, np.ndarray]:
    """The record ``arrays`` checked against the schema: each field cast to its dtype, in the table's order.

    ``kind`` (RUN or REPLAY) is the run that wrote it; a field it does not write is refused, and every field it
    always writes is required. Without ``kind``, any field of the table is accepted and those of every kind are
    required; ``required`` replaces the required fields (a partial record, e.g. what the figures need, which
    ``needed_by`` names in the message).
    Shapes are checked against the symbolic dimensions, which must agree across fields (the first field with a
    dimension sets it). Raises RunRecordError naming the field, what was expected and what it got.
    """
    if kind is not None and kind not in KINDS:
        raise ValueError(f"kind {kind!r}: must be one of {', '.join(KINDS)}")
    for name in arrays:
        entry = _BY_NAME.get(name)
        if entry is None:
            raise RunRecordError(name, "a field of the schema (docs/run_format.md)", "a name it does not have")
        if kind is not None and kind not in entry.kinds:
            only = " and ".join(_KIND_WRITERS[k] for k in entry.kinds)
            raise RunRecordError(name, f"no such field in a record of {_KIND_WRITERS[kind]}", f"it (of {only} only)")
    needed = _required(kind) if required is None else [field(name).name for name in required]
    for name in needed:
        if name not in arrays:
            where = (
                f"required by {needed_by}"
                if required is not None
                else f"in every record of {'a run' if kind is None else _KIND_WRITERS.get(kind, 'a run')}"
            )
            raise RunRecordError(name, f"the field ({where})", "a record without it")
    sizes: dict[str, tuple[int, str]] = {}  # dimension -> (its size, the field that set it)
    out: dict[str, np.ndarray] = {}
    for entry in FIELDS:
        if entry.name not in arrays:
            continue
        a = entry.cast(arrays[entry.name])
        _check_shape(entry, a.shape, sizes)
        out[entry.name] = a
    if "P" in sizes and "N" in sizes:
        (pairs, by), n = sizes["P"], sizes["N"][0]
        if pairs not in (0, n * (n - 1) // 2):
            raise RunRecordError(by, f"P = 0 or N(N−1)/2 = {n * (n - 1) // 2} pairs for N = {n}", f"P = {pairs}")
    return out


def _check_shape(entry: Field, shape: tuple[int, ...], sizes: dict[str, tuple[int, str]]) -> None:
    def expected(why: str = "") -> str:
        concrete = [sizes[s][0] if isinstance(s, str) and s in sizes else s for s in entry.shape]
        resolved = f" = {_shape_text(concrete)}" if concrete != list(entry.shape) else ""
        return f"shape {entry.shape_text}{resolved}{why}"

    if len(shape) != len(entry.shape):
        raise RunRecordError(entry.name, expected(), f"shape {_shape_text(shape)}")
    for symbol, size in zip(entry.shape, shape):
        if isinstance(symbol, int):
            if size != symbol:
                raise RunRecordError(entry.name, expected(), f"shape {_shape_text(shape)}")
        elif symbol not in sizes:
            sizes[symbol] = (size, entry.name)
        elif sizes[symbol][0] != size:
            known, by = sizes[symbol]
            raise RunRecordError(
                entry.name, expected(f" ({symbol} = {known} as in {by!r})"), f"shape {_shape_text(shape)}"
            )


def _kind_of(names: Iterable[str]) -> str | None:
    """The kind of run a record with these fields comes from, when a field only one kind writes says so."""
    present = [_BY_NAME[n] for n in names if n in _BY_NAME]
    for kind in KINDS:
        if any(f.kinds == (kind,) for f in present):
            return kind
    return None


def write(path: str | os.PathLike[str], arrays: Mapping[str, Any], kind: str) -> None:
    """Writes the record ``arrays`` of a run of ``kind`` to ``path`` (NumPy ``savez_compressed``), after
    :func:`conform`: a file written here always matches the schema."""
    # mypy matches the ** to savez_compressed's allow_pickle: bool too; the schema has no field of that name.
    np.savez_compressed(path, **conform(arrays, kind))  # type: ignore[arg-type]


def read(
    path: str | os.PathLike[str], required: Iterable[str] | None = None, needed_by: str = "the caller"
) -> dict[str, np.ndarray]:
    """The record in the ``run.npz`` at ``path``, checked against the schema like :func:`conform` (the kind of
    run from its fields; ``required`` as there, e.g. the fields the figures need, so that an older run without
    a newer field still plots). A file that is not such a record (unreadable, not an .npz, or a field unknown,
    missing, of another dtype or of a shape that disagrees) raises ScenarioError naming the file and the field.
    """
    from copulacov._core import ScenarioError

    path = Path(path)
    try:
        data = np.load(path, allow_pickle=False)
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read the run record ({e.strerror or e})") from None
    except (ValueError, EOFError, zipfile.BadZipFile):  # NumPy's own words would suggest unpickling it
        raise ScenarioError(f"{path}: not a NumPy .npz archive (the file a run writes as run.npz)") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ScenarioError(f"{path}: a single NumPy array, not the .npz archive of a run record")
    with data:
        arrays: dict[str, np.ndarray] = {}
        for name in data.files:
            try:
                arrays[name] = data[name]
            except (ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as e:
                raise ScenarioError(f"{path}: run record field {name!r} cannot be read ({e})") from None
    try:
        return conform(arrays, _kind_of(arrays), required, needed_by)
    except RunRecordError as e:
        raise ScenarioError(f"{path}: {e}") from None


def markdown_table() -> str:
    """The table of docs/run_format.md: one row per field, in the table's order."""
    rows = [
        "| field | shape | dtype | unit | written by | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for f in FIELDS:
        runs = "every run" if f.kinds == KINDS else ", ".join(_KIND_NAMES[k] for k in f.kinds) + " only"
        if f.condition is not None:
            runs += ", " + f.condition
        cells = [f"`{f.name}`", f.shape_text, f.dtype, f.unit, runs, f.description]
        for cell in cells:
            if "|" in cell or "\n" in cell:
                raise ValueError(f"run_record: field {f.name!r}: a table cell cannot hold '|' or a line break")
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def markdown_dimensions() -> str:
    """The symbolic dimensions of the shapes, a Markdown list."""
    return "".join(f"- {symbol}: {meaning}\n" for symbol, meaning in DIMENSIONS.items())
