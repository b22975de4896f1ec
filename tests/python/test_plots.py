"""Tests of copulacov.plots (loaded from its file, so the compiled extension is not needed)."""

from __future__ import annotations

import importlib.util
import io
import pathlib
import sys
import warnings
from types import ModuleType
from xml.etree import ElementTree

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.collections import Collection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

_PLOTS_PY = pathlib.Path(__file__).resolve().parents[2] / "python" / "copulacov" / "plots.py"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_EXPECTED_NAMES = ["trajectories", "distances", "coverage_error", "coverage_map", "goal"]
_EXPECTED = [f"{name}.png" for name in _EXPECTED_NAMES]


def _load_plots() -> ModuleType:
    spec = importlib.util.spec_from_file_location("copulacov_plots_under_test", _PLOTS_PY)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look the module up while the class is created
    spec.loader.exec_module(module)
    return module


plots = _load_plots()


def make_run(n: int = 3, k: int = 2, s: int = 201, nx: int = 21, entries: int = 1) -> dict[str, np.ndarray]:
    """Synthetic run: n robots on circles in a 10×10 domain, k obstacles, an nx×nx map, `entries` entries."""
    dt = 0.5
    t = np.arange(s) * dt
    centre = np.array([5.0, 5.0])
    poses = np.zeros((s, n, 3))
    for i in range(n):
        radius = 1.5 + 3.0 * i / max(n - 1, 1)
        omega = 0.05 * (1 + 0.3 * i)
        phase = 2 * np.pi * i / n
        ang = phase + omega * t
        poses[:, i, 0] = centre[0] + radius * np.cos(ang)
        poses[:, i, 1] = centre[1] + radius * np.sin(ang)
        poses[:, i, 2] = np.mod(ang + np.pi / 2, 2 * np.pi)
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=int).reshape(-1, 2)
    xy = poses[:, :, :2]
    robot_distances = np.zeros((s, len(pairs)))
    for c, (i, j) in enumerate(pairs):
        robot_distances[:, c] = np.linalg.norm(xy[:, i] - xy[:, j], axis=1)
    obstacles = np.array([[3.0, 5.0], [7.0, 2.0]] + [[1.0 + 0.4 * m, 9.0] for m in range(max(k - 2, 0))])[:k]
    obstacles = obstacles.reshape(k, 2)
    pmat = np.diag([1.0, 0.5])
    diff = xy[:, :, None, :] - obstacles[None, None, :, :]
    obstacle_distances = np.sqrt(np.einsum("snka,ab,snkb->snk", diff, pmat, diff))

    h = 10.0 / (nx - 1)
    gx = np.arange(nx) * h
    gxx, gyy = np.meshgrid(gx, gx, indexing="ij")
    union_map = np.zeros((nx, nx))
    for i in range(n):
        for kk in range(0, s, 4):
            d2 = (gxx - xy[kk, i, 0]) ** 2 + (gyy - xy[kk, i, 1]) ** 2
            union_map += 4 * dt * np.maximum(0.0, 1.0 - d2) ** 2
    covered = np.linspace(0.0, float(np.mean(union_map >= 1.0)), s)
    err = np.exp(-t[:, None] / (30.0 + 10 * np.arange(n)[None, :]))
    goal = 1e-4 + 5.0 * np.exp(-t[:, None] / 10.0) * (1 + 0.2 * np.arange(n))[None, :]
    if s > 5:  # NaN must be tolerated
        err[3, 0] = np.nan
        poses[4, 0, :] = np.nan
        goal[5, -1] = np.nan
    e_robot = np.zeros(entries, dtype=int)
    return {
        "t": t,
        "poses": poses,
        "controls": np.zeros((s, n, 2)),
        "values": np.full((s, n, 4), np.nan),
        "goal": goal,
        "nearest_uncovered": np.zeros((s, n, 2)),
        "coverage_error": err,
        "covered_fraction": covered,
        "robot_pairs": pairs,
        "robot_distances": robot_distances,
        "obstacle_distances": obstacle_distances,
        "connected": np.ones(s, dtype=bool),
        "maps": np.repeat(union_map[None], n, axis=0),
        "union_map": union_map,
        "grid_origin": np.array([0.0, 0.0]),
        "grid_spacing": np.array(h),
        "c_star": np.array(1.0),
        "domain_min": np.array([0.0, 0.0]),
        "domain_max": np.array([10.0, 10.0]),
        "obstacles": obstacles,
        "obstacle_avoidance_radius": np.full(k, 0.1),
        "obstacle_detection_radius": np.full(k, 0.6),
        "avoidance_radius": np.full(n, 0.1),
        "detection_radius": np.full(n, 0.6),
        "communication_radius": np.full(n, 8.0),
        "sensing_radius": np.full(n, 1.0),
        "robot_names": np.array([f"robot {i + 1}" for i in range(n)]),
        "coverage_time_s": np.array(60.0 if n > 1 else np.nan),
        "entries_time": np.full(entries, 12.3),
        "entries_robot": e_robot,
        "entries_other": np.ones(entries, dtype=int),
        "entries_is_obstacle": (np.arange(entries) % 2 == 1) & (k > 0),
        "entries_distance": np.full(entries, 0.08),
    }


