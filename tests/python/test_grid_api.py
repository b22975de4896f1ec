"""CoverageGrid: indexing, sensing, error, coverage direction and the nearest-uncovered search."""

import numpy as np
import pytest

import copulacov


def test_indexing_convention_and_writable_values():
    g = copulacov.CoverageGrid([1.0, 2.0], 0.5, (4, 3))
    assert g.shape == (4, 3)
    assert g.values.shape == (4, 3)
    np.testing.assert_allclose(g.point(3, 1), [2.5, 2.5])
    g.values[2, 1] = 0.7
    assert g.values[2, 1] == 0.7
    g.values = np.full((4, 3), 0.25)
    assert np.all(g.values == 0.25)
    with pytest.raises(ValueError):
        g.values = np.zeros((3, 4))


def test_add_sensing_adds_dt_times_sensing_function():
    g = copulacov.CoverageGrid([0.0, 0.0], 0.1, (21, 21))
    pos = np.array([1.03, 0.96])
    g.add_sensing(pos, 2.0, 0.5, 0.1)
    ii, jj = np.meshgrid(np.arange(21), np.arange(21), indexing="ij")
    d2 = (ii * 0.1 - pos[0]) ** 2 + (jj * 0.1 - pos[1]) ** 2
    expected = 0.1 * copulacov.sensing(d2, 2.0, 0.5)
    np.testing.assert_allclose(g.values, expected, rtol=1e-12, atol=1e-15)


def test_paper_grid_initial_error():
    g = copulacov.CoverageGrid([0.0, 0.0], 0.1, (101, 101))
    assert g.error(1.0) == pytest.approx(102.01, rel=1e-12)  # SPEC §2
    assert g.error(1.0, normalized=True) == pytest.approx(1.0)
    g.values = np.full((101, 101), 1.5)
    assert g.error(1.0) == 0.0


def test_coverage_direction_points_to_the_uncovered_side():
    g = copulacov.CoverageGrid([0.0, 0.0], 0.05, (81, 81))
    g.values = np.full((81, 81), 2.0)
    g.values[45:, :] = 0.0  # uncovered for x ≥ 2.25
    a = g.coverage_direction([2.0, 2.0], 1.0, 1.0, 1.0)
    assert a[0] > 0 and abs(a[1]) < 1e-9 * abs(a[0])


def brute_force_euclidean(values, origin, h, pos, c_star, d_max):
    best = None
    nx, ny = values.shape
    for j in range(ny):
        for i in range(nx):
            if values[i, j] < c_star:
                d = np.hypot(origin[0] + i * h - pos[0], origin[1] + j * h - pos[1])
                if d <= d_max and (best is None or d < best[0]):
                    best = (d, i, j)
    return best


def test_euclidean_search_matches_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(30):
        g = copulacov.CoverageGrid([0.0, 0.0], 0.1, (37, 29))
        g.values = np.where(rng.random((37, 29)) < rng.uniform(0.001, 0.2), 0.0, 1.0)
        pos = rng.uniform(-0.5, 4.0, size=2)
        found = g.nearest_uncovered(pos, 1.0, 2.5, [1.8, 1.4], method="euclidean")
        best = brute_force_euclidean(g.values, (0.0, 0.0), 0.1, pos, 1.0, 2.5)
        if best is None:
            np.testing.assert_allclose(found, [1.8, 1.4])
        else:
            assert np.hypot(*(found - pos)) == pytest.approx(best[0], abs=1e-12)


def test_diamond_search_follows_the_paper_ring_order():
    # SPEC [R9]: ring 1 is (−1,0), (1,0), (0,−1), (0,1).
    g = copulacov.CoverageGrid([0.0, 0.0], 1.0, (11, 11))
    g.values = np.ones((11, 11))
    g.values[5, 4] = 0.0  # (0, −1)
    g.values[5, 6] = 0.0  # (0, +1)
    np.testing.assert_allclose(g.nearest_uncovered([5.0, 5.0], 1.0, 20.0, [0, 0]), [5.0, 4.0])
    g.values[6, 5] = 0.0  # (+1, 0) comes before (0, −1)
    np.testing.assert_allclose(g.nearest_uncovered([5.0, 5.0], 1.0, 20.0, [0, 0]), [6.0, 5.0])
    # Nothing uncovered within d_max: the centroid.
    g.values = np.ones((11, 11))
    g.values[0, 0] = 0.0
    np.testing.assert_allclose(g.nearest_uncovered([9.0, 9.0], 1.0, 3.0, [5.5, 5.5]), [5.5, 5.5])
    with pytest.raises(ValueError):
        g.nearest_uncovered([5.0, 5.0], 1.0, 3.0, [0, 0], method="spiral")
