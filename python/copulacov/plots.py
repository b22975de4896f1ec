"""Figures of one simulation run, drawn from the arrays of ``run.npz`` (docs/run_format.md), and the coverage
times of a sweep.

The figures follow Valicka et al. (2014): :func:`trajectories` (Fig. 2), :func:`distances` between robots and
to obstacles (Figs. 3–4), :func:`coverage_error` (Fig. 5), the final :func:`coverage_map` (Fig. 6) and the
:func:`goal` functions (Fig. 7); :func:`coverage_times` draws a sweep's table. Each returns a
:class:`matplotlib.figure.Figure` built without pyplot (no global state), so they can be drawn in threads and a
Jupyter notebook shows the returned figure inline; :func:`plot_run` writes them all as PNG, PDF or SVG files.

Per-robot curves that coincide (robots that share one map have the same coverage error) are drawn once, with a
legend entry naming the robots (``robots 1–3 (identical)``). A goal or distance series that chatters (flips
direction from step to step, which a plain line draws as a filled band) is drawn as its rolling mean over a short
window with the window's minimum–maximum shaded, so that the minimum distances stay visible; ``raw=True`` draws the
samples as they are.
"""

from __future__ import annotations

import io
import json
import math
import os
import pathlib
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeAlias

import matplotlib
import matplotlib.path
import matplotlib.ticker
import numpy as np
from matplotlib import patheffects
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Colormap, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Rectangle

from copulacov import run_record as rr
from copulacov._core import ScenarioError

__all__ = [
    "FIGURE_FILES",
    "FIGURE_FORMATS",
    "FIGURE_NAMES",
    "REQUIRED_KEYS",
    "RunLike",
    "coverage_error",
    "coverage_map",
    "coverage_times",
    "distances",
    "goal",
    "plot_file",
    "plot_run",
    "trajectories",
]

#: The figures of a run, in the order :func:`plot_run` writes them (copulacov.run_record).
FIGURE_NAMES = rr.FIGURE_NAMES
#: The file formats :func:`plot_run` writes (``formats=``).
FIGURE_FORMATS = rr.FIGURE_FORMATS
#: Every figure file :func:`plot_run` may write, in every format (copulacov.run_record).
FIGURE_FILES = rr.FIGURE_FILES

#: The fields of the run record (copulacov.run_record) the figures need. They draw the others when present:
#: ``nearest_robot_distance``, ``obstacle_weight_matrix`` (identity when absent) and the ``entries_*`` (E = 0).
REQUIRED_KEYS: tuple[str, ...] = tuple(
    f.name
    for f in (
        rr.T,
        rr.POSES,
        rr.GOAL,
        rr.COVERAGE_ERROR,
        rr.COVERED_FRACTION,
        rr.ROBOT_PAIRS,
        rr.ROBOT_DISTANCES,
        rr.OBSTACLE_DISTANCES,
        rr.UNION_MAP,
        rr.GRID_ORIGIN,
        rr.GRID_SPACING,
        rr.C_STAR,
        rr.DOMAIN_MIN,
        rr.DOMAIN_MAX,
        rr.OBSTACLES,
        rr.OBSTACLE_AVOIDANCE_RADIUS,
        rr.OBSTACLE_DETECTION_RADIUS,
        rr.AVOIDANCE_RADIUS,
        rr.DETECTION_RADIUS,
        rr.COMMUNICATION_RADIUS,
        rr.ROBOT_NAMES,
        rr.COVERAGE_TIME_S,
    )
)

# The avoidance-region entries: all of them or none.
_ENTRY_FIELDS: tuple[rr.Field, ...] = (
    rr.ENTRIES_TIME,
    rr.ENTRIES_ROBOT,
    rr.ENTRIES_OTHER,
    rr.ENTRIES_IS_OBSTACLE,
    rr.ENTRIES_DISTANCE,
)

_DPI = 150
_MAX_LABELLED_LINES = 12  # beyond this many distance curves, draw them thin and unlabelled
_AVOID_COLOUR = "red"
_DETECT_COLOUR = "k"
_COMM_COLOUR = "k"
_COVER_COLOUR = "k"
_OBSTACLE_COLOUR = "0.15"
_COVERAGE_TIME_COLOUR = "k"


@dataclass(frozen=True)
class _Run:
    """The arrays the figures draw, checked against the run record's schema (each is the field of its name)."""

    t: np.ndarray  # (S,)
    poses: np.ndarray  # (S, N, 3)
    goal: np.ndarray  # (S, N)
    coverage_error: np.ndarray  # (S, N)
    covered_fraction: np.ndarray  # (S,)
    robot_pairs: np.ndarray  # (P, 2)
    robot_distances: np.ndarray  # (S, P)
    nearest_robot_distance: np.ndarray | None  # (S, N), optional (older runs lack it)
    obstacle_distances: np.ndarray  # (S, N, K)
    union_map: np.ndarray  # (nx, ny)
    grid_origin: np.ndarray  # (2,)
    grid_spacing: float
    c_star: float
    domain_min: np.ndarray  # (2,)
    domain_max: np.ndarray  # (2,)
    obstacles: np.ndarray  # (K, 2)
    obstacle_avoidance_radius: np.ndarray  # (K,)
    obstacle_detection_radius: np.ndarray  # (K,)
    obstacle_weight_matrix: np.ndarray  # (K, 2, 2), P of the robot–obstacle norm
    avoidance_radius: np.ndarray  # (N,)
    detection_radius: np.ndarray  # (N,)
    communication_radius: np.ndarray  # (N,)
    robot_names: list[str]
    coverage_time_s: float
    entries_time: np.ndarray  # (E,)
    entries_robot: np.ndarray  # (E,)
    entries_other: np.ndarray  # (E,)
    entries_is_obstacle: np.ndarray  # (E,)
    entries_distance: np.ndarray  # (E,)

    @property
    def n_robots(self) -> int:
        return int(self.poses.shape[1])

    @property
    def n_obstacles(self) -> int:
        return int(self.obstacles.shape[0])

    @property
    def n_entries(self) -> int:
        return int(self.entries_time.shape[0])


class _RecordedRun(Protocol):
    """What the figures read of a :class:`copulacov.Result`: its arrays and its summary."""

    @property
    def arrays(self) -> Mapping[str, np.ndarray]: ...

    @property
    def summary(self) -> Mapping[str, Any]: ...


#: What the figure functions draw: a :class:`copulacov.Result`, the path of a ``run.npz`` (or of the folder that
#: holds it), or a mapping of the run record's arrays (e.g. ``copulacov.run_record.read(path)``).
RunLike: TypeAlias = "_RecordedRun | str | os.PathLike[str] | Mapping[str, np.ndarray]"

#: Where a figure function draws: a new figure (None), one Axes, or one Axes per panel.
AxesLike: TypeAlias = "Axes | Sequence[Axes] | None"


def trajectories(run: RunLike, ax: Axes | None = None, *, title: str | None = None) -> Figure:
    """Fig. 2: every robot's path with its start (circle) and end pose (triangle along the heading), the domain,
    the obstacles with their avoidance and detection regions, and the avoidance-region entries (red crosses).

    :param run: a :class:`copulacov.Result`, a ``run.npz`` path (or its folder) or a mapping of its arrays.
    :param ax: the Axes to draw into (its figure is returned); by default a new figure with the legend beside it.
    :param title: prefix of the axes title; by default the scenario's name (none for a mapping of arrays).
    :returns: the figure drawn into.
    :raises ValueError: for arrays the figures cannot draw (a path: ``ScenarioError`` naming the file).
    """
    r, name = _load(run)
    fig, (axes,), owned = _target(ax, ("trajectories",), "trajectories", _trajectories_size(r))
    _draw_trajectories(r, axes, _robot_colours(r.n_robots), _pick_title(title, name), owned)
    return fig


def distances(
    run: RunLike,
    ax: AxesLike = None,
    *,
    panels: Sequence[str] | None = None,
    raw: bool = False,
    title: str | None = None,
) -> Figure:
    """Figs. 3–4: distances between robot pairs (panel ``"robots"``) and robot–obstacle P-distances (panel
    ``"obstacles"``), each with the avoidance, detection (and communication) radii.

    Without pair distances in the record (``simulation.record_pair_distances = false``) the robot panel shows
    each robot's distance to its nearest robot. A chattering series is drawn as its rolling mean with the
    window's minimum–maximum shaded (the shading reaches the true minimum distance).

    :param run: a :class:`copulacov.Result`, a ``run.npz`` path (or its folder) or a mapping of its arrays.
    :param ax: one Axes per panel drawn (a single Axes when one panel is drawn); by default a new figure.
    :param panels: the panels to draw, in order, from ``("robots", "obstacles")``; by default those the run has
        data for (robot pairs when N ≥ 2, obstacles when K ≥ 1), or a single panel saying there is none.
    :param raw: draw every sample as recorded instead of the mean and min–max envelope of chattering series.
    :param title: prefix of the panel titles; by default the scenario's name (none for a mapping of arrays).
    :returns: the figure drawn into.
    :raises ValueError: for an unknown panel, a number of axes that is not the number of panels, or arrays the
        figures cannot draw (a path: ``ScenarioError`` naming the file).
    """
    r, name = _load(run)
    chosen = _distance_panels(r) if panels is None else _check_panels(panels, ("robots", "obstacles"), "distances")
    fig, axes, _ = _target(ax, chosen or ("none",), "distances", (10.0, 4.2 * max(len(chosen), 1) + 0.3))
    _draw_distances(r, axes, chosen, _robot_colours(r.n_robots), _pick_title(title, name), raw)
    return fig