def _check_outputs(paths: list[pathlib.Path], out_dir: pathlib.Path) -> None:
    assert [p.name for p in paths] == _EXPECTED
    for p in paths:
        assert pathlib.Path(p).parent == out_dir
        data = pathlib.Path(p).read_bytes()
        assert data[:8] == _PNG_SIGNATURE, p
        assert len(data) > 10_000, (p, len(data))


@pytest.mark.parametrize(
    ("n", "k", "s", "entries"),
    [(3, 2, 201, 1), (1, 0, 201, 0), (20, 20, 2, 3), (2, 1, 2, 0)],
    ids=["paper-like", "single-robot-no-obstacles", "many-robots-two-samples", "minimal"],
)
def test_plot_run_writes_five_pngs(tmp_path: pathlib.Path, n: int, k: int, s: int, entries: int) -> None:
    run = make_run(n=n, k=k, s=s, entries=entries)
    paths = plots.plot_run(run, tmp_path, title=f"test N={n}")
    _check_outputs(paths, tmp_path)


def test_large_team_figures_keep_their_layout(tmp_path: pathlib.Path) -> None:
    # 100 robots: a legend entry per robot would squeeze the axes to nothing (matplotlib warns); none is drawn.
    run = make_run(n=100, k=2, s=21, entries=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        paths = plots.plot_run(run, tmp_path, title="test N=100")
    _check_outputs(paths, tmp_path)


def test_runs_without_pair_distances_plot_the_nearest_robot_distances(tmp_path: pathlib.Path) -> None:
    # simulation.record_pair_distances = false: P = 0, with each robot's nearest-robot distance instead; and an
    # older run with neither still plots (its distances figure has the obstacle panel only).
    for n in (3, 60):
        run = make_run(n=n, k=2, s=41, entries=0)
        xy = run["poses"][:, :, :2]
        d = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
        d[:, np.arange(n), np.arange(n)] = np.inf
        run["nearest_robot_distance"] = d.min(axis=2)
        run["robot_pairs"] = np.zeros((0, 2), dtype=int)
        run["robot_distances"] = np.zeros((41, 0))
        for name in (f"nearest{n}", f"old{n}"):
            (tmp_path / name).mkdir()
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)
            _check_outputs(plots.plot_run(run, tmp_path / f"nearest{n}"), tmp_path / f"nearest{n}")
        del run["nearest_robot_distance"]
        _check_outputs(plots.plot_run(run, tmp_path / f"old{n}"), tmp_path / f"old{n}")
    run["nearest_robot_distance"] = np.zeros((41, 5))
    with pytest.raises(ValueError, match="nearest_robot_distance"):
        plots.plot_run(run, tmp_path / "bad")


def test_plot_run_accepts_npz_roundtrip(tmp_path: pathlib.Path) -> None:
    np.savez_compressed(tmp_path / "run.npz", **make_run())
    with np.load(tmp_path / "run.npz") as f:
        run = dict(f)
    out = tmp_path / "figs"
    out.mkdir()
    _check_outputs(plots.plot_run(run, str(out)), out)


def test_missing_key_is_named(tmp_path: pathlib.Path) -> None:
    run = make_run()
    del run["union_map"]
    with pytest.raises(ValueError, match="union_map"):
        plots.plot_run(run, tmp_path)
    assert not list(tmp_path.iterdir())


def test_bad_shape_is_named(tmp_path: pathlib.Path) -> None:
    run = make_run()
    run["goal"] = run["goal"][:, :2]
    with pytest.raises(ValueError, match="goal"):
        plots.plot_run(run, tmp_path)


# ------------------------------------------------------------------------------------ figures as objects


