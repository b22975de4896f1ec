"""Tests of copulacov.plots (loaded from its file, so the compiled extension is not needed)."""

from __future__ import annotations

import importlib.util
import pathlib
import sys
import warnings
from types import ModuleType

import numpy as np
import pytest

_PLOTS_PY = pathlib.Path(__file__).resolve().parents[2] / "python" / "copulacov" / "plots.py"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_EXPECTED = ["trajectories.png", "distances.png", "coverage_error.png", "coverage_map.png", "goal.png"]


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
