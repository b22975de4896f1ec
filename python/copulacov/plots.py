"""Figures of one simulation run, drawn from the arrays of ``run.npz`` (docs/run_format.md).

The figures follow Valicka et al. (2014): trajectories (Fig. 2), robot–robot and robot–obstacle distances
(Figs. 3–4), coverage error (Fig. 5), final coverage map (Fig. 6) and goal functions (Fig. 7).
Only :class:`matplotlib.figure.Figure` is used (no pyplot, no global state); PNGs are written by Agg.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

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

__all__ = ["FIGURE_FILES", "REQUIRED_KEYS", "plot_file", "plot_run"]

#: File names written by :func:`plot_run`, in the order of the returned paths (copulacov.run_record).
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


def plot_run(
    run: Mapping[str, np.ndarray], out_dir: str | os.PathLike[str], title: str | None = None
) -> list[pathlib.Path]:
    """Write the five figures of one run into ``out_dir`` and return their paths (order of FIGURE_FILES).

    ``run`` holds the fields of the run record (docs/run_format.md), e.g. ``copulacov.run_record.read(path)``;
    at least REQUIRED_KEYS. ``title`` (e.g. the scenario name) is prefixed to every figure title. Raises
    ValueError naming a field that is missing, unknown or of a dtype or shape that does not match the schema
    (copulacov.run_record.RunRecordError), and one whose values the figures cannot draw.
    """
    return _draw(_parse(run), pathlib.Path(out_dir), title)


def plot_file(
    path: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None, title: str | None = None
) -> list[pathlib.Path]:
    """Draws the figures of the ``run.npz`` at ``path`` (or in the folder ``path``) again, into the folder
    ``out_dir`` (default: beside it; made if need be), titled ``title`` or by the scenario the ``summary.json``
    beside it names.

    The file is read through the run record's schema (copulacov.run_record.read): one that is not a run's
    record, or whose arrays the figures cannot draw, raises ScenarioError naming the file and the field.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "run.npz"
    arrays = rr.read(path, required=REQUIRED_KEYS, needed_by="the figures")
    try:
        run = _parse(arrays)
    except ValueError as e:  # values the figures cannot draw, or the avoidance-region entries given in part
        raise ScenarioError(f"{path}: {e}") from None
    if title is None:
        title = _scenario_name(path.parent / "summary.json")
    out = pathlib.Path(out_dir) if out_dir is not None else path.parent
    out.mkdir(parents=True, exist_ok=True)
    return _draw(run, out, title)


def _scenario_name(summary: pathlib.Path) -> str | None:
    """The scenario a run's summary.json names, or None (the title is a convenience: a damaged one is skipped)."""
    try:
        name = json.loads(summary.read_text(encoding="utf-8")).get("scenario")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) and name else None


def _draw(r: _Run, out: pathlib.Path, title: str | None) -> list[pathlib.Path]:
    colours = _robot_colours(r.n_robots)
    drawers = (_fig_trajectories, _fig_distances, _fig_coverage_error, _fig_coverage_map, _fig_goal)
    paths: list[pathlib.Path] = []
    for name, draw in zip(FIGURE_FILES, drawers):
        fig = draw(r, colours, title)
        path = out / name
        FigureCanvasAgg(fig)
        fig.savefig(path, dpi=_DPI, bbox_inches="tight", pad_inches=0.1)
        fig.clear()
        paths.append(path)
    return paths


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


def _new_figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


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


def _figure_legend(fig: Figure, ax: Axes, handles: Sequence[Artist], side: str, **kwargs: object) -> None:
    """Figure legend right of / below the axes, laid out by constrained layout (matplotlib >= 3.7)."""
    if len(handles) > _MAX_LEGEND_ENTRIES:
        return
    try:
        fig.legend(
            handles=handles,
            loc="outside right upper" if side == "right" else "outside lower center",
            **kwargs,
        )
    except ValueError:  # no "outside" locations before matplotlib 3.7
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


def _set_time_limits(ax: Axes, t: np.ndarray) -> None:
    ok = t[np.isfinite(t)]
    if ok.size:
        lo, hi = float(ok.min()), float(ok.max())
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
    if math.isfinite(r.coverage_time_s):
        ax.axvline(
            r.coverage_time_s,
            color="k",
            ls=":",
            lw=1.2,
            label=f"full coverage, t = {r.coverage_time_s:.4g} s" if label else None,
        )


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


# ----------------------------------------------------------------------------------------------- figures