def _legend_texts(fig: Figure) -> list[str]:
    """Every legend entry of the figure (its axes' legends and the figure's own)."""
    legends = [ax.get_legend() for ax in fig.axes] + list(fig.legends)
    return [t.get_text() for leg in legends if leg is not None for t in leg.get_texts()]


def _bands(ax: Axes) -> list[Collection]:
    """The shaded min–max bands of the axes (not the legend key that explains them)."""
    return [c for c in ax.collections if not c.get_label().startswith("chattering")]


def _curves(ax: Axes) -> list[Line2D]:
    """The data lines of a time-series axes (more than two samples: not the axis-spanning markers)."""
    return [line for line in ax.get_lines() if np.size(line.get_xdata()) > 2]


@pytest.mark.parametrize(
    ("name", "n_axes"),
    [("trajectories", 1), ("distances", 2), ("coverage_error", 2), ("coverage_map", 2), ("goal", 1)],
)
def test_each_figure_function_returns_a_figure_of_its_panels(name: str, n_axes: int) -> None:
    run = make_run(n=3, k=2)
    fig = getattr(plots, name)(run)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == n_axes  # coverage_map: the map and its colour bar
    assert name in plots.__all__
    texts = _legend_texts(fig)
    if name != "distances":  # the robots' names key their colours (distances names pairs: robot 1–robot 2)
        assert {"robot 1", "robot 2", "robot 3"} <= {t.replace(" (final)", "") for t in texts}, texts
    fig.savefig(io.BytesIO(), format="png")  # a new figure has a canvas of its own: it saves (and shows) as is


def test_a_new_figure_shows_as_png_in_ipython_without_pyplot() -> None:
    formatters = pytest.importorskip("IPython.core.formatters")
    png = formatters.PNGFormatter()  # what Jupyter's display asks a result for, with no backend registered
    data = png(plots.goal(make_run(n=2, k=1)))
    assert data is not None and data.startswith(b"\x89PNG")
    assert png(Figure()) is None  # a bare matplotlib Figure has no such display: the reason for the check


def test_goal_draws_one_curve_per_robot_and_its_title_names_the_scenario() -> None:
    run = make_run(n=3, k=2)
    fig = plots.goal(run, title="my scenario")
    (ax,) = fig.axes
    assert len(_curves(ax)) == 3
    assert ax.get_title().startswith("my scenario — ")
    assert not plots.goal(run).axes[0].get_title().startswith("my scenario")


def test_ax_draws_into_the_given_axes_and_returns_their_figure() -> None:
    run = make_run(n=3, k=2)
    fig = Figure()
    left, right = fig.subplots(1, 2)
    assert plots.goal(run, ax=left) is fig
    assert plots.trajectories(run, ax=right) is fig
    assert len(_curves(left)) == 3 and len(right.get_lines()) > 3
    assert len(fig.axes) == 2 and not fig.legends  # legends stay with the axes they name
    # Two panels: one Axes each, or the panels chosen.
    fig2 = Figure()
    top, bottom = fig2.subplots(2, 1)
    assert plots.distances(run, ax=[top, bottom]) is fig2
    assert "pairs" in top.get_title() and "obstacle" in bottom.get_title()
    with pytest.raises(ValueError, match=r"2 panel\(s\).*not 1"):
        plots.coverage_error(run, ax=Figure().add_subplot())
    only = Figure().add_subplot()
    plots.coverage_error(run, ax=only, panels=["covered"])
    assert "share of grid points" in only.get_title()
    with pytest.raises(ValueError, match="'speed'"):
        plots.distances(run, panels=["speed"])
    # An Axes of a subfigure: the figure that holds it.
    root = Figure()
    sub = root.subfigures(1, 2)[1]
    assert plots.coverage_map(run, ax=sub.add_subplot()) is root


def test_figures_draw_in_threads_at_once() -> None:
    run = make_run(n=3, k=2)
    from concurrent.futures import ThreadPoolExecutor

    names = list(plots.FIGURE_NAMES) * 2
    with ThreadPoolExecutor(max_workers=4) as pool:
        figures = list(pool.map(lambda name: getattr(plots, name)(run), names))
    for fig in figures:
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        assert buf.getvalue()[:8] == _PNG_SIGNATURE