def coverage_error(
    run: RunLike,
    ax: AxesLike = None,
    *,
    panels: Sequence[str] = ("error", "covered"),
    title: str | None = None,
) -> Figure:
    """Fig. 5: the normalised coverage error e_i(t)/e_i(0) of each robot's own map (panel ``"error"``) and the
    share of the domain the union of the maps covers (panel ``"covered"``), with the time of full coverage.

    Robots whose curves coincide (they share one map) are drawn as one curve named ``robots 1–3 (identical)``.

    :param run: a :class:`copulacov.Result`, a ``run.npz`` path (or its folder) or a mapping of its arrays.
    :param ax: one Axes per panel drawn (a single Axes when one panel is drawn); by default a new figure.
    :param panels: the panels to draw, in order, from ``("error", "covered")``.
    :param title: prefix of the first panel's title; by default the scenario's name.
    :returns: the figure drawn into.
    :raises ValueError: for an unknown panel, a number of axes that is not the number of panels, or arrays the
        figures cannot draw (a path: ``ScenarioError`` naming the file).
    """
    r, name = _load(run)
    chosen = _check_panels(panels, ("error", "covered"), "coverage_error")
    ratios = [3.0 if p == "error" else 2.0 for p in chosen]
    size = (10.0, 7.0 * sum(ratios) / 5.0)
    fig, axes, _ = _target(ax, chosen, "coverage_error", size, height_ratios=ratios)
    _draw_coverage_error(r, axes, chosen, _robot_colours(r.n_robots), _pick_title(title, name))
    return fig


def coverage_map(run: RunLike, ax: Axes | None = None, *, title: str | None = None) -> Figure:
    """Fig. 6: the final union coverage Q over the domain with the C* contour, the final robot poses and the
    obstacles with their regions; a colour bar beside the axes.

    :param run: a :class:`copulacov.Result`, a ``run.npz`` path (or its folder) or a mapping of its arrays.
    :param ax: the Axes to draw into (its figure is returned, the colour bar takes room beside it); by default a
        new figure with the legend below the map.
    :param title: prefix of the axes title; by default the scenario's name (none for a mapping of arrays).
    :returns: the figure drawn into.
    :raises ValueError: for arrays the figures cannot draw (a path: ``ScenarioError`` naming the file).
    """
    r, name = _load(run)
    fig, (axes,), owned = _target(ax, ("coverage_map",), "coverage_map", _coverage_map_size(r))
    _draw_coverage_map(r, axes, _robot_colours(r.n_robots), _pick_title(title, name), owned)
    return fig


def goal(run: RunLike, ax: Axes | None = None, *, raw: bool = False, title: str | None = None) -> Figure:
    """Fig. 7: each robot's goal function ρ_i against time (log y when positive and spanning over three decades),
    with the time of full coverage.

    Robots whose curves coincide are drawn as one curve named ``robots 1–3 (identical)``; a chattering series as
    its rolling mean with the window's minimum–maximum shaded.

    :param run: a :class:`copulacov.Result`, a ``run.npz`` path (or its folder) or a mapping of its arrays.
    :param ax: the Axes to draw into (its figure is returned); by default a new figure.
    :param raw: draw every sample as recorded instead of the mean and min–max envelope of chattering series.
    :param title: prefix of the axes title; by default the scenario's name (none for a mapping of arrays).
    :returns: the figure drawn into.
    :raises ValueError: for arrays the figures cannot draw (a path: ``ScenarioError`` naming the file).
    """
    r, name = _load(run)
    fig, (axes,), _ = _target(ax, ("goal",), "goal", (10.0, 5.0))
    _draw_goal(r, axes, _robot_colours(r.n_robots), _pick_title(title, name), raw)
    return fig


def plot_run(
    run: RunLike,
    out_dir: str | os.PathLike[str],
    formats: Sequence[str] = ("png",),
    title: str | None = None,
) -> list[pathlib.Path]:
    """Write the five figures of one run into the folder ``out_dir`` (made if need be) in each of ``formats`` and
    return their paths, figure by figure (the order of ``copulacov.run_record.figure_files(formats)``).

    ``run`` is a :class:`copulacov.Result`, a ``run.npz`` path or a mapping of the fields of the run record
    (docs/run_format.md), e.g. ``copulacov.run_record.read(path)``; at least REQUIRED_KEYS. ``formats`` are
    ``"png"``, ``"pdf"`` and ``"svg"`` (PDF and SVG are vector files, without a creation date so that the same run
    gives the same file). ``title`` (by default the scenario's name) is prefixed to every figure title. Each file is
    written beside its final name and moved into place when complete. Raises ValueError naming a field that is
    missing, unknown or of a dtype or shape that does not match the schema (copulacov.run_record.RunRecordError),
    one whose values the figures cannot draw, and a format that is not one of FIGURE_FORMATS.
    """
    chosen = rr.figure_formats(formats)
    r, name = _load(run)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return _draw(r, out, chosen, _pick_title(title, name))


def plot_file(
    path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str] | None = None,
    title: str | None = None,
    formats: Sequence[str] = ("png",),
) -> list[pathlib.Path]:
    """Draws the figures of the ``run.npz`` at ``path`` (or in the folder ``path``) again, into the folder
    ``out_dir`` (default: beside it; made if need be) in each of ``formats``, titled ``title`` or by the scenario
    the ``summary.json`` beside it names.

    The file is read through the run record's schema (copulacov.run_record.read): one that is not a run's
    record, or whose arrays the figures cannot draw, raises ScenarioError naming the file and the field.
    """
    chosen = rr.figure_formats(formats)
    path = _record_path(path)
    r, name = _load(path)
    out = pathlib.Path(out_dir) if out_dir is not None else path.parent
    out.mkdir(parents=True, exist_ok=True)
    return _draw(r, out, chosen, _pick_title(title, name))


def _record_path(path: str | os.PathLike[str]) -> pathlib.Path:
    path = pathlib.Path(path)
    return path / "run.npz" if path.is_dir() else path


def _load(run: RunLike) -> tuple[_Run, str | None]:
    """The run's arrays checked for the figures, and the name of its scenario when the run records one."""
    if isinstance(run, (str, os.PathLike)):
        path = _record_path(run)
        arrays = rr.read(path, required=REQUIRED_KEYS, needed_by="the figures")
        try:
            parsed = _parse(arrays)
        except ValueError as e:  # values the figures cannot draw, or the avoidance-region entries given in part
            raise ScenarioError(f"{path}: {e}") from None
        return parsed, _scenario_name(path.parent / "summary.json")
    if isinstance(run, Mapping):
        return _parse(run), None
    recorded = getattr(run, "arrays", None)
    if isinstance(recorded, Mapping):
        name = getattr(run, "summary", {}).get("scenario")
        return _parse(recorded), name if isinstance(name, str) and name else None
    raise TypeError(f"run: a copulacov.Result, a run.npz path or a mapping of its arrays, not {type(run).__name__}")


def _pick_title(title: str | None, name: str | None) -> str | None:
    """The given title ("" for none), else the scenario's name."""
    if title is None:
        return name
    return title or None


def _scenario_name(summary: pathlib.Path) -> str | None:
    """The scenario a run's summary.json names, or None (the title is a convenience: a damaged one is skipped)."""
    try:
        name = json.loads(summary.read_text(encoding="utf-8")).get("scenario")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) and name else None


class _ShownFigure(Figure):
    """A Figure that Jupyter shows inline without pyplot: IPython's rich display calls ``_repr_png_`` when no
    inline backend has registered a display for figures (one that has takes precedence, so it is never shown
    twice)."""

    def _repr_png_(self) -> bytes:
        buffer = io.BytesIO()
        self.savefig(buffer, format="png")
        return buffer.getvalue()


def _check_panels(panels: Sequence[str], known: tuple[str, ...], figure: str) -> tuple[str, ...]:
    chosen = (panels,) if isinstance(panels, str) else tuple(panels)
    for p in chosen:
        if p not in known:
            raise ValueError(f"{figure}: panel {p!r} is not one of {', '.join(known)}")
    if not chosen or len(set(chosen)) != len(chosen):
        raise ValueError(f"{figure}: panels {list(chosen)}: give each of {', '.join(known)} at most once, at least one")
    return chosen