def _fig_trajectories(r: _Run, colours: Sequence[Colour], title: str | None) -> Figure:
    """Fig. 2: paths with start/end markers, domain, obstacles and avoidance-region entries."""
    n_legend = r.n_robots + 4 + (3 if r.n_obstacles else 0) + (1 if r.n_entries else 0)
    legend_cols = 1 if n_legend <= 16 else 2
    fig = _new_figure(7.2 + 2.0 * legend_cols, 7.0)
    ax = fig.add_subplot()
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
    ax.set_anchor("E")  # the equal-aspect axes sit next to the figure legend
    _figure_legend(fig, ax, handles, "right", ncol=legend_cols, fontsize="small" if legend_cols == 1 else "x-small")
    return fig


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


def _finite_max(a: np.ndarray) -> float:
    v = a[np.isfinite(a)]
    return float(v.max()) if v.size else 0.0


def _finite_min(a: np.ndarray) -> float:
    v = a[np.isfinite(a)]
    return float(v.min()) if v.size else math.nan


def _distance_curves(
    ax: Axes,
    t: np.ndarray,
    d: np.ndarray,
    labels: list[str],
    colours: Sequence[Colour | str],
    styles: list[str],
    envelope: str,
) -> int:
    """Distance curves: labelled when few, else thin with a labelled minimum envelope. Returns #labels."""
    m = int(d.shape[1])
    if m <= _MAX_LABELLED_LINES:
        for c in range(m):
            ax.plot(t, d[:, c], color=colours[c], ls=styles[c], lw=1.3, label=labels[c])
        return m
    for c in range(m):
        ax.plot(t, d[:, c], color=colours[c], ls="-", lw=0.6, alpha=0.55)
    dmin = np.fmin.reduce(d, axis=1)  # ignores NaN unless a whole row is NaN
    ax.plot(t, dmin, color="k", lw=1.6, label=f"{envelope} ({m} curves, thin)")
    return 1