def test_coinciding_robot_curves_are_drawn_once_and_named() -> None:
    run = make_run(n=4, k=1, s=201)
    err = run["coverage_error"]
    err[:, 1] = err[:, 0]
    err[:, 2] = err[:, 0]  # robots 1–3 share a map; robot 4 does not
    fig = plots.coverage_error(run, panels=["error"])
    texts = _legend_texts(fig)
    assert "robots 1–3 (identical)" in texts and "robot 4" in texts
    assert not {"robot 1", "robot 2", "robot 3"} & set(texts)
    assert len(_curves(fig.axes[0])) == 2
    # Robot 2 differs at 5 of the 201 samples: one curve still, and robot 2's differing samples drawn apart.
    err[100:105, 1] += 0.05
    fig = plots.coverage_error(run, panels=["error"])
    texts = _legend_texts(fig)
    assert "robots 1–3 (identical at 97.5 % of samples)" in texts, texts
    (apart,) = [line for line in fig.axes[0].get_lines() if line.get_label() == "robot 2 where it differs"]
    y = np.asarray(apart.get_ydata(), dtype=float)
    shown = np.flatnonzero(np.isfinite(y))
    assert shown.min() == 99 and shown.max() == 105  # the differing samples and one on each side
    np.testing.assert_array_equal(y[100:105], err[100:105, 1])


def test_names_without_numbers_are_listed() -> None:
    run = make_run(n=2, k=1)
    run["robot_names"] = np.array(["alpha", "beta"])
    run["goal"][:, 1] = run["goal"][:, 0]
    assert "alpha, beta (identical)" in _legend_texts(plots.goal(run))


def test_the_coverage_time_is_a_line_above_the_curves_with_its_time() -> None:
    run = make_run(n=3, k=1)  # full coverage at 60 s of 100 s
    for fig in (plots.goal(run), plots.coverage_error(run)):
        ax = fig.axes[0]
        (marker,) = [line for line in ax.get_lines() if list(line.get_xdata()) == [60.0, 60.0]]
        assert marker.get_zorder() > max(line.get_zorder() for line in _curves(ax))
        assert marker.get_linewidth() >= 1.5 and marker.get_path_effects()  # the halo keeps it visible
        assert "full coverage at t = 60 s" in _legend_texts(fig)
        assert any(t.get_text() == "full coverage\nt = 60 s" for t in ax.texts)
    run["coverage_time_s"] = np.array(np.nan)
    assert "full coverage not reached within 100 s" in _legend_texts(plots.goal(run))


def test_a_run_that_stops_at_full_coverage_shows_the_marker_inside_the_axes() -> None:
    run = make_run(n=3, k=1)
    run["coverage_time_s"] = np.array(float(run["t"][-1]))
    ax = plots.goal(run).axes[0]
    assert ax.get_xlim()[1] > run["t"][-1]


def _chattering_run() -> dict[str, np.ndarray]:
    run = make_run(n=2, k=1, s=401)
    k = np.arange(401)
    run["goal"][:, 0] = 1.0 + 0.3 * (-1.0) ** k  # alternates every step between 0.7 and 1.3
    run["goal"][:, 1] = np.linspace(2.0, 1.0, 401)  # smooth
    return run


def test_chattering_series_are_a_mean_with_a_min_max_band_unless_raw() -> None:
    run = _chattering_run()
    ax = plots.goal(run).axes[0]
    chattering, smooth = _curves(ax)
    mean = np.asarray(chattering.get_ydata(), dtype=float)
    assert np.nanmax(mean[10:-10]) - np.nanmin(mean[10:-10]) < 0.05  # the band's middle, not a filled band
    np.testing.assert_allclose(mean[10:-10], 1.0, atol=0.02)
    np.testing.assert_array_equal(smooth.get_ydata(), run["goal"][:, 1])  # a smooth series is drawn as it is
    (band,) = _bands(ax)
    lows = band.get_paths()[0].vertices[:, 1]
    assert lows.min() == pytest.approx(0.7) and lows.max() == pytest.approx(1.3)  # reaches the extremes
    assert any(t.startswith("chattering: mean, min–max over") for t in _legend_texts(ax.figure))
    raw = plots.goal(run, raw=True).axes[0]
    np.testing.assert_array_equal(_curves(raw)[0].get_ydata(), run["goal"][:, 0])
    assert not _bands(raw)


def test_chattering_distances_keep_their_minimum_in_the_band() -> None:
    run = make_run(n=2, k=1, s=401)
    k = np.arange(401)
    run["robot_distances"][:, 0] = 2.0 + 0.5 * (-1.0) ** k
    run["robot_distances"][200, 0] = 0.05  # one close approach
    ax = plots.distances(run, panels=["robots"]).axes[0]
    (band,) = _bands(ax)
    assert band.get_paths()[0].vertices[:, 1].min() == pytest.approx(0.05)
    raw = plots.distances(run, panels=["robots"], raw=True).axes[0]
    assert not _bands(raw)


