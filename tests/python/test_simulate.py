"""The in-process simulation: its record checked against independent computations from that record."""

import json

import numpy as np
import pytest

import copulacov
from copulacov import run_record
from scenario_texts import HEAD_ON_COVERAGE


def own_sensing(result, robot, dt):
    """Σ over steps of dt·S(x(t)) on the grid, computed with numpy from the recorded trajectory."""
    origin = result.grid_origin
    h = float(result.grid_spacing)
    nx, ny = result.union_map.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    px, py = origin[0] + ii * h, origin[1] + jj * h
    q = np.zeros((nx, ny))
    radius = float(result.sensing_radius[robot])
    for x, y in result.poses[:-1, robot, :2]:
        d2 = (px - x) ** 2 + (py - y) ** 2
        q += dt * copulacov.sensing(d2, 1.0, radius)
    return q


@pytest.fixture
def small_result(small_scenario_path):
    return copulacov.simulate(copulacov.load_scenario(small_scenario_path), t_max=20.0)


def test_record_shapes_and_times(small_result):
    r = small_result
    s = len(r.t)
    assert r.poses.shape == (s, 3, 3)
    assert r.controls.shape == (s, 3, 2)
    assert r.values.shape == (s, 3, 4)
    assert r.goal.shape == (s, 3)
    assert r.nearest_uncovered.shape == (s, 3, 2)
    assert r.robot_distances.shape == (s, 3)
    assert r.obstacle_distances.shape == (s, 3, 1)
    assert r.maps.shape == (3, 41, 41)
    np.testing.assert_allclose(r.t, 0.1 * np.arange(s), atol=1e-9)
    assert np.all(np.diff(r.covered_fraction) >= 0)
    assert np.all((r.poses[:, :, 2] >= 0) & (r.poses[:, :, 2] < 2 * np.pi))


def test_motion_follows_the_unicycle_from_the_recorded_controls(small_result):
    r = small_result
    x, y, th = r.poses[:-1, :, 0], r.poses[:-1, :, 1], r.poses[:-1, :, 2]
    u1, u2 = r.controls[:-1, :, 0], r.controls[:-1, :, 1]
    np.testing.assert_allclose(r.poses[1:, :, 0], x + 0.1 * u1 * np.cos(th), atol=1e-12)
    np.testing.assert_allclose(r.poses[1:, :, 1], y + 0.1 * u1 * np.sin(th), atol=1e-12)
    dtheta = np.angle(np.exp(1j * (r.poses[1:, :, 2] - th - 0.1 * u2)))
    np.testing.assert_allclose(dtheta, 0.0, atol=1e-12)
    # Bang-bang inputs (47)-(48): |u1| ∈ {0, k}, |u2| ∈ {0, k_θ}.
    assert set(np.unique(np.abs(r.controls[:, :, 0]))) <= {0.0, 1.0}
    assert set(np.unique(np.abs(r.controls[:, :, 1]))) <= {0.0, 1.0}


def test_union_map_equals_sum_of_sensing_along_trajectories(small_result):
    r = small_result
    expected = sum(own_sensing(r, k, 0.1) for k in range(3))
    # Increments are rounded to multiples of 2^-40 C* (exact map fusion, SPEC §4): far below 1e-9 here.
    np.testing.assert_allclose(r.union_map, expected, rtol=1e-9, atol=1e-9)
    covered = np.mean(expected >= 1.0)
    assert r.summary["covered_fraction"] == pytest.approx(covered, abs=1.0 / expected.size)


@pytest.mark.parametrize("sharing", ["none", "all"])
def test_map_sharing_options(small_scenario_path, sharing):
    s = copulacov.load_scenario(small_scenario_path, {"simulation.map_sharing": sharing})
    r = copulacov.simulate(s, t_max=15.0)
    for k in range(3):
        expected = own_sensing(r, k, 0.1) if sharing == "none" else r.union_map
        # Robots' maps are stored saturated at C* = 1: only max(0, C* - Q) enters (29), (35) and Algorithm 1.
        np.testing.assert_allclose(r.maps[k], np.minimum(expected, 1.0), rtol=1e-9, atol=1e-9)


def test_component_sharing_never_double_counts(small_scenario_path):
    r = copulacov.simulate(copulacov.load_scenario(small_scenario_path), t_max=20.0)
    own = [own_sensing(r, k, 0.1) for k in range(3)]
    for k in range(3):
        # A robot's map holds its own sensing plus at most everybody else's.
        assert np.all(r.maps[k] >= np.minimum(own[k], 1.0) - 1e-9)
        assert np.all(r.maps[k] <= r.union_map + 1e-9)


def test_metrics_agree_with_the_recorded_distances(small_result):
    r = small_result
    d = r.robot_distances
    r_hat = 3.0
    assert r.summary["proximity_fraction"] == pytest.approx(np.mean(np.all(d <= r_hat, axis=1)))
    linked = d <= r_hat
    pairs = r.robot_pairs

    def find(parent, a):  # union-find root
        while parent[a] != a:
            a = parent[a]
        return a

    connected = []
    for row in linked:
        parent = list(range(3))
        for (i, j), ok in zip(pairs, row):
            if ok:
                parent[find(parent, i)] = find(parent, j)
        connected.append(len({find(parent, i) for i in range(3)}) == 1)
    np.testing.assert_array_equal(r.connected, connected)
    assert r.summary["connected_fraction"] == pytest.approx(np.mean(connected))
    # Minimum distances include the straight segments between samples, so they are at most the sampled ones.
    assert r.summary["min_robot_distance"] <= d.min() + 1e-12
    assert r.summary["min_obstacle_distance"] <= r.obstacle_distances.min() + 1e-12
    assert r.summary["collisions"] == len(r.entries_time)