def _fig_distances(r: _Run, colours: Sequence[Colour], title: str | None) -> Figure:
    """Figs. 3–4: robot-pair distances and robot–obstacle P-distances with the relevant radii."""
    has_pairs = r.n_robots >= 2 and r.robot_pairs.shape[0] > 0
    # Without pair distances (simulation.record_pair_distances = false) the robot panel shows each robot's
    # distance to its nearest other robot instead, whose minimum over robots is the same envelope.
    nearest_only = r.n_robots >= 2 and not has_pairs and r.nearest_robot_distance is not None
    has_robot_panel = has_pairs or nearest_only
    has_obst = r.n_obstacles > 0
    n_panels = int(has_robot_panel) + int(has_obst)
    fig = _new_figure(10.0, 4.2 * max(n_panels, 1) + 0.3)
    if n_panels == 0:
        ax = fig.add_subplot()
        ax.text(
            0.5,
            0.5,
            f"no robot pairs (N = {r.n_robots}) and no obstacles (K = 0):\nno distances to plot",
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
        return fig
    axes = fig.subplots(n_panels, 1, sharex=True, squeeze=False)[:, 0]
    panel = 0
    if has_robot_panel:
        ax = axes[panel]
        panel += 1
        p = r.robot_pairs.shape[0]
        overlay: dict[Line2D, Line2D] = {}
        distances = r.robot_distances
        if nearest_only and r.nearest_robot_distance is not None:
            distances = r.nearest_robot_distance
            curves = distances.shape[1]
            labels = [f"{name} to nearest" for name in r.robot_names]
            palette = [colours[i] for i in range(curves)] if curves <= _MAX_LABELLED_LINES else ["0.55"] * curves
            _distance_curves(ax, r.t, distances, labels, palette, ["-"] * curves, "minimum over robots")
        elif p > _MAX_LABELLED_LINES:
            _distance_curves(ax, r.t, r.robot_distances, [], ["0.55"] * p, [], "minimum over pairs")
        else:  # pair (i, j): solid in robot i's colour, dashed overlay in robot j's colour
            for c, (i, j) in enumerate(r.robot_pairs):
                d = r.robot_distances[:, c]
                (solid,) = ax.plot(r.t, d, color=colours[i], lw=1.8, label=f"{r.robot_names[i]}–{r.robot_names[j]}")
                (dash,) = ax.plot(r.t, d, color=colours[j], lw=1.8, ls=(0, (6, 6)))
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
        _title(ax, f"(a) {what} (cf. Fig. 3)", title)
        ax.grid(True, alpha=0.3)
        _mark_entries(ax, r, obstacle=False)
        handles, labels = ax.get_legend_handles_labels()
        handles = [(h, overlay[h]) if h in overlay else h for h in handles]
        _legend_outside(ax, len(handles), handles=handles, labels=labels, handlelength=4.0)
    if has_obst:
        ax = axes[panel]
        n, k = r.n_robots, r.n_obstacles
        d = r.obstacle_distances.reshape(r.t.size, n * k)
        labels = [f"{r.robot_names[i]}–O{o + 1}" for i in range(n) for o in range(k)]
        styles_cycle = ["-", "--", ":", "-."]
        line_colours = [colours[i] for i in range(n) for _ in range(k)]
        styles = [styles_cycle[o % 4] for _ in range(n) for o in range(k)]
        n_lab = _distance_curves(ax, r.t, d, labels, line_colours, styles, "minimum over robot–obstacle pairs")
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
        _title(ax, ("(b) " if has_robot_panel else "") + "robot–obstacle distances (cf. Fig. 4)", title)
        ax.grid(True, alpha=0.3)
        n_lab += _mark_entries(ax, r, obstacle=True)
        _legend_outside(ax, n_lab + 2)
    axes[-1].set_xlabel("time [s]")
    _set_time_limits(axes[-1], r.t)
    return fig


def _fig_coverage_error(r: _Run, colours: Sequence[Colour], title: str | None) -> Figure:
    """Fig. 5: normalised coverage error e_i(t)/e_i(0) of each robot's own map; union covered fraction."""
    fig = _new_figure(10.0, 7.0)
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": (3, 2)})
    for i in range(r.n_robots):
        ax.plot(r.t, r.coverage_error[:, i], color=colours[i], lw=1.4, label=r.robot_names[i])
    _mark_coverage_time(ax, r, label=True)
    top = _finite_max(r.coverage_error)
    ax.set_ylim(0.0, max(1.05, 1.05 * top))
    ax.set_ylabel(r"normalised coverage error $e_i(t)/e_i(0)$")
    _title(ax, r"coverage error of each robot's own map $Q_i$ (cf. Fig. 5)", title)
    ax.grid(True, alpha=0.3)
    _legend_outside(ax, r.n_robots + int(math.isfinite(r.coverage_time_s)))

    ax2.plot(r.t, 100.0 * r.covered_fraction, color=_COVER_COLOUR, lw=1.6, label="union of all robots")
    _mark_coverage_time(ax2, r, label=False)
    ax2.set_ylim(0.0, 102.0)
    ax2.set_ylabel(r"covered ($Q \geq C^*$) [%]")
    ax2.set_xlabel("time [s]")
    final = _finite_max(r.covered_fraction[-1:]) * 100.0
    ax2.set_title(f"share of grid points with union coverage $Q \\geq C^* = {_fmt(r.c_star)}$ (final {final:.1f} %)")
    ax2.grid(True, alpha=0.3)
    _legend_outside(ax2, 1)
    _set_time_limits(ax2, r.t)
    return fig


def _coverage_cmap() -> Colormap:
    # Red → yellow below C* (under-covered), yellow → green above it.
    return matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.6")


def _fig_coverage_map(r: _Run, colours: Sequence[Colour], title: str | None) -> Figure:
    """Fig. 6: final union coverage Q over the domain with the C* contour, final robot poses and obstacles."""
    legend_cols = 4 if r.n_robots <= 7 else 5
    legend_rows = math.ceil((r.n_robots + 5) / legend_cols)
    fig = _new_figure(8.2 if r.n_robots <= 7 else 9.0, 6.4 + 0.22 * legend_rows)
    ax = fig.add_subplot()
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
    _figure_legend(fig, ax, handles, "bottom", ncol=min(n, legend_cols), fontsize="small" if n <= 12 else "x-small")
    return fig


def _fig_goal(r: _Run, colours: Sequence[Colour], title: str | None) -> Figure:
    """Fig. 7: goal function ρ_i of each robot vs time (log y when positive and spanning > 3 decades)."""
    fig = _new_figure(10.0, 5.0)
    ax = fig.add_subplot()
    for i in range(r.n_robots):
        ax.plot(r.t, r.goal[:, i], color=colours[i], lw=1.4, label=r.robot_names[i])
    _mark_coverage_time(ax, r, label=True)
    g = r.goal[np.isfinite(r.goal)]
    if g.size and g.min() > 0 and g.max() / g.min() > 1e3:
        ax.set_yscale("log")
        scale = " (log scale)"
    else:
        scale = ""
    ax.set_ylabel(r"goal function $\rho_i$ [–]" + scale)
    ax.set_xlabel("time [s]")
    _set_time_limits(ax, r.t)
    _title(ax, r"robot goal functions $\rho_i = -\ln C_1(w_i)$ (cf. Fig. 7)", title)
    ax.grid(True, alpha=0.3, which="major")
    ax.grid(True, alpha=0.1, which="minor")
    _legend_outside(ax, r.n_robots + int(math.isfinite(r.coverage_time_s)))
    return fig
