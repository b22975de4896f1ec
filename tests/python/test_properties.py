"""Property-based tests of the mathematics through the Python API (hypothesis, derandomized: the same examples
on every run). References are definitions, brute force and central differences written here, never values
taken from the code under test."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import copulacov

SETTINGS = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
FAMILIES = ["frank", "clayton", "gumbel", "amh"]
unit = st.floats(0.0, 1.0)


@st.composite
def utility_copulas(draw):
    """A solvable UtilityCopula of any family, n = 2..4, with its U."""
    family = draw(st.sampled_from(FAMILIES))
    n = draw(st.integers(2, 4))
    u = draw(st.lists(st.floats(0.0, 0.95), min_size=n, max_size=n).filter(lambda x: sum(x) < n - 1.02))
    if family == "frank":
        parameter = draw(st.floats(0.1, 8.0)) * (-1 if n == 2 and draw(st.booleans()) else 1)
    elif family == "clayton":
        parameter = draw(st.floats(0.1, 5.0))
    elif family == "gumbel":
        parameter = draw(st.floats(1.0, 5.0))
    else:
        parameter = draw(st.floats(0.0, 0.95))
    try:
        c = copulacov.UtilityCopula(u, parameter, family)
    except copulacov.ScenarioError:
        assume(False)  # (16) has no solution for these U with this family (possible beyond Frank)
    return c, np.asarray(u)


def h_volume(f, lo, hi):
    """n-dimensional H-volume: Σ over the box's vertices of (−1)^(coordinates from lo) · f(vertex)."""
    n = len(lo)
    vertices, signs = [], []
    for choice in itertools.product((0, 1), repeat=n):
        vertices.append([lo[i] if c == 0 else hi[i] for i, c in enumerate(choice)])
        signs.append((-1) ** (n - sum(choice)))
    return float(np.dot(signs, f(np.asarray(vertices))))


@SETTINGS
@given(utility_copulas(), st.data())
def test_sklar_part_is_a_copula(drawn, data):
    # Definition 3: grounded, uniform margins, n-increasing.
    c, _ = drawn
    n = c.dimension
    u = np.asarray(data.draw(st.lists(unit, min_size=n, max_size=n)))
    k = data.draw(st.integers(0, n - 1))
    grounded = u.copy()
    grounded[k] = 0.0
    assert float(c.sklar(grounded)) == 0.0
    margin = np.ones(n)
    margin[k] = u[k]
    assert float(c.sklar(margin)) == pytest.approx(u[k], abs=1e-12)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    for _ in range(20):  # boxes of every size anywhere in the cube
        lo = rng.uniform(0.0, 1.0, size=n)
        hi = lo + rng.uniform(0.0, 1.0, size=n) * (1.0 - lo)
        assert h_volume(c.sklar, lo, hi) >= -1e-12, (lo, hi)
        assert h_volume(c, lo, hi) >= -1e-12, (lo, hi)  # C1 = a·C(l + (1 − l)w) + b is n-increasing too


@SETTINGS
@given(utility_copulas())
def test_utility_copula_normalisation_and_indifference(drawn):
    # (12)–(16): C1(1) = 1, C1(0) = 0, C1(w_i = 0, others 1) = U_i, a(1 − l_i) = 1 − U_i.
    c, u = drawn
    n = c.dimension
    assert float(c(np.ones(n))) == pytest.approx(1.0, abs=1e-12)
    assert float(c(np.zeros(n))) == pytest.approx(0.0, abs=1e-14)
    w = np.ones((n, n)) - np.eye(n)
    np.testing.assert_allclose(c(w), u, atol=1e-9)
    np.testing.assert_allclose(c.a * (1.0 - c.l), 1.0 - u, atol=1e-9)
    assert 1.0 / c.a == pytest.approx(1.0 - float(c.sklar(c.l)), abs=1e-12)


@SETTINGS
@given(utility_copulas(), st.data())
def test_goal_level_bound_implies_every_objective_bound(drawn, data):
    # (44): ρ ≤ ε implies v_j ≤ ε_j (Definition 4); (42): v_j ≤ ε_j(C1) always.
    c, _ = drawn
    n = c.dimension
    eps_j = np.asarray(data.draw(st.lists(st.floats(0.02, 3.0), min_size=n, max_size=n)))
    eps = c.epsilon(eps_j)
    seed = data.draw(st.integers(0, 2**31 - 1))
    v = np.random.default_rng(seed).uniform(0.0, 1.0, size=(400, n)) * eps_j * 1.5
    rho = c.goal(v)
    inside = rho <= eps
    assert np.all(v[inside] <= eps_j)
    for row in v[:20]:
        bounds = c.objective_bounds(float(c(np.exp(-row))))
        assert np.all(row <= bounds * (1 + 1e-9) + 1e-12)