# ------------------------------------------------------------------------------------ files and formats


def test_plot_run_writes_every_format_and_vector_files_are_valid(tmp_path: pathlib.Path) -> None:
    paths = plots.plot_run(make_run(), tmp_path, formats=("png", "pdf", "svg"))
    names = [f"{n}.{f}" for n in _EXPECTED_NAMES for f in ("png", "pdf", "svg")]
    assert [p.name for p in paths] == names
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)  # no partial files left
    for p in paths:
        data = p.read_bytes()
        if p.suffix == ".pdf":
            assert data.startswith(b"%PDF-") and b"%%EOF" in data[-64:]
        elif p.suffix == ".svg":
            root = ElementTree.fromstring(data)
            assert root.tag == "{http://www.w3.org/2000/svg}svg"
        else:
            assert data[:8] == _PNG_SIGNATURE
    assert set(names) <= set(plots.FIGURE_FILES)  # the names Result.save clears when it does not write them


def test_vector_files_are_the_same_bytes_for_the_same_run(tmp_path: pathlib.Path) -> None:
    run = make_run(n=2, k=1, s=41, entries=0)
    first = plots.plot_run(run, tmp_path / "a", formats=["pdf"])
    second = plots.plot_run(run, tmp_path / "b", formats=["pdf"])
    assert [p.read_bytes() for p in first] == [p.read_bytes() for p in second]


@pytest.mark.parametrize("formats", [("jpg",), ("png", "gif"), ()])
def test_an_unknown_format_is_refused_before_anything_is_written(
    tmp_path: pathlib.Path, formats: tuple[str, ...]
) -> None:
    with pytest.raises(ValueError, match="jpg|gif|no figure format") as e:
        plots.plot_run(make_run(), tmp_path, formats=formats)
    assert "png, pdf, svg" in str(e.value)
    assert not list(tmp_path.iterdir())


def test_figures_of_a_run_npz_path_are_titled_by_its_summary(tmp_path: pathlib.Path) -> None:
    np.savez_compressed(tmp_path / "run.npz", **make_run())
    (tmp_path / "summary.json").write_text('{"scenario": "saved scenario"}')
    for where in (tmp_path, tmp_path / "run.npz", str(tmp_path / "run.npz")):
        fig = plots.goal(where)
        assert fig.axes[0].get_title().startswith("saved scenario — ")
    assert not plots.goal(tmp_path, title="").axes[0].get_title().startswith("saved")


def test_figures_of_a_result_are_titled_by_its_scenario(small_scenario_path: pathlib.Path, tmp_path) -> None:
    import copulacov

    result = copulacov.simulate(copulacov.load_scenario(small_scenario_path), t_max=2.0)
    for name in plots.FIGURE_NAMES:
        fig = getattr(plots, name)(result)
        assert isinstance(fig, Figure)
        assert any(ax.get_title().startswith("small — ") for ax in fig.axes), name
    written = result.save(tmp_path, plots=True, formats=("svg",))
    assert sorted(p.name for p in written if p.suffix == ".svg") == sorted(f"{n}.svg" for n in _EXPECTED_NAMES)
    # Saved again as PNG only: the SVGs of the first save would show another run; they go.
    result.save(tmp_path, plots=True)
    assert not list(tmp_path.glob("*.svg")) and len(list(tmp_path.glob("*.png"))) == 5


def test_a_bad_run_argument_is_named() -> None:
    with pytest.raises(TypeError, match="run: a copulacov.Result"):
        plots.goal(42)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------ command line


def test_cli_format_writes_the_figures_in_each_format(run_cli, tmp_path: pathlib.Path) -> None:
    np.savez_compressed(tmp_path / "run.npz", **make_run())
    proc = run_cli("plot", tmp_path, "--out", tmp_path / "figs", "--format", "pdf", "--format", "svg,pdf")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(
        f"{n}.{f}" for n in _EXPECTED_NAMES for f in ("pdf", "svg")
    )


def test_cli_run_format_pdf(run_cli, small_scenario_path: pathlib.Path, tmp_path: pathlib.Path) -> None:
    out = tmp_path / "out"
    proc = run_cli("run", small_scenario_path, "--t-max", "1", "--out", out, "--format", "pdf")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.glob("*.pdf")) == sorted(f"{n}.pdf" for n in _EXPECTED_NAMES)
    assert not list(out.glob("*.png"))
    assert all(p.read_bytes().startswith(b"%PDF-") for p in out.glob("*.pdf"))