def _target(
    ax: AxesLike,
    panels: Sequence[str],
    figure: str,
    size: tuple[float, float],
    height_ratios: Sequence[float] | None = None,
) -> tuple[Figure, list[Axes], bool]:
    """The figure and one Axes per panel: a new figure (True: the figure is ours, its legends may sit outside
    the axes), or the given Axes, which must be one per panel (False)."""
    if ax is None:
        fig = _ShownFigure(figsize=size, layout="constrained")
        FigureCanvasAgg(fig)  # savefig and Jupyter's display need a canvas; Agg draws without a display
        ratios = {"height_ratios": list(height_ratios)} if height_ratios is not None else None
        grid = fig.subplots(len(panels), 1, sharex=True, squeeze=False, gridspec_kw=ratios)
        return fig, list(grid[:, 0]), True
    axes = [ax] if isinstance(ax, Axes) else list(ax)
    if len(axes) != len(panels) or not all(isinstance(a, Axes) for a in axes):
        raise ValueError(
            f"{figure}: draws {len(panels)} panel(s) ({', '.join(panels)}): ax must be "
            + ("one Axes" if len(panels) == 1 else f"a sequence of {len(panels)} Axes")
            + f", not {len(axes)} item(s) (choose the panels with panels=)"
        )
    root: object = axes[0].figure
    while root is not None and not isinstance(root, Figure):  # an Axes of a SubFigure: the figure holding it
        parent = getattr(root, "figure", None)
        root = parent if parent is not root else None
    if not isinstance(root, Figure):
        raise ValueError(f"{figure}: ax is not in a figure")
    return root, axes, False


def _draw(r: _Run, out: pathlib.Path, formats: Sequence[str], title: str | None) -> list[pathlib.Path]:
    colours = _robot_colours(r.n_robots)
    paths: list[pathlib.Path] = []
    for name in rr.FIGURE_NAMES:
        fig = _new_run_figure(r, name, colours, title)
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            partial = out / f".{name}.{fmt}.partial"
            try:
                fig.savefig(
                    partial,
                    format=fmt,
                    dpi=_DPI,
                    bbox_inches="tight",
                    pad_inches=0.1,
                    metadata=_REPRODUCIBLE_METADATA.get(fmt),
                )
                os.replace(partial, path)
            finally:
                partial.unlink(missing_ok=True)
            paths.append(path)
        fig.clear()
    return paths


# No creation date in vector files: the same run gives the same bytes.
_REPRODUCIBLE_METADATA: dict[str, dict[str, Any]] = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}


def _new_run_figure(r: _Run, name: str, colours: Sequence[Colour], title: str | None) -> Figure:
    """A new figure of ``name`` (one of FIGURE_NAMES) with every panel the run has data for."""
    if name == "trajectories":
        fig, (ax,), _ = _target(None, (name,), name, _trajectories_size(r))
        _draw_trajectories(r, ax, colours, title, True)
    elif name == "distances":
        chosen = _distance_panels(r)
        fig, axes, _ = _target(None, chosen or ("none",), name, (10.0, 4.2 * max(len(chosen), 1) + 0.3))
        _draw_distances(r, axes, chosen, colours, title, False)
    elif name == "coverage_error":
        fig, axes, _ = _target(None, ("error", "covered"), name, (10.0, 7.0), height_ratios=(3, 2))
        _draw_coverage_error(r, axes, ("error", "covered"), colours, title)
    elif name == "coverage_map":
        fig, (ax,), _ = _target(None, (name,), name, _coverage_map_size(r))
        _draw_coverage_map(r, ax, colours, title, True)
    else:
        fig, (ax,), _ = _target(None, (name,), name, (10.0, 5.0))
        _draw_goal(r, ax, colours, title, False)
    return fig


# ----------------------------------------------------------------------------------------------- parsing


def _parse(run: Mapping[str, np.ndarray]) -> _Run:
    entries = any(f.name in run for f in _ENTRY_FIELDS)
    required = REQUIRED_KEYS + tuple(f.name for f in _ENTRY_FIELDS if entries)
    a = rr.conform(run, required=required, needed_by="the figures")
    s, n = a[rr.POSES.name].shape[:2]
    if s < 1:
        raise ValueError(f"run[{rr.T.name!r}] is empty")
    if n < 1:
        raise ValueError(f"run[{rr.POSES.name!r}] has no robots")
    k = a[rr.OBSTACLES.name].shape[0]
    robot_pairs = a[rr.ROBOT_PAIRS.name]
    if robot_pairs.size and (robot_pairs.min() < 0 or robot_pairs.max() >= n):
        raise ValueError(f"run[{rr.ROBOT_PAIRS.name!r}] holds indices outside 0..{n - 1}")
    if a[rr.UNION_MAP.name].size == 0:
        raise ValueError(f"run[{rr.UNION_MAP.name!r}] is empty")

    def optional(entry: rr.Field, default: np.ndarray | None = None) -> np.ndarray:
        """The field, or for a record without it ``default`` (none given: an empty array of its dtype)."""
        if entry.name in a:
            return a[entry.name]
        return np.zeros(0, dtype=entry.dtype) if default is None else default

    return _Run(
        t=a[rr.T.name],
        poses=a[rr.POSES.name],
        goal=a[rr.GOAL.name],
        coverage_error=a[rr.COVERAGE_ERROR.name],
        covered_fraction=a[rr.COVERED_FRACTION.name],
        robot_pairs=robot_pairs,
        robot_distances=a[rr.ROBOT_DISTANCES.name],
        nearest_robot_distance=a.get(rr.NEAREST_ROBOT_DISTANCE.name),
        obstacle_distances=a[rr.OBSTACLE_DISTANCES.name],
        union_map=a[rr.UNION_MAP.name],
        grid_origin=a[rr.GRID_ORIGIN.name],
        grid_spacing=float(a[rr.GRID_SPACING.name]),
        c_star=float(a[rr.C_STAR.name]),
        domain_min=a[rr.DOMAIN_MIN.name],
        domain_max=a[rr.DOMAIN_MAX.name],
        obstacles=a[rr.OBSTACLES.name],
        obstacle_avoidance_radius=a[rr.OBSTACLE_AVOIDANCE_RADIUS.name],
        obstacle_detection_radius=a[rr.OBSTACLE_DETECTION_RADIUS.name],
        obstacle_weight_matrix=optional(rr.OBSTACLE_WEIGHT_MATRIX, np.broadcast_to(np.eye(2), (k, 2, 2))),
        avoidance_radius=a[rr.AVOIDANCE_RADIUS.name],
        detection_radius=a[rr.DETECTION_RADIUS.name],
        communication_radius=a[rr.COMMUNICATION_RADIUS.name],
        robot_names=[str(x) for x in a[rr.ROBOT_NAMES.name]],
        coverage_time_s=float(a[rr.COVERAGE_TIME_S.name]),
        entries_time=optional(rr.ENTRIES_TIME),
        entries_robot=optional(rr.ENTRIES_ROBOT),
        entries_other=optional(rr.ENTRIES_OTHER),
        entries_is_obstacle=optional(rr.ENTRIES_IS_OBSTACLE),
        entries_distance=optional(rr.ENTRIES_DISTANCE),
    )


# ----------------------------------------------------------------------------------------------- helpers


Colour = tuple[float, float, float, float]  # RGBA, as a colormap gives it


def _robot_colours(n: int) -> list[Colour]:
    """tab10 for up to 10 robots, tab20 beyond (the same colour for a robot in every figure)."""
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def _title(ax: Axes, text: str, title: str | None) -> None:
    ax.set_title(f"{title} — {text}" if title else text)


# Beyond this many entries (large teams) a legend would crowd the axes out of the figure: none is drawn.
_MAX_LEGEND_ENTRIES = 40


def _legend_outside(ax: Axes, n_entries: int, **kwargs: object) -> None:
    """Legend to the right of the axes; several columns when it has many entries."""
    if n_entries == 0 or n_entries > _MAX_LEGEND_ENTRIES:
        return
    ncol = 1 if n_entries <= 14 else 2
    ax.legend(
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
        ncol=ncol,
        fontsize="small" if n_entries <= 14 else "x-small",
        **kwargs,
    )


def _figure_legend(ax: Axes, handles: Sequence[Artist], side: str, owned: bool, **kwargs: object) -> None:
    """Legend right of / below the axes: the figure's, laid out by constrained layout (matplotlib >= 3.7), when
    the figure is ours; else the axes' own, so that it stays beside the axes it names."""
    if len(handles) > _MAX_LEGEND_ENTRIES:
        return
    fig = ax.figure
    if owned and isinstance(fig, Figure):
        try:
            fig.legend(
                handles=handles,
                loc="outside right upper" if side == "right" else "outside lower center",
                **kwargs,
            )
            return
        except ValueError:  # no "outside" locations before matplotlib 3.7
            pass
    if side == "right":
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)
    else:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), **kwargs)


def _finite_range(a: np.ndarray) -> tuple[int, int] | None:
    """Indices of the first and last sample with finite x and y, or None."""
    ok = np.flatnonzero(np.all(np.isfinite(a[:, :2]), axis=1))
    if ok.size == 0:
        return None
    return int(ok[0]), int(ok[-1])


def _heading_marker(theta: float) -> matplotlib.path.Path:
    """An isosceles triangle pointing along heading ``theta`` (rad), as the path matplotlib makes of a marker's
    vertices."""
    c, s = math.cos(theta), math.sin(theta)
    base = ((1.0, 0.0), (-0.7, 0.55), (-0.4, 0.0), (-0.7, -0.55), (1.0, 0.0))
    return matplotlib.path.Path([(c * x - s * y, s * x + c * y) for x, y in base])