def test_without_pair_distances_the_nearest_robot_distances_remain(small_scenario_path, tmp_path):
    scenario = copulacov.load_scenario(small_scenario_path)
    full = copulacov.simulate(scenario, t_max=20.0)
    lean = copulacov.simulate(
        copulacov.load_scenario(small_scenario_path, {"simulation.record_pair_distances": False}), t_max=20.0
    )
    s, n = full.poses.shape[:2]
    assert lean.robot_distances.shape == (s, 0)
    assert lean.robot_pairs.shape == (0, 2)
    # Each robot's nearest other robot, from the trajectories.
    xy = full.poses[:, :, :2]
    d = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    d[:, np.arange(n), np.arange(n)] = np.inf
    np.testing.assert_allclose(lean.nearest_robot_distance, d.min(axis=2), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(lean.nearest_robot_distance, full.nearest_robot_distance)
    for key in ("proximity_fraction", "connected_fraction", "coverage_time_s", "min_robot_distance"):
        assert lean.summary[key] == full.summary[key], key
    # The run still saves and plots (the distances figure from the nearest-robot distances).
    written = lean.save(tmp_path, plots=True)
    assert (tmp_path / "distances.png") in written
    with np.load(tmp_path / "run.npz") as f:
        assert f["nearest_robot_distance"].shape == (s, n)


def test_coverage_time_is_when_the_union_first_reaches_c_star(paper_scenario_path):
    r = copulacov.simulate(copulacov.load_scenario(paper_scenario_path))
    t_cov = r.summary["coverage_time_s"]
    if t_cov is None:
        assert r.covered_fraction[-1] < 1.0
    else:
        first = np.argmax(r.covered_fraction >= 1.0)
        assert r.t[first] == pytest.approx(t_cov)
        assert r.t[-1] == pytest.approx(t_cov)  # the scenario stops at full coverage
        assert np.all(r.union_map >= 1.0)


def test_collisions_are_recorded(tmp_path):
    # Raw dynamics (no safety layer): the robots drive through each other (test_safety.py: with the layer).
    path = tmp_path / "crash.toml"
    path.write_text(HEAD_ON_COVERAGE)
    r = copulacov.simulate(copulacov.load_scenario(path, ["safety.enabled=false"]), t_max=3.0)
    assert r.summary["collisions"] >= 1
    assert r.summary["min_robot_distance"] <= 0.2
    assert len(r.entries_time) == r.summary["collisions"]


def test_runs_are_deterministic(small_scenario_path):
    s = copulacov.load_scenario(small_scenario_path)
    a = copulacov.simulate(s, t_max=10.0)
    b = copulacov.simulate(s, t_max=10.0)
    for key in ("poses", "controls", "goal", "maps"):
        np.testing.assert_array_equal(a.arrays[key], b.arrays[key])


def test_save_writes_summary_and_arrays(small_result, tmp_path):
    out = tmp_path / "run"
    written = small_result.save(out)
    assert {p.name for p in written} == {"summary.json", "run.npz"}
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "coverage_time_s",
        "covered_fraction",
        "proximity_fraction",
        "connected_fraction",
        "collisions",
        "min_robot_distance",
        "min_obstacle_distance",
        "simulated_s",
        "wall_s",
        "steps",
        "robots",
    ):
        assert key in summary
    assert summary["robots"][0]["a"] == pytest.approx(copulacov.UtilityCopula([0.3, 0.65, 0.01, 0.01], 1.0).a)
    # run.npz holds the record field by field, read back through the schema (copulacov.run_record).
    data = run_record.read(out / "run.npz")
    assert list(data) == list(small_result.arrays)
    for name, a in small_result.arrays.items():
        assert data[name].dtype == a.dtype, name
        np.testing.assert_array_equal(data[name], a, err_msg=name)
    assert not [p for p in out.iterdir() if p.name.startswith(".partial")]


def test_bad_horizon_is_rejected(small_scenario_path):
    with pytest.raises(ValueError, match="t_max"):
        copulacov.simulate(copulacov.load_scenario(small_scenario_path), t_max=-1)


def test_proximity_from_moments_agrees_with_the_direct_sum(small_scenario_path):
    # Same start, two ways of summing (23): equal up to rounding at t = 0; both runs are complete and valid.
    runs = {
        how: copulacov.simulate(
            copulacov.load_scenario(
                small_scenario_path,
                {"controller.proximity_sum": how, "robot_defaults.communication_radius_m": 0.7},
            ),
            t_max=2.0,
        )
        for how in ("direct", "moments")
    }
    direct, moments = runs["direct"].values[0, :, 1], runs["moments"].values[0, :, 1]
    assert np.all(direct > 0.0)  # every robot has others beyond R̂ = 0.7 m
    np.testing.assert_allclose(moments, direct, rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(runs["moments"].values[:, :, 1]))