def numeric_gradient(f, x, h):
    x = np.asarray(x, dtype=float)
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(2)])


points = st.tuples(st.floats(-5, 5), st.floats(-5, 5)).map(np.asarray)


@st.composite
def spd_matrices(draw):
    angle = draw(st.floats(0.0, math.pi))
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    eig = np.diag([draw(st.floats(0.2, 3.0)), draw(st.floats(0.2, 3.0))])
    p = rot @ eig @ rot.T
    return (p + p.T) / 2


@SETTINGS
@given(
    points,
    spd_matrices(),
    st.floats(0.05, 0.5),
    st.floats(0.1, 1.0),
    st.floats(0.05, 0.95),
    st.floats(0, 2 * math.pi),
)
def test_avoidance_gradient_is_the_derivative(xj, p, r, width, frac, angle):
    # (22) against central differences, inside the band r < ‖x_i − x_j‖_P < R.
    big_r = r + width
    d = r + frac * width
    u = np.array([math.cos(angle), math.sin(angle)])
    xi = xj + d / math.sqrt(u @ p @ u) * u
    g = copulacov.avoidance_gradient(xi, xj, r, big_r, p)
    fd = numeric_gradient(lambda x: copulacov.avoidance_value(x, xj, r, big_r, p), xi, 1e-7 * (d - r + 1e-3))
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))


@SETTINGS
@given(points, points, st.floats(0.3, 8.0), st.floats(0.3, 1.5), st.floats(3.0, 15.0))
def test_proximity_and_global_coverage_gradients_are_derivatives(xi, xj, r_hat, radius, d_max):
    # (26) and (38) against central differences (away from the kink where the max{0, ·} switches).
    for value, gradient, kink in (
        (
            lambda x: copulacov.proximity_value(x, xj, r_hat),
            lambda x: copulacov.proximity_gradient(x, xj, r_hat),
            r_hat,
        ),
        (
            lambda x: copulacov.global_coverage_value(x, xj, radius, d_max),
            lambda x: copulacov.global_coverage_gradient(x, xj, radius, d_max),
            radius,
        ),
    ):
        assume(abs(np.linalg.norm(xi - xj) - kink) > 1e-3)
        fd = numeric_gradient(value, xi, 1e-6)
        np.testing.assert_allclose(gradient(xi), fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))


def error_rate(values, origin, h, c_star, x, peak, radius):
    """de/dt of (29) for a robot sensing at x: −Σ h′(C* − Q)·S(‖x − p̃‖²)·h², from the definitions."""
    nx, ny = values.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    d2 = (origin[0] + ii * h - x[0]) ** 2 + (origin[1] + jj * h - x[1]) ** 2
    s = peak / radius**4 * np.maximum(0.0, radius**2 - d2) ** 2
    return -np.sum(3.0 * np.maximum(0.0, c_star - values) ** 2 * s) * h * h


@SETTINGS
@given(
    st.integers(0, 2**31 - 1),
    st.floats(0.05, 0.15),
    st.floats(0.5, 2.0),
    st.floats(0.5, 2.0),
    st.floats(0.4, 1.2),
)
def test_coverage_direction_is_minus_the_gradient_of_the_error_rate(seed, h, c_star, peak, radius):
    # (35)–(36), SPEC [R6]: a_i = −∂(de/dt)/∂x_i.
    rng = np.random.default_rng(seed)
    g = copulacov.CoverageGrid([0.0, 0.0], h, (40, 40))
    g.values = rng.uniform(0.0, 1.5 * c_star, size=(40, 40))
    x = rng.uniform(0.5, 39 * h - 0.5, size=2)
    a = g.coverage_direction(x, peak, radius, c_star)
    fd = numeric_gradient(lambda p: error_rate(g.values, (0.0, 0.0), h, c_star, p, peak, radius), x, 1e-6)
    np.testing.assert_allclose(a, -fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))