def _common_value(values: np.ndarray) -> tuple[float, bool]:
    """Minimum of the finite values and whether they all agree; NaN when none is finite."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return math.nan, True
    lo = float(v.min())
    return lo, bool(np.allclose(v, lo))


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def _set_time_limits(ax: Axes, t: np.ndarray, coverage_time_s: float = math.nan) -> None:
    """The time axis over the samples; a little beyond the last one when full coverage came there (a run that
    stops at full coverage), so that its marker does not hide under the axes' edge."""
    ok = t[np.isfinite(t)]
    if ok.size:
        lo, hi = float(ok.min()), float(ok.max())
        span = hi - lo if hi > lo else 1.0
        if math.isfinite(coverage_time_s) and coverage_time_s >= hi - 0.01 * span:
            hi = max(hi, coverage_time_s) + 0.02 * span
        ax.set_xlim(lo, hi if hi > lo else lo + 1.0)


def _mark_entries(ax: Axes, r: _Run, obstacle: bool) -> int:
    """Red crosses at (time, closest distance) of one kind of avoidance-region entry; returns #labels."""
    sel = r.entries_is_obstacle == obstacle
    if not sel.any():
        return 0
    ax.plot(
        r.entries_time[sel],
        r.entries_distance[sel],
        "x",
        color="red",
        ms=8,
        mew=2.0,
        zorder=5,
        label=f"avoidance-region entry ({int(sel.sum())})",
    )
    return 1


def _mark_coverage_time(ax: Axes, r: _Run, label: bool) -> None:
    """The time of full coverage as a dashed vertical line above the curves (white halo, so that it shows where
    it crosses them) with its time written at the top; when full coverage was not reached, a legend entry saying
    so (``label``)."""
    if math.isfinite(r.coverage_time_s):
        t = r.coverage_time_s
        ax.axvline(
            t,
            color=_COVERAGE_TIME_COLOUR,
            ls=(0, (5, 3)),
            lw=1.8,
            zorder=5,
            path_effects=[patheffects.withStroke(linewidth=4.0, foreground="white")],
            label=f"full coverage at t = {t:.4g} s" if label else None,
        )
        start, end = _finite_min(r.t), _finite_max(r.t)
        if not label or not (start <= t <= end):  # written once per figure, in the labelled panel
            return
        right = t > start + 0.75 * (end - start)  # the text on the side with room
        ax.annotate(
            f"full coverage\nt = {t:.4g} s",
            (t, 0.98),
            xycoords=("data", "axes fraction"),
            xytext=(-6 if right else 6, 0),
            textcoords="offset points",
            ha="right" if right else "left",
            va="top",
            fontsize="small",
            zorder=6,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85},
            annotation_clip=True,
        )
    elif label:
        end = _finite_max(r.t)
        ax.plot([], [], ls="none", label=f"full coverage not reached within {end:.4g} s")


def _weighted_circle(centre: tuple[float, float], radius: float, P: np.ndarray, **kwargs: object) -> Ellipse:
    """The set {x : ‖x − centre‖_P = radius}, an ellipse with semi-axes radius/√λ along P's eigenvectors."""
    eigenvalues, vectors = np.linalg.eigh(P)
    semi = radius / np.sqrt(eigenvalues)
    angle = math.degrees(math.atan2(vectors[1, 0], vectors[0, 0]))
    return Ellipse(centre, 2 * semi[0], 2 * semi[1], angle=angle, **kwargs)


def _draw_obstacles(ax: Axes, r: _Run, labels: bool, on_dark: bool = False) -> None:
    """Obstacles as filled dots with their P-weighted avoidance (solid) and detection (dashed) regions."""
    if r.n_obstacles == 0:
        return
    halo = [patheffects.withStroke(linewidth=3.0, foreground="white")] if on_dark else None
    for k, (x, y) in enumerate(r.obstacles):
        first = labels and k == 0
        regions = (
            (r.obstacle_avoidance_radius[k], _AVOID_COLOUR, 1.5, "-", "obstacle avoidance r"),
            (r.obstacle_detection_radius[k], _DETECT_COLOUR, 1.2, "--", "obstacle detection R"),
        )
        for radius, colour, width, style, name in regions:
            if not (math.isfinite(radius) and radius > 0):
                continue
            ax.add_patch(
                _weighted_circle(
                    (x, y),
                    radius,
                    r.obstacle_weight_matrix[k],
                    fill=False,
                    ec=colour,
                    lw=width,
                    ls=style,
                    zorder=3,
                    path_effects=halo,
                    label=f"{name} = {_fmt(radius)} m" if first else None,
                )
            )
    ax.plot(
        r.obstacles[:, 0],
        r.obstacles[:, 1],
        "o",
        color=_OBSTACLE_COLOUR,
        mec="white" if on_dark else None,
        ms=4.5,
        zorder=4,
        ls="",
        label="obstacle" if labels else None,
    )
    if r.n_obstacles <= 10:
        for k, (x, y) in enumerate(r.obstacles):
            ax.annotate(
                f"O{k + 1}",
                (x, y),
                xytext=(6, 6),
                textcoords="offset points",
                fontsize="small",
                color=_OBSTACLE_COLOUR,
                zorder=5,
                path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")],
            )


def _draw_domain(ax: Axes, r: _Run, on_dark: bool = False) -> None:
    lo, hi = r.domain_min, r.domain_max
    halo = [patheffects.withStroke(linewidth=3.0, foreground="white")] if on_dark else None
    ax.add_patch(
        Rectangle(
            tuple(lo),
            hi[0] - lo[0],
            hi[1] - lo[1],
            fill=False,
            ec="k",
            lw=1.5,
            zorder=3,
            path_effects=halo,
            label="domain",
        )
    )


def _set_square_limits(ax: Axes, *points: np.ndarray, pad_frac: float = 0.03) -> None:
    """Axis limits around the finite (x, y) rows of ``points``, equal aspect."""
    pts = np.vstack([np.asarray(p, dtype=float).reshape(-1, 2) for p in points])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = pad_frac * max(float(np.max(hi - lo)), 1e-9)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")


def _positions_at(r: _Run, robot: int, times: np.ndarray) -> np.ndarray:
    """Robot position interpolated at ``times`` (NaN samples skipped)."""
    xy = r.poses[:, robot, :2]
    ok = np.all(np.isfinite(xy), axis=1) & np.isfinite(r.t)
    if not ok.any():
        return np.full((times.size, 2), np.nan)
    return np.column_stack([np.interp(times, r.t[ok], xy[ok, d]) for d in range(2)])


def _finite_max(a: np.ndarray) -> float:
    v = a[np.isfinite(a)]
    return float(v.max()) if v.size else 0.0


def _finite_min(a: np.ndarray) -> float:
    v = a[np.isfinite(a)]
    return float(v.min()) if v.size else math.nan


# ------------------------------------------------------------------------------ coinciding and chattering curves

# Two robots' samples agree when equal to this relative tolerance, or within this share of the curves' range (far
# below a pixel), or both NaN. Their curves are drawn as one when they agree at this share of the samples at least
# (robots sharing one map differ only while an update is on its way); the samples where one differs are drawn
# apart, in its colour, over the group's curve. Groups are drawn thick, before the single robots' curves, which
# get thinner robot by robot, so that curves that meet show inside one another.
_IDENTICAL_RTOL = 1e-6
_IDENTICAL_RANGE_SHARE = 1e-4
_IDENTICAL_SHARE = 0.9


def _agree(a: np.ndarray, b: np.ndarray, span: float) -> np.ndarray:
    """Per sample: whether ``a`` and ``b`` agree."""
    agree: np.ndarray = np.isclose(a, b, rtol=_IDENTICAL_RTOL, atol=_IDENTICAL_RANGE_SHARE * span, equal_nan=True)
    return agree


def _scale(series: np.ndarray) -> float:
    """The range of the finite values (a tiny positive number when they are all equal)."""
    v = series[np.isfinite(series)]
    return max(float(v.max() - v.min()) if v.size else 0.0, 1e-300)


def _identical_groups(series: np.ndarray) -> list[list[int]]:
    """The robots (columns of ``series``, S × N) grouped by coinciding curves, each group in robot order and the
    groups in the order of their first robot."""
    n = int(series.shape[1])
    scale = _scale(series)
    groups: list[list[int]] = []
    for i in range(n):
        for g in groups:
            if np.mean(_agree(series[:, i], series[:, g[0]], scale)) >= _IDENTICAL_SHARE:
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


_NUMBERED = re.compile(r"(.*?)\s*(\d+)")


def _group_label(names: Sequence[str], group: Sequence[int], share: float = 1.0) -> str:
    """A robot's name, or for several ``robots 1–3, 5 (identical)`` when their names are numbered alike (else
    the names listed); ``(identical at 99.4 % of samples)`` when they agree at that ``share`` only."""
    if len(group) == 1:
        return names[group[0]]
    note = "(identical)" if share >= 1.0 else f"(identical at {_percent_below(share)} % of samples)"
    matches = [_NUMBERED.fullmatch(names[i]) for i in group]
    prefixes = {m.group(1) for m in matches if m is not None}
    if all(m is not None for m in matches) and len(prefixes) == 1:
        prefix = prefixes.pop() or "robot"
        numbers = sorted(int(m.group(2)) for m in matches if m is not None)
        runs: list[list[int]] = []
        for k in numbers:
            if runs and k == runs[-1][-1] + 1:
                runs[-1].append(k)
            else:
                runs.append([k])
        spans = ", ".join(f"{s[0]}–{s[-1]}" if len(s) > 2 else ", ".join(map(str, s)) for s in runs)
        return f"{prefix}s {spans} {note}"
    listed = [names[i] for i in group]
    if len(listed) > 6:
        listed = listed[:5] + [f"… ({len(group)} robots)"]
    return ", ".join(listed) + " " + note


