"""The testbed's uncertainty (docs/uncertainty.md) checked against independent computations: the generator
against NumPy's Philox, and a run's record against the sensing and motion it implies."""

import math

import numpy as np
import pytest
from numpy.random import Philox

import copulacov
from copulacov import _core

STREAM_KEY = 0x636F70756C61636F  # the key word that tells copulacov's streams apart


def numpy_philox(counter, key):
    # NumPy's Philox (4x64, 10 rounds) steps its counter before each block: start one below. Counter and key
    # go in as Python integers (little-endian words): a list of large words would pass through floats.
    value = (sum(c << (64 * i) for i, c in enumerate(counter)) - 1) % 2**256
    whole_key = sum(k << (64 * i) for i, k in enumerate(key))
    return [int(x) for x in Philox(counter=value, key=whole_key).random_raw(4)]


def test_philox_matches_numpys_implementation():
    rng = np.random.default_rng(0)
    for _ in range(200):
        counter = [int(x) for x in rng.integers(0, 2**64, size=4, dtype=np.uint64)]
        key = [int(x) for x in rng.integers(0, 2**64, size=2, dtype=np.uint64)]
        assert list(_core.philox4x64_10(counter, key)) == numpy_philox(counter, key)


def test_draws_are_the_documented_functions_of_the_block():
    dut = _core.CounterRandom(42)
    q = _core.NoiseQuantity
    for frame, robot, quantity in [(0, 0, q.position_x), (17, 2, q.heading), (10**9, 7, q.turn_offset)]:
        b = numpy_philox([frame, robot, int(quantity), 0], [42, STREAM_KEY])
        u1 = ((b[0] >> 11) + 1) * 2.0**-53
        u2 = ((b[1] >> 11) + 1) * 2.0**-53
        assert dut.uniform(frame, robot, quantity) == u1
        assert dut.normal(frame, robot, quantity) == pytest.approx(
            math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2), rel=1e-15, abs=1e-15
        )


LONE_ROBOT = """
name = "lone"
[simulation]
dt_s = 0.1
t_max_s = 8.0
stop_at_full_coverage = false
map_sharing = "none"
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
spacing_m = 0.1
[robot_defaults]
objectives = ["coverage", "global_coverage"]
indifference = [0.3, 0.3]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 8.0
sensing_radius_m = 0.8
[[robots]]
position_m = [1.0, 1.0]
heading_rad = 0.3
[uncertainty]
seed = 9
"""


def load(tmp_path, text, *overrides):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return copulacov.load_scenario(path, list(overrides))


def integrate(result, poses, weights, dt, shrink_m=0.0):
    """Σ_t weight_t·dt·S(x_t) on the grid, from recorded positions, with numpy; with shrink_m = δ, the credited
    model (M/R̃⁴)((R̃ − δ)² − d²)² of docs/uncertainty.md instead of (27)."""
    origin = result.grid_origin
    h = float(result.grid_spacing)
    nx, ny = result.union_map.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    px, py = origin[0] + ii * h, origin[1] + jj * h
    q = np.zeros((nx, ny))
    radius = float(result.sensing_radius[0])
    for (x, y), w in zip(poses, weights):
        d2 = (px - x) ** 2 + (py - y) ** 2
        if shrink_m == 0.0:
            q += w * dt * copulacov.sensing(d2, 1.0, radius)
        else:
            q += w * dt * np.maximum((radius - shrink_m) ** 2 - d2, 0.0) ** 2 / radius**4
    return q