def ring_rank(dx, dy):
    """Position of offset (dx, dy) within its L1 ring in the order of SPEC [R9] (vectorised)."""
    d = np.abs(dx) + np.abs(dy)
    return np.select(
        [(dx <= 0) & (dy <= 0), (dx >= 0) & (dy >= 0), (dx < 0) & (dy > 0)],
        [2 * -dy, 2 * dy + 1, 2 * (d + 1) + 2 * (-dx - 1)],
        2 * (d + 1) + 2 * (-dy - 1) + 1,
    )


def brute_force(values, origin, h, pos, c_star, d_max, centroid, method):
    nx, ny = values.shape
    ii, jj = np.nonzero(values < c_star)
    if method == "diamond":
        q = (np.asarray(pos) - origin) / h
        si, sj = (int(np.sign(c) * math.floor(abs(c) + 0.5)) for c in q)  # std::lround: halves away from 0
        d = np.abs(ii - si) + np.abs(jj - sj)
        keep = (d >= 1) & (d <= math.floor(d_max / h))
        order = np.lexsort((ring_rank(ii - si, jj - sj)[keep], d[keep]))
    else:
        d2 = (origin[0] + h * ii - pos[0]) ** 2 + (origin[1] + h * jj - pos[1]) ** 2
        keep = d2 <= d_max * d_max
        order = np.lexsort(((ii + jj * nx)[keep], d2[keep]))  # nearest, then lowest cell index
    if len(order) == 0:
        return np.asarray(centroid, dtype=float)
    best = order[0]
    return np.array([origin[0] + h * ii[keep][best], origin[1] + h * jj[keep][best]])


@settings(SETTINGS, max_examples=120)
@given(
    st.integers(0, 2**31 - 1),
    st.sampled_from([(1, 1), (3, 7), (17, 64), (65, 40), (130, 97), (150, 150)]),
    st.sampled_from([0.0, 0.0005, 0.005, 0.05, 0.5, 1.0]),
    st.sampled_from(["diamond", "euclidean"]),
)
def test_nearest_uncovered_matches_brute_force(seed, shape, density, method):
    # Algorithm 1 against a scan of every cell ranked by (L1 ring, ring order); euclidean against the exact
    # nearest uncovered cell. Grids beyond 64 points per side use the super-block index.
    rng = np.random.default_rng(seed)
    h = 0.25 if method == "euclidean" and seed % 2 else float(rng.uniform(0.05, 0.3))  # dyadic: exact ties
    origin = np.round(rng.uniform(-3, 3, size=2)) if h == 0.25 else rng.uniform(-3, 3, size=2)
    g = copulacov.CoverageGrid(origin, h, shape)
    g.values = np.where(
        rng.random(shape) < density, rng.uniform(0.0, 0.999, size=shape), rng.uniform(1.0, 2.0, size=shape)
    )
    centroid = origin + h * (np.asarray(shape) - 1) / 2
    extent = h * (np.asarray(shape) - 1)
    for _ in range(5):
        pos = origin + rng.uniform(-8 * h, 1, size=2) + rng.uniform(0, 1, size=2) * extent
        if h == 0.25:
            pos = np.round(pos * 8) / 8
        d_max = (int(rng.integers(0, sum(shape) + 4)) + 0.5) * h
        got = g.nearest_uncovered(pos, 1.0, d_max, centroid, method=method)
        want = brute_force(g.values, origin, h, pos, 1.0, d_max, centroid, method)
        np.testing.assert_array_equal(got, want, err_msg=f"{method} at {pos}, d_max {d_max}")


@SETTINGS
@given(st.integers(0, 2**31 - 1), st.integers(1, 30))
def test_coverage_never_decreases(seed, steps):
    # (28): Q only grows under any sensing sequence; the error (29) only falls.
    rng = np.random.default_rng(seed)
    g = copulacov.CoverageGrid([0.0, 0.0], 0.1, (45, 38))
    before, error_before = g.values.copy(), g.error(1.0)
    for _ in range(steps):
        g.add_sensing(rng.uniform(-1, 5.5, size=2), rng.uniform(0.1, 3), rng.uniform(0.05, 1.5), rng.uniform(0, 0.3))
        assert np.all(g.values >= before)
        assert g.error(1.0) <= error_before
        before, error_before = g.values.copy(), g.error(1.0)