@pytest.mark.parametrize("command", ["run", "plot", "replay", "launch"])
def test_cli_bad_format_is_one_line_and_exit_2(run_cli, small_scenario_path, tmp_path, command: str) -> None:
    target = {"run": small_scenario_path, "launch": small_scenario_path, "plot": tmp_path, "replay": tmp_path / "x"}
    out = tmp_path / "out"
    proc = run_cli(command, target[command], "--out", out, "--format", "png,jpeg")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("copulacov: error: --format"), proc.stderr
    assert "'jpeg'" in lines[0] and "png, pdf, svg" in lines[0]
    assert not out.exists()


# ------------------------------------------------------------------------------------ sweeps


def _run_rows(cap_s: float = 20.0, reached: bool = True) -> list[dict[str, object]]:
    """One row per run as a sweep's table holds them: two swept parameters, two runs each, one capped."""
    rows: list[dict[str, object]] = []
    for trial, (delta, mode) in enumerate([(1.0, "wrap"), (3.0, "half_turn")], start=1):
        for run in range(2):
            ok = reached and run == 0
            rows.append(
                {
                    "trial": trial,
                    "run": run,
                    "seed": 7,
                    "robot_defaults.delta": delta,
                    "controller.heading_error": mode,
                    "coverage_time_s": 5.0 * trial if ok else None,
                    "reached": ok,
                    "cap_s": cap_s,
                }
            )
    return rows


def test_coverage_times_labels_trials_by_their_parameters_and_marks_capped_runs() -> None:
    fig = plots.coverage_times(_run_rows())
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == ['delta=1, heading_error="wrap"', 'delta=3, heading_error="half_turn"']
    capped = [line for line in ax.get_lines() if line.get_marker() == "x"]
    assert len(capped) == 2 and all(list(line.get_xdata()) == [20.0] for line in capped)
    reached = [line for line in ax.get_lines() if line.get_marker() == "o" and np.size(line.get_xdata())]
    assert sorted(float(line.get_xdata()[0]) for line in reached) == [5.0, 10.0]
    texts = _legend_texts(fig)
    assert "not reached within 20 s (at the cap)" in texts and "time cap 20 s" in texts
    assert [t.get_text() for t in ax.texts] == ["1/2 covered", "1/2 covered"]


def test_coverage_times_says_when_no_run_reached_full_coverage() -> None:
    ax = plots.coverage_times(_run_rows(reached=False)).axes[0]
    assert any("no run reached full coverage\nwithin the cap of 20 s" == t.get_text() for t in ax.texts)
    assert ax.get_xlim()[1] >= 20.0


def test_coverage_times_takes_a_dataframe_and_axes() -> None:
    pandas = pytest.importorskip("pandas")
    fig = Figure()
    ax = fig.add_subplot()
    assert plots.coverage_times(pandas.DataFrame(_run_rows()), ax=ax) is fig
    assert len(ax.get_yticklabels()) == 2


def test_coverage_times_takes_the_per_trial_table_csv() -> None:
    rows = [
        {
            "trial": "1",
            "label": "delta 1",
            "runs": "3",
            "covered_runs": "2",
            "time_median_s": "8.0",
            "time_q1_s": "6.0",
            "time_q3_s": "9.0",
            "time_min_s": "5.0",
            "time_max_s": "10.0",
            "cap_s": "10.0",
            "paper_time_s": "8.5",
        },
        {
            "trial": "2",
            "label": "delta 2",
            "runs": "3",
            "covered_runs": "0",
            "time_median_s": "10.0",
            "time_q1_s": "10.0",
            "time_q3_s": "10.0",
            "time_min_s": "10.0",
            "time_max_s": "10.0",
            "cap_s": "10.0",
            "paper_time_s": "",
        },
    ]
    ax = plots.coverage_times(rows).axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["delta 1", "delta 2"]
    assert [t.get_text() for t in ax.texts] == ["2/3 covered", "0/3 covered"]
    (paper,) = [line for line in ax.get_lines() if line.get_marker() == "D"]
    assert list(paper.get_xdata()) == [8.5]


def test_coverage_times_names_the_columns_it_needs() -> None:
    with pytest.raises(ValueError, match="'trial'.*it has run, seconds"):
        plots.coverage_times([{"run": 0, "seconds": 3.0}])
    with pytest.raises(ValueError, match="no rows"):
        plots.coverage_times([])