def test_the_robot_senses_where_it_measured_and_the_truth_where_it_was(tmp_path):
    scenario = load(
        tmp_path,
        LONE_ROBOT,
        "uncertainty.position_noise_m=0.03",
        "uncertainty.dropout_probability=0.3",
        "uncertainty.estimate_timeout_s=0.1",
    )
    r = copulacov.simulate(scenario)
    assert r.measured_poses.shape == r.poses.shape
    acting = r.acting[:-1, 0]
    assert 0 < acting.sum() < len(acting)  # some steps lost the robot for longer than the timeout
    steps = len(r.t) - 1
    truth = integrate(r, r.poses[:steps, 0, :2], np.ones(steps), 0.1)
    # One frame a step: the robot credits itself in the steps whose frame tracked it (a new measurement: an
    # untracked robot's estimate is the one before), with (27) shrunk by 3√2 σ.
    measured = r.measured_poses[:steps, 0, :2]
    tracked = np.ones(steps, dtype=bool)
    tracked[1:] = np.any(measured[1:] != measured[:-1], axis=1)
    assert 0 < tracked.sum() < steps
    believed = integrate(r, measured, tracked.astype(float), 0.1, shrink_m=3 * np.sqrt(2) * 0.03)
    np.testing.assert_allclose(r.union_map, truth, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.maps[0], np.minimum(believed, 1.0), rtol=0, atol=1e-9)
    assert not np.allclose(r.maps[0], r.union_map, atol=1e-3)
    # A stopped robot commands nothing.
    assert np.all(r.controls[:-1][~r.acting[:-1]] == 0.0)


def assert_same_pose(got, expected):
    """Positions to 1e-12 m, headings to 1e-12 rad on the circle (2π − 1e-17 and 0 are the same heading)."""
    np.testing.assert_allclose(got[:2], expected[:2], rtol=0, atol=1e-12)
    turn = (got[2] - expected[2] + math.pi) % (2 * math.pi) - math.pi
    assert abs(turn) <= 1e-12, (got, expected)


def test_commands_reach_the_wheels_latency_frames_late(tmp_path):
    scenario = load(tmp_path, LONE_ROBOT, "uncertainty.latency_frames=3")
    r = copulacov.simulate(scenario)
    p, u, dt = r.poses[:, 0], r.controls[:, 0], 0.1
    for k in range(len(r.t) - 1):
        u1, u2 = u[k - 3] if k >= 3 else (0.0, 0.0)
        expected = (
            p[k, 0] + u1 * dt * math.cos(p[k, 2]),
            p[k, 1] + u1 * dt * math.sin(p[k, 2]),
            (p[k, 2] + u2 * dt) % (2 * math.pi),
        )
        assert_same_pose(p[k + 1], expected)


def test_a_fast_motion_capture_integrates_the_motion_per_frame(tmp_path):
    scenario = load(tmp_path, LONE_ROBOT, "uncertainty.mocap_rate_hz=50")
    assert scenario.uncertainty.frames_per_step(scenario.dt_s) == 5
    r = copulacov.simulate(scenario)
    p, u = r.poses[:, 0], r.controls[:, 0]
    for k in range(len(r.t) - 1):
        x, y, theta = p[k]
        for _ in range(5):  # five Euler steps of 0.02 s under the command of step k
            x, y = x + u[k, 0] * 0.02 * math.cos(theta), y + u[k, 0] * 0.02 * math.sin(theta)
            theta = (theta + u[k, 1] * 0.02) % (2 * math.pi)
        assert_same_pose(p[k + 1], (x, y, theta))


def test_profile_noise_scale_and_summary(tmp_path):
    base = load(tmp_path, LONE_ROBOT, "uncertainty.profile=optitrack_lab")
    u = base.uncertainty
    assert u.mocap_rate_hz == 100.0 and u.latency_frames == 3 and u.position_noise_m == 0.001
    tripled = load(tmp_path, LONE_ROBOT, "uncertainty.profile=optitrack_lab", "uncertainty.noise_scale=3")
    assert tripled.uncertainty.position_noise_m == pytest.approx(0.003)
    assert tripled.uncertainty.dropout_probability == pytest.approx(3 * u.dropout_probability)
    assert tripled.uncertainty.latency_frames == 3
    quiet = load(tmp_path, LONE_ROBOT, "uncertainty.profile=optitrack_lab", "uncertainty.noise_scale=0")
    assert quiet.uncertainty.position_noise_m == 0.0 and quiet.uncertainty.active(quiet.dt_s)  # latency stays
    r = copulacov.simulate(base)
    assert r.summary["uncertainty"]["active"] is True
    assert r.summary["stale_estimate_steps"] >= 0


def test_an_ideal_scenario_records_no_beliefs(tmp_path):
    r = copulacov.simulate(load(tmp_path, LONE_ROBOT))
    assert "measured_poses" not in r.arrays
    np.testing.assert_array_equal(r.sensed_covered_fraction, r.covered_fraction)
