"""Objective functions and their closed-form gradients (SPEC §2) through the Python API."""

import numpy as np
import pytest

import copulacov


def numeric_gradient(f, x, h=1e-6):
    x = np.asarray(x, dtype=float)
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(2)])


def test_avoidance_formula_and_gradient():
    xj = np.array([1.0, 2.0])
    P = np.array([[1.0, 0.2], [0.2, 0.5]])
    r, R = 0.1, 0.6
    xi = xj + np.array([0.25, -0.2])
    s = (xi - xj) @ P @ (xi - xj)
    assert copulacov.avoidance_value(xi, xj, r, R, P) == pytest.approx(((s - R**2) / (s - r**2)) ** 2)
    np.testing.assert_allclose(
        copulacov.avoidance_gradient(xi, xj, r, R, P),
        numeric_gradient(lambda x: copulacov.avoidance_value(x, xj, r, R, P), xi),
        rtol=1e-5,
    )
    # P defaults to the identity; beyond R nothing; inside r the value is infinite (SPEC [R3]).
    assert copulacov.avoidance_value(xi, xj, r, R) == copulacov.avoidance_value(xi, xj, r, R, np.eye(2))
    assert copulacov.avoidance_value(xj + [1.0, 0.0], xj, r, R) == 0.0
    assert np.all(copulacov.avoidance_gradient(xj + [1.0, 0.0], xj, r, R) == 0.0)
    assert copulacov.avoidance_value(xj + [0.05, 0.0], xj, r, R) == np.inf


def test_proximity_and_global_coverage_gradients():
    xj = np.array([0.0, 0.0])
    xi = np.array([3.0, 2.5])
    assert copulacov.proximity_value(xi, xj, 2.0) == pytest.approx((xi @ xi - 4.0) ** 2)
    np.testing.assert_allclose(
        copulacov.proximity_gradient(xi, xj, 2.0),
        numeric_gradient(lambda x: copulacov.proximity_value(x, xj, 2.0), xi),
        rtol=1e-6,
    )
    target = np.array([0.5, -1.0])
    d = xi - target
    assert copulacov.global_coverage_value(xi, target, 1.0, 10.0) == pytest.approx((d @ d - 1.0) ** 2 / 100.0)
    np.testing.assert_allclose(
        copulacov.global_coverage_gradient(xi, target, 1.0, 10.0),
        numeric_gradient(lambda x: copulacov.global_coverage_value(x, target, 1.0, 10.0), xi),
        rtol=1e-6,
    )


def test_sensing_is_vectorised_and_zero_outside_the_radius():
    p = np.array([0.0, 0.25, 0.81, 1.0, 4.0])
    expected = 2.0 / 1.0**4 * np.maximum(0.0, 1.0 - p) ** 2
    np.testing.assert_allclose(copulacov.sensing(p, 2.0, 1.0), expected)