def _percent_below(share: float) -> str:
    """``share`` in percent with one decimal, rounded down (so that 99.96 % does not read 100.0 %)."""
    return f"{math.floor(1000.0 * share) / 10.0:.1f}"


# A series chatters where, within one window, its step-to-step change flips sign at more than this share of the
# samples (a smooth curve flips at a few; one alternating every step at all of them).
_CHATTER_FLIP_SHARE = 0.5


def _window(n_samples: int) -> int:
    """Samples in the rolling window of chattering series: an odd number, about 1/200 of the run, at least 5."""
    return max(5, n_samples // 200) | 1


def _chatters(y: np.ndarray, window: int) -> bool:
    step = np.sign(np.diff(y))
    flips = (step[1:] * step[:-1]) < 0  # NaN compares False
    if flips.size < window:
        return False
    share = np.convolve(flips.astype(float), np.ones(window) / window, mode="valid")
    return bool(share.max() > _CHATTER_FLIP_SHARE)


def _rolling(y: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum, mean and maximum over the centred window of each sample (NaN samples skipped; NaN where the
    sample itself is NaN). The mean weighs the window's two end samples by one half, so that a series alternating
    every step has a flat mean (an odd window would hold one more sample of one phase)."""
    half = window // 2
    padded = np.pad(np.asarray(y, dtype=float), half, constant_values=np.nan)
    windows = np.lib.stride_tricks.sliding_window_view(padded, window)
    weights = np.ones(window)
    weights[[0, -1]] = 0.5
    finite = np.isfinite(windows)
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows give NaN, as they should
        lo, hi = np.nanmin(windows, axis=1), np.nanmax(windows, axis=1)
        mean = (np.where(finite, windows, 0.0) @ weights) / (finite @ weights)
    missing = ~np.isfinite(y)
    for a in (lo, mean, hi):
        a[missing] = np.nan
    return lo, mean, hi


def _series(
    ax: Axes,
    t: np.ndarray,
    y: np.ndarray,
    raw: bool,
    window: int,
    colour: Colour | str,
    label: str | None,
    lw: float = 1.4,
    ls: Any = "-",
    overlay: Colour | str | None = None,
) -> tuple[Line2D, Line2D | None, bool]:
    """One curve: as recorded (``raw``, or when it does not chatter), else its rolling mean with the window's
    min–max shaded. ``overlay``: a dashed second line in that colour over it (a pair of robots). Returns the line,
    the overlay and whether the envelope was drawn."""
    enveloped = not raw and _chatters(y, window)
    if enveloped:
        lo, y, hi = _rolling(y, window)
        ax.fill_between(t, lo, hi, color=colour, alpha=0.25, lw=0, zorder=1.5)
    (line,) = ax.plot(t, y, color=colour, lw=lw, ls=ls, label=label)
    dash = None
    if overlay is not None:
        (dash,) = ax.plot(t, y, color=overlay, lw=lw, ls=(0, (6, 6)))
    return line, dash, enveloped


def _envelope_key(ax: Axes, t: np.ndarray, window: int) -> None:
    """Legend entry explaining the shading of chattering series."""
    dt = np.diff(t[np.isfinite(t)])
    span = f"{window * float(np.median(dt)):.2g} s" if dt.size else f"{window} samples"
    ax.fill_between([], [], [], fc="0.5", alpha=0.35, ec="none", label=f"chattering: mean, min–max over {span}")


# ----------------------------------------------------------------------------------------------- figures


def _trajectories_legend_columns(r: _Run) -> int:
    n_legend = r.n_robots + 4 + (3 if r.n_obstacles else 0) + (1 if r.n_entries else 0)
    return 1 if n_legend <= 16 else 2


def _trajectories_size(r: _Run) -> tuple[float, float]:
    return 7.2 + 2.0 * _trajectories_legend_columns(r), 7.0


def _draw_trajectories(r: _Run, ax: Axes, colours: Sequence[Colour], title: str | None, owned: bool) -> None:
    """Fig. 2: paths with start/end markers, domain, obstacles and avoidance-region entries."""
    legend_cols = _trajectories_legend_columns(r)
    _draw_domain(ax, r)
    _draw_obstacles(ax, r, labels=True)
    for i in range(r.n_robots):
        rng = _finite_range(r.poses[:, i])
        ax.plot(r.poses[:, i, 0], r.poses[:, i, 1], "-", color=colours[i], lw=1.3, label=r.robot_names[i])
        if rng is None:
            continue
        a, b = rng
        ax.plot(*r.poses[a, i, :2], "o", ms=7, mfc=colours[i], mec="k", mew=0.8, zorder=6)
        theta = r.poses[b, i, 2] if math.isfinite(r.poses[b, i, 2]) else 0.0
        ax.plot(
            *r.poses[b, i, :2],
            marker=_heading_marker(theta),
            ms=14,
            mfc=colours[i],
            mec="k",
            mew=0.8,
            zorder=6,
        )
    handles = ax.get_legend_handles_labels()[0]
    handles += [
        Line2D([], [], ls="", marker="o", ms=7, mfc="w", mec="k", label="start"),
        Line2D([], [], ls="", marker=_heading_marker(0.0), ms=14, mfc="w", mec="k", label="end (heading)"),
    ]
    if r.n_entries:
        pos = np.full((r.n_entries, 2), np.nan)
        for e in range(r.n_entries):
            if 0 <= r.entries_robot[e] < r.n_robots:
                pos[e] = _positions_at(r, int(r.entries_robot[e]), r.entries_time[e : e + 1])[0]
        (h,) = ax.plot(
            pos[:, 0],
            pos[:, 1],
            "x",
            color="red",
            ms=9,
            mew=2.0,
            zorder=7,
            label=f"avoidance-region entry ({r.n_entries})",
        )
        handles.append(h)
    reach = np.nan_to_num(np.maximum(r.obstacle_avoidance_radius, r.obstacle_detection_radius), posinf=0.0)
    _set_square_limits(
        ax,
        r.poses[:, :, :2].reshape(-1, 2),
        r.obstacles - reach[:, None],
        r.obstacles + reach[:, None],
        r.domain_min[None],
        r.domain_max[None],
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    _title(ax, "robot trajectories (cf. Fig. 2)", title)
    if owned:
        ax.set_anchor("E")  # the equal-aspect axes sit next to the figure legend
    _figure_legend(
        ax,
        handles,
        "right",
        owned,
        ncol=legend_cols,
        fontsize="small" if legend_cols == 1 else "x-small",
    )


def _distance_panels(r: _Run) -> tuple[str, ...]:
    """The distance panels the run has data for."""
    has_pairs = r.n_robots >= 2 and r.robot_pairs.shape[0] > 0
    nearest_only = r.n_robots >= 2 and not has_pairs and r.nearest_robot_distance is not None
    return (("robots",) if has_pairs or nearest_only else ()) + (("obstacles",) if r.n_obstacles > 0 else ())


def _draw_distances(
    r: _Run,
    axes: Sequence[Axes],
    panels: Sequence[str],
    colours: Sequence[Colour],
    title: str | None,
    raw: bool,
) -> None:
    """Figs. 3–4: robot-pair distances and robot–obstacle P-distances with the relevant radii."""
    available = _distance_panels(r)
    if not panels:
        _no_distances(axes[0], r, "no robot pairs (N = {n}) and no obstacles (K = 0):\nno distances to plot", title)
        return
    lettered = len(panels) > 1
    for k, (ax, panel) in enumerate(zip(axes, panels)):
        letter = f"({'ab'[k]}) " if lettered else ""
        if panel not in available:
            what = f"no robot pairs (N = {r.n_robots})" if panel == "robots" else "no obstacles (K = 0)"
            _no_distances(ax, r, what + ": no distances to plot", title)
        elif panel == "robots":
            _robot_distance_panel(ax, r, colours, title, raw, letter)
        else:
            _obstacle_distance_panel(ax, r, colours, title, raw, letter)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:  # also axes the caller gave, which need not share x
        _set_time_limits(ax, r.t)


def _no_distances(ax: Axes, r: _Run, text: str, title: str | None) -> None:
    ax.text(
        0.5,
        0.5,
        text.format(n=r.n_robots),
        ha="center",
        va="center",
        transform=ax.transAxes,
        fontsize="large",
    )
    _set_time_limits(ax, r.t)
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance [m]")
    _title(ax, "distances (cf. Figs. 3–4)", title)


def _robot_distance_panel(
    ax: Axes, r: _Run, colours: Sequence[Colour], title: str | None, raw: bool, letter: str
) -> None:
    has_pairs = r.n_robots >= 2 and r.robot_pairs.shape[0] > 0
    # Without pair distances (simulation.record_pair_distances = false) the robot panel shows each robot's
    # distance to its nearest other robot instead, whose minimum over robots is the same envelope.
    nearest_only = not has_pairs and r.nearest_robot_distance is not None
    p = r.robot_pairs.shape[0]
    overlay: dict[Line2D, Line2D] = {}
    distances = r.robot_distances
    enveloped = False
    if nearest_only and r.nearest_robot_distance is not None:
        distances = r.nearest_robot_distance
        curves = distances.shape[1]
        labels = [f"{name} to nearest" for name in r.robot_names]
        palette = [colours[i] for i in range(curves)] if curves <= _MAX_LABELLED_LINES else ["0.55"] * curves
        enveloped = _distance_curves(ax, r.t, distances, labels, palette, ["-"] * curves, "minimum over robots", raw)[1]
    elif p > _MAX_LABELLED_LINES:
        _distance_curves(ax, r.t, r.robot_distances, [], ["0.55"] * p, [], "minimum over pairs", raw)
    else:  # pair (i, j): solid in robot i's colour, dashed overlay in robot j's colour
        window = _window(r.t.size)
        for c, (i, j) in enumerate(r.robot_pairs):
            label = f"{r.robot_names[i]}–{r.robot_names[j]}"
            solid, dash, env = _series(
                ax, r.t, r.robot_distances[:, c], raw, window, colours[i], label, lw=1.8, overlay=colours[j]
            )
            enveloped |= env
            if dash is not None:
                overlay[solid] = dash
    top = _finite_max(distances)
    shown = [
        _radius_line(ax, r.avoidance_radius, "avoidance", "$r$", _AVOID_COLOUR, "-", "robots", top),
        _radius_line(ax, r.detection_radius, "detection", "$R$", _DETECT_COLOUR, "--", "robots", top),
        _radius_line(ax, r.communication_radius, "communication", r"$\hat{R}$", _COMM_COLOUR, "-.", "robots", top),
    ]
    ymax = max([top] + [v for v in shown if v is not None])
    ax.set_ylim(0.0, 1.06 * ymax if ymax > 0 else 1.0)
    ax.set_ylabel(r"distance $\|x_i - x_j\|$ [m]")
    what = "each robot's distance to its nearest robot" if nearest_only else "distances between robot pairs"
    _title(ax, f"{letter}{what} (cf. Fig. 3)", title)
    ax.grid(True, alpha=0.3)
    _mark_entries(ax, r, obstacle=False)
    if enveloped:
        _envelope_key(ax, r.t, _window(r.t.size))
    handles, labels = ax.get_legend_handles_labels()
    keyed: list[Any] = [(h, overlay[h]) if h in overlay else h for h in handles]
    _legend_outside(ax, len(keyed), handles=keyed, labels=labels, handlelength=4.0)


def _obstacle_distance_panel(
    ax: Axes, r: _Run, colours: Sequence[Colour], title: str | None, raw: bool, letter: str
) -> None:
    n, k = r.n_robots, r.n_obstacles
    d = r.obstacle_distances.reshape(r.t.size, n * k)
    labels = [f"{r.robot_names[i]}–O{o + 1}" for i in range(n) for o in range(k)]
    styles_cycle = ["-", "--", ":", "-."]
    line_colours = [colours[i] for i in range(n) for _ in range(k)]
    styles = [styles_cycle[o % 4] for _ in range(n) for o in range(k)]
    n_lab, enveloped = _distance_curves(
        ax, r.t, d, labels, line_colours, styles, "minimum over robot–obstacle pairs", raw
    )
    if n * k > _MAX_LABELLED_LINES:  # colour key for the thin curves
        for i in range(min(n, 20)):
            ax.plot([], [], color=colours[i], lw=1.3, label=f"{r.robot_names[i]} (all obstacles)")
        n_lab += min(n, 20)
    top = _finite_max(d)
    shown = [
        _radius_line(ax, r.obstacle_avoidance_radius, "avoidance", "$r$", _AVOID_COLOUR, "-", "obstacles", top),
        _radius_line(ax, r.obstacle_detection_radius, "detection", "$R$", _DETECT_COLOUR, "--", "obstacles", top),
    ]
    ymax = max([top] + [v for v in shown if v is not None])
    ax.set_ylim(0.0, 1.06 * ymax if ymax > 0 else 1.0)
    ax.set_ylabel(r"P-distance $\|x_i - x_k\|_P$ [m]")
    _title(ax, f"{letter}robot–obstacle distances (cf. Fig. 4)", title)
    ax.grid(True, alpha=0.3)
    n_lab += _mark_entries(ax, r, obstacle=True)
    if enveloped:
        _envelope_key(ax, r.t, _window(r.t.size))
        n_lab += 1
    _legend_outside(ax, n_lab + 2)


def _per_robot_curves(ax: Axes, r: _Run, series: np.ndarray, colours: Sequence[Colour], raw: bool) -> tuple[int, bool]:
    """One curve per group of robots whose curves coincide, named by the group, and the samples where a member
    differs from the group's curve in that member's colour. Returns the number of legend entries and whether a
    chattering curve was drawn as its mean and min–max."""
    groups = sorted(_identical_groups(series), key=len, reverse=True)  # stable: robot order within a size
    window = _window(r.t.size)
    scale = _scale(series)
    enveloped = False
    entries = 0
    differing: list[tuple[int, np.ndarray]] = []
    # Each curve drawn thinner than the ones before it, so that where curves meet every one shows (nested).
    singles = sum(len(g) == 1 for g in groups)
    widths = iter(np.linspace(2.4, 1.1, singles) if singles > 1 else [1.4])
    for g in groups:
        first = series[:, g[0]]
        agree = [_agree(series[:, j], first, scale) for j in g[1:]]
        share = float(np.mean(np.all(agree, axis=0))) if agree else 1.0
        label = _group_label(r.robot_names, g, share)
        lw = float(next(widths)) if len(g) == 1 else 3.0
        enveloped |= _series(ax, r.t, first, raw, window, colours[g[0]], label, lw=lw)[2]
        entries += 1
        for j, same in zip(g[1:], agree):
            apart = ~same
            if apart.any():
                differing.append((j, apart))
    for j, apart in differing:  # over every group's curve
        shown = apart.copy()  # with the neighbouring samples, so that each stretch joins the group's curve
        shown[1:] |= apart[:-1]
        shown[:-1] |= apart[1:]
        label = f"{r.robot_names[j]} where it differs"
        y = np.where(shown, series[:, j], np.nan)
        enveloped |= _series(ax, r.t, y, raw, window, colours[j], label, lw=1.2)[2]
        entries += 1
    return entries, enveloped


def _draw_coverage_error(
    r: _Run, axes: Sequence[Axes], panels: Sequence[str], colours: Sequence[Colour], title: str | None
) -> None:
    """Fig. 5: normalised coverage error e_i(t)/e_i(0) of each robot's own map; union covered fraction."""
    for k, (ax, panel) in enumerate(zip(axes, panels)):
        heading = title if k == 0 else None
        if panel == "error":
            curves, _ = _per_robot_curves(ax, r, r.coverage_error, colours, raw=True)
            _mark_coverage_time(ax, r, label=True)
            top = _finite_max(r.coverage_error)
            ax.set_ylim(0.0, max(1.05, 1.05 * top))
            ax.set_ylabel(r"normalised coverage error $e_i(t)/e_i(0)$")
            _title(ax, r"coverage error of each robot's own map $Q_i$ (cf. Fig. 5)", heading)
            ax.grid(True, alpha=0.3)
            _legend_outside(ax, curves + 1)
        else:
            ax.plot(r.t, 100.0 * r.covered_fraction, color=_COVER_COLOUR, lw=1.6, label="union of all robots")
            _mark_coverage_time(ax, r, label=panels[0] == "covered")
            ax.set_ylim(0.0, 102.0)
            ax.set_ylabel(r"covered ($Q \geq C^*$) [%]")
            final = _finite_max(r.covered_fraction[-1:]) * 100.0
            text = f"share of grid points with union coverage $Q \\geq C^* = {_fmt(r.c_star)}$ (final {final:.1f} %)"
            _title(ax, text, heading)
            ax.grid(True, alpha=0.3)
            _legend_outside(ax, 2)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:  # also axes the caller gave, which need not share x
        _set_time_limits(ax, r.t, r.coverage_time_s)


def _radius_line(
    ax: Axes, values: np.ndarray, name: str, symbol: str, colour: str, ls: str, what: str, y_top: float
) -> float | None:
    """Horizontal line at min(values); returns its value when it lies within 2·y_top (else off-scale)."""
    v, same = _common_value(values)
    if not math.isfinite(v):
        return None
    lw = 2.0 if colour == _AVOID_COLOUR else 1.4
    label = f"{name} {symbol} = {_fmt(v)} m" + ("" if same else f" (min over {what})")
    if y_top > 0 and v > 2.0 * y_top:
        ax.plot([], [], color=colour, ls=ls, lw=lw, label=label + " (off scale)")
        return None
    ax.axhline(v, color=colour, ls=ls, lw=lw, label=label, zorder=3)
    return v


def _distance_curves(
    ax: Axes,
    t: np.ndarray,
    d: np.ndarray,
    labels: list[str],
    colours: Sequence[Colour | str],
    styles: list[str],
    envelope: str,
    raw: bool,
) -> tuple[int, bool]:
    """Distance curves: labelled when few, else thin with a labelled minimum envelope. Returns the number of
    legend entries and whether a chattering curve was drawn as its mean and min–max."""
    m = int(d.shape[1])
    if m <= _MAX_LABELLED_LINES:
        window = _window(t.size)
        enveloped = False
        for c in range(m):
            enveloped |= _series(ax, t, d[:, c], raw, window, colours[c], labels[c], lw=1.3, ls=styles[c])[2]
        return m, enveloped
    for c in range(m):
        ax.plot(t, d[:, c], color=colours[c], ls="-", lw=0.6, alpha=0.55)
    dmin = np.fmin.reduce(d, axis=1)  # ignores NaN unless a whole row is NaN
    ax.plot(t, dmin, color="k", lw=1.6, label=f"{envelope} ({m} curves, thin)")
    return 1, False


def _coverage_cmap() -> Colormap:
    # Red → yellow below C* (under-covered), yellow → green above it.
    return matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.6")


def _coverage_map_legend_columns(r: _Run) -> int:
    return 4 if r.n_robots <= 7 else 5


def _coverage_map_size(r: _Run) -> tuple[float, float]:
    legend_rows = math.ceil((r.n_robots + 5) / _coverage_map_legend_columns(r))
    return 8.2 if r.n_robots <= 7 else 9.0, 6.4 + 0.22 * legend_rows


def _draw_coverage_map(r: _Run, ax: Axes, colours: Sequence[Colour], title: str | None, owned: bool) -> None:
    """Fig. 6: final union coverage Q over the domain with the C* contour, final robot poses and obstacles."""
    legend_cols = _coverage_map_legend_columns(r)
    fig = ax.figure
    q = r.union_map
    nx, ny = q.shape
    h, (x0, y0) = r.grid_spacing, r.grid_origin
    extent = (x0 - h / 2, x0 + (nx - 0.5) * h, y0 - h / 2, y0 + (ny - 0.5) * h)
    c_star = r.c_star
    qmax = _finite_max(q)
    level = c_star if math.isfinite(c_star) and c_star > 0 else (qmax if qmax > 0 else 1.0)
    vmax = max(level, qmax) if math.isfinite(qmax) else level
    # union_map[i, j] is at origin + (i, j)·h with i along x: transpose so rows are y, origin lower.
    im = ax.imshow(
        q.T,
        origin="lower",
        extent=extent,
        cmap=_coverage_cmap(),
        norm=TwoSlopeNorm(vmin=0.0, vcenter=level, vmax=max(vmax, level * 1.001)),
        interpolation="nearest",
        aspect="equal",
    )
    cbar = fig.colorbar(im, ax=ax, shrink=0.9, pad=0.02)
    cbar.set_label("coverage Q")
    upper = matplotlib.ticker.MaxNLocator(4).tick_values(level, max(vmax, level * 1.001))
    cbar.set_ticks([0.0, 0.5 * level, level] + [t for t in upper if level * 1.2 < t <= vmax])
    cbar.ax.axhline(level, color="k", lw=1.2)
    qmin = _finite_min(q)
    handles: list[Artist] = []
    if nx >= 2 and ny >= 2 and math.isfinite(qmin) and qmin < level < qmax:
        xs = x0 + h * np.arange(nx)
        ys = y0 + h * np.arange(ny)
        ax.contour(xs, ys, q.T, levels=[level], colors="k", linewidths=1.0)
        handles.append(Line2D([], [], color="k", lw=1.0, label=f"$Q = C^* = {_fmt(level)}$"))
    _draw_domain(ax, r, on_dark=True)
    _draw_obstacles(ax, r, labels=True, on_dark=True)
    for i in range(r.n_robots):
        rng = _finite_range(r.poses[:, i])
        if rng is None:
            continue
        b = rng[1]
        theta = r.poses[b, i, 2] if math.isfinite(r.poses[b, i, 2]) else 0.0
        ax.plot(
            *r.poses[b, i, :2],
            ls="",
            marker=_heading_marker(theta),
            ms=14,
            mfc=colours[i],
            mec="k",
            mew=1.0,
            zorder=6,
        )
        handles.append(
            Line2D(
                [],
                [],
                ls="",
                marker=_heading_marker(0.0),
                ms=12,
                mfc=colours[i],
                mec="k",
                label=f"{r.robot_names[i]} (final)",
            )
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _set_square_limits(
        ax,
        r.poses[-1, :, :2],
        r.obstacles,
        r.domain_min[None],
        r.domain_max[None],
        np.array([[extent[0], extent[2]], [extent[1], extent[3]]]),
        pad_frac=0.02,
    )
    covered = _finite_max(r.covered_fraction[-1:]) * 100.0
    when = (
        f"full coverage at t = {r.coverage_time_s:.4g} s"
        if math.isfinite(r.coverage_time_s)
        else f"{covered:.1f} % covered at t = {r.t[-1]:.4g} s"
    )
    _title(ax, f"final coverage and robot poses (cf. Fig. 6); {when}", title)
    h2, _ = ax.get_legend_handles_labels()
    handles = h2 + handles
    n = len(handles)
    _figure_legend(ax, handles, "bottom", owned, ncol=min(n, legend_cols), fontsize="small" if n <= 12 else "x-small")


def _draw_goal(r: _Run, ax: Axes, colours: Sequence[Colour], title: str | None, raw: bool) -> None:
    """Fig. 7: goal function ρ_i of each robot vs time (log y when positive and spanning > 3 decades)."""
    curves, enveloped = _per_robot_curves(ax, r, r.goal, colours, raw)
    _mark_coverage_time(ax, r, label=True)
    if enveloped:
        _envelope_key(ax, r.t, _window(r.t.size))
    g = r.goal[np.isfinite(r.goal)]
    if g.size and g.min() > 0 and g.max() / g.min() > 1e3:
        ax.set_yscale("log")
        scale = " (log scale)"
    else:
        scale = ""
    ax.set_ylabel(r"goal function $\rho_i$ [–]" + scale)
    ax.set_xlabel("time [s]")
    _set_time_limits(ax, r.t, r.coverage_time_s)
    _title(ax, r"robot goal functions $\rho_i = -\ln C_1(w_i)$ (cf. Fig. 7)", title)
    ax.grid(True, alpha=0.3, which="major")
    ax.grid(True, alpha=0.1, which="minor")
    _legend_outside(ax, curves + 1 + int(enveloped))


# ----------------------------------------------------------------------------------------------- sweeps

TableLike: TypeAlias = "Iterable[Mapping[str, Any]] | Any"


def coverage_times(
    table: TableLike,
    ax: Axes | None = None,
    *,
    cap_s: float | None = None,
    title: str | None = None,
) -> Figure:
    """The coverage time of every trial of a sweep: one row per trial, labelled by its parameters
    (``heading_error="half_turn"``), a box over its runs (quartiles, whiskers to the extremes) and a dot per
    run; a run that did not reach full coverage is a red × at the time cap, and a trial none of whose runs did
    says so. The paper's time (a ``paper_*time*`` column) is a diamond.

    :param table: the sweep's table as a list of dicts or a pandas DataFrame: one row per run (columns ``trial``,
        ``coverage_time_s``, ``reached`` and one per swept parameter, named by its dotted key, as
        ``copulacov.sweep()`` returns), or one row per trial as ``table.csv`` holds (``time_s`` or
        ``time_median_s``, ``time_q1_s`` … and ``cap_s``).
    :param ax: the Axes to draw into (its figure is returned); by default a new figure sized to the trials.
    :param cap_s: the time cap of the runs, for rows that do not carry it (``cap_s``, ``t_max_s`` or
        ``simulated_s``); by default the longest time in the table.
    :param title: the axes title; by default ``coverage time per trial``.
    :returns: the figure drawn into.
    :raises ValueError: for a table without the columns named above, or with a time that is not a number.
    """
    trials = _sweep_trials(_table_rows(table), cap_s)
    n = len(trials)
    longest = max(len(t.label) for t in trials)
    size = (min(6.0 + 0.075 * longest, 16.0), max(3.2, 1.6 + 0.38 * n))
    fig, (axes,), owned = _target(ax, ("coverage_times",), "coverage_times", size)
    _draw_coverage_times(axes, trials, title, owned)
    return fig


@dataclass
class _SweepTrial:
    trial: Any
    label: str
    times_s: list[float]  # reached runs at their coverage time, the others at the cap
    reached: list[bool]
    cap_s: float
    paper_s: float | None
    # For a table of one row per trial with quartiles: (min, q1, median, q3, max); else computed from the runs.
    stats: tuple[float, float, float, float, float] | None = None
    runs: int = 0
    covered_runs: int = 0


_RUN_COLUMNS = ("trial", "coverage_time_s")


def _table_rows(table: TableLike) -> list[dict[str, Any]]:
    to_dict = getattr(table, "to_dict", None)
    if callable(to_dict) and hasattr(table, "columns"):  # a pandas DataFrame
        rows = to_dict("records")
    else:
        try:
            rows = [dict(row) for row in table]
        except (TypeError, ValueError):
            raise ValueError(
                f"coverage_times: table is a {type(table).__name__}, not a list of dicts or a DataFrame"
            ) from None
    if not rows:
        raise ValueError("coverage_times: the table has no rows")
    return [{str(k): v for k, v in row.items()} for row in rows]


def _number(value: Any) -> float | None:
    """The value as a float; None for a missing one (None, NaN, empty text)."""
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"coverage_times: {value!r} is not a number of seconds") from None
    return x if math.isfinite(x) else None


def _flag(value: Any) -> bool | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    if isinstance(value, str):
        return value.strip().lower() in ("true", "yes", "1")
    return bool(value)


def _is_parameter(column: str) -> bool:
    """A swept parameter's column: named by its dotted scenario key (``controller.heading_error``)."""
    return "." in column or "[" in column


def _parameter_label(row: Mapping[str, Any], columns: Sequence[str]) -> str:
    """``key=value`` for each swept parameter of the row, keys by their last part unless two share it."""
    last = [c.rsplit(".", 1)[-1] for c in columns]
    parts = []
    for column, short in zip(columns, last):
        value = row.get(column)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        key = short if last.count(short) == 1 else column
        shown = json.dumps(value) if isinstance(value, str) else _fmt(value) if isinstance(value, float) else value
        parts.append(f"{key}={shown}")
    return ", ".join(parts)


def _row_label(row: Mapping[str, Any], columns: Sequence[str]) -> str:
    label = _parameter_label(row, columns)
    if label:
        return label
    given = row.get("label")
    if isinstance(given, str) and given.strip():
        return given.strip()
    return f"trial {row.get('trial')}"


def _row_cap(row: Mapping[str, Any]) -> float | None:
    for column in ("cap_s", "t_max_s", "simulated_s"):
        cap = _number(row.get(column))
        if cap is not None:
            return cap
    return None


def _sweep_trials(rows: list[dict[str, Any]], cap_s: float | None) -> list[_SweepTrial]:
    columns = list(dict.fromkeys(c for row in rows for c in row))
    parameters = [c for c in columns if _is_parameter(c)]
    paper = next((c for c in columns if c.startswith("paper_") and "time" in c), None)
    per_run = "coverage_time_s" in columns
    time_column = next((c for c in ("time_s", "time_median_s") if c in columns), None)
    if "trial" not in columns or not (per_run or time_column):
        raise ValueError(
            "coverage_times: the table needs a 'trial' column and 'coverage_time_s' (one row per run) or "
            f"'time_s' / 'time_median_s' (one row per trial); it has {', '.join(columns)}"
        )
    by_id: dict[Any, _SweepTrial] = {}
    for row in rows:
        key = row.get("trial")
        trial = by_id.get(key)
        if trial is None:
            paper_s = _number(row.get(paper)) if paper else None
            trial = by_id[key] = _SweepTrial(key, _row_label(row, parameters), [], [], math.nan, paper_s)
        cap = _row_cap(row)
        if per_run:
            t = _number(row.get("coverage_time_s"))
            reached = _flag(row.get("reached"))
            reached = t is not None if reached is None else reached and t is not None
            trial.times_s.append(t if reached and t is not None else math.nan)
            trial.reached.append(reached)
            trial.runs += 1
            trial.covered_runs += int(reached)
        elif "time_median_s" in columns and _number(row.get("time_median_s")) is not None:
            stats = [
                _number(row.get(c)) for c in ("time_min_s", "time_q1_s", "time_median_s", "time_q3_s", "time_max_s")
            ]
            median = stats[2]
            assert median is not None
            filled = [median if v is None else v for v in stats]
            trial.stats = (filled[0], filled[1], filled[2], filled[3], filled[4])
            trial.runs = int(_number(row.get("runs")) or 1)
            trial.covered_runs = int(_number(row.get("covered_runs")) or 0)
        else:
            t = _number(row.get(time_column or "time_s"))
            reached = _flag(row.get("reached"))
            reached = bool(reached) if reached is not None else cap is None or (t is not None and t < cap)
            trial.times_s.append(t if reached and t is not None else math.nan)
            trial.reached.append(reached)
            trial.runs += 1
            trial.covered_runs += int(reached)
        if cap is not None:
            trial.cap_s = cap if math.isnan(trial.cap_s) else max(trial.cap_s, cap)
    result = list(by_id.values())
    # The cap of runs that do not say: the given one, else the longest time any row holds.
    known = [tr.cap_s for tr in result if not math.isnan(tr.cap_s)]
    longest = [x for tr in result for x in tr.times_s if not math.isnan(x)]
    longest += [s for tr in result if tr.stats for s in tr.stats]
    fallback = cap_s if cap_s is not None else max(known + longest, default=1.0)
    for tr in result:
        if cap_s is not None:
            tr.cap_s = cap_s
        elif math.isnan(tr.cap_s):
            tr.cap_s = fallback
        tr.times_s = [tr.cap_s if not ok or math.isnan(x) else x for x, ok in zip(tr.times_s, tr.reached)]
    return result


# The legend of coverage_times in this order, by each entry's first word.
_KEY_ORDER = ("run", "not", "paper", "time")


def _draw_coverage_times(ax: Axes, trials: Sequence[_SweepTrial], title: str | None, owned: bool) -> None:
    n = len(trials)
    positions = list(range(n, 0, -1))  # the first trial on top
    cap = max(t.cap_s for t in trials)
    stats = []
    for t in trials:
        if t.stats is not None:
            lo, q1, med, q3, hi = t.stats
        else:
            lo, q1, med, q3, hi = (float(v) for v in np.percentile(t.times_s, [0, 25, 50, 75, 100]))
        stats.append({"whislo": lo, "q1": q1, "med": med, "q3": q3, "whishi": hi, "fliers": []})
    # A box over a trial's runs, unless none reached full coverage (its crosses at the cap say it all).
    boxed = [k for k, t in enumerate(trials) if t.runs > 1 and (t.covered_runs > 0 or t.stats is not None)]
    stats = [stats[k] for k in boxed]
    if boxed:
        box: dict[str, Any] = {
            "positions": [positions[k] for k in boxed],
            "widths": 0.6,
            "medianprops": {"color": "tab:blue", "lw": 2.0},
            "boxprops": {"color": "0.45"},
            "whiskerprops": {"color": "0.45"},
            "capprops": {"color": "0.45"},
            "manage_ticks": False,
        }
        try:
            ax.bxp(stats, orientation="horizontal", **box)  # matplotlib >= 3.10
        except TypeError:
            ax.bxp(stats, vert=False, **box)
    rng = np.random.default_rng(0)  # fixed jitter: the same table draws the same figure
    first_reached = first_capped = first_paper = True
    many = max(len(t.times_s) for t in trials) > 20  # smaller, lighter dots, so that the box shows through
    for y, t in zip(positions, trials):
        jitter = 0.18 if len(t.times_s) > 1 else 0.0
        for x, reached in zip(t.times_s, t.reached):
            jy = y + (rng.uniform(-jitter, jitter) if jitter else 0.0)
            if reached:
                label = "run" if first_reached else None
                ax.plot(
                    x,
                    jy,
                    "o",
                    ms=3 if many else 4,
                    color="tab:blue",
                    alpha=0.45 if many else 0.75,
                    zorder=4,
                    label=label,
                )
                first_reached = False
            else:
                label = f"not reached within {t.cap_s:g} s (at the cap)" if first_capped else None
                ax.plot(x, jy, "x", ms=7, mew=1.8, color="tab:red", zorder=4, label=label)
                first_capped = False
        if t.paper_s is not None:
            label = "paper" if first_paper else None
            ax.plot(t.paper_s, y, "D", ms=7, mfc="none", mec="k", mew=1.4, zorder=5, label=label)
            first_paper = False
        if t.runs > 1 or t.covered_runs == 0:
            note = f"{t.covered_runs}/{t.runs} covered" if t.runs > 1 else "not covered"
            ax.annotate(
                note,
                (1.0, y),
                xycoords=("axes fraction", "data"),
                xytext=(4, 0),
                textcoords="offset points",
                va="center",
                fontsize="small",
                color="tab:red" if t.covered_runs < t.runs else "0.3",
            )
    ax.axvline(cap, color="tab:red", lw=1.0, ls="--", zorder=2, label=f"time cap {cap:g} s")
    if not any(any(t.reached) for t in trials) and all(t.stats is None for t in trials):
        ax.text(
            0.5 * cap,
            0.5 * (n + 1),
            f"no run reached full coverage\nwithin the cap of {cap:g} s",
            ha="center",
            va="center",
            fontsize="large",
            color="tab:red",
            bbox={"boxstyle": "round", "fc": "white", "ec": "tab:red"},
            zorder=6,
        )
    ax.set_yticks(positions, [t.label for t in trials], fontsize="small" if n > 20 else "medium")
    ax.set_ylim(0.4, n + 0.6)
    ax.set_xlim(0.0, 1.04 * max([cap] + [t.paper_s for t in trials if t.paper_s is not None]))
    ax.set_xlabel("coverage time [s] (runs that do not reach full coverage at the cap)")
    ax.set_title(title if title else "coverage time per trial")
    ax.grid(axis="x", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda k: _KEY_ORDER.index(labels[k].split(" ", 1)[0]))
    handles, labels = [handles[k] for k in order], [labels[k] for k in order]
    fig = ax.figure
    if owned and isinstance(fig, Figure):
        try:  # below the axes, laid out by constrained layout (matplotlib >= 3.7)
            fig.legend(handles, labels, loc="outside lower center", ncol=len(handles), fontsize="small", frameon=False)
            return
        except ValueError:
            pass
    ax.legend(handles, labels, loc="best", fontsize="small")
