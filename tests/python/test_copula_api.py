"""UtilityCopula as Python users call it (SPEC §1)."""

import numpy as np
import pytest

import copulacov


def test_paper_parameters_match_spec():
    c = copulacov.UtilityCopula([0.3, 0.65, 0.01, 0.01], 1.0)
    # SPEC §1: a ≈ 1.0000490, l ≈ (0.300034, 0.650017, 0.010049, 0.010049).
    assert c.a == pytest.approx(1.0000490, abs=5e-8)
    np.testing.assert_allclose(c.l, [0.300034, 0.650017, 0.010049, 0.010049], atol=5e-7)
    assert c.b == pytest.approx(1.0 - c.a, abs=1e-15)


def test_boundary_values_and_indifference():
    u = [0.3, 0.65, 0.01, 0.01]
    c = copulacov.UtilityCopula(u, 1.0)
    assert float(c(np.ones(4))) == pytest.approx(1.0, abs=1e-14)
    assert float(c(np.zeros(4))) == pytest.approx(0.0, abs=1e-15)
    for i, ui in enumerate(u):
        w = np.ones(4)
        w[i] = 0.0
        assert float(c(w)) == pytest.approx(ui, abs=1e-12)


def test_batches_have_the_shapes_of_their_inputs():
    c = copulacov.UtilityCopula([0.2, 0.3, 0.1], 2.0)
    rng = np.random.default_rng(1)
    v = rng.uniform(0, 3, size=(7, 3))
    assert c(np.exp(-v)).shape == (7,)
    assert c.goal(v).shape == (7,)
    assert c.goal_weights(v).shape == (7, 3)
    # Each row of a batch equals the single evaluation.
    for row in range(7):
        assert c.goal(v[row]) == pytest.approx(c.goal(v)[row], rel=1e-15)
    with pytest.raises(ValueError):
        c.goal(np.zeros(4))


def test_goal_is_minus_log_of_copula_and_weights_are_its_derivatives():
    c = copulacov.UtilityCopula([0.3, 0.65, 0.01, 0.01], 1.0)
    v = np.array([0.5, 0.2, 0.7, 0.1])
    assert float(c.goal(v)) == pytest.approx(-np.log(float(c(np.exp(-v)))), rel=1e-12)
    h = 1e-6
    numeric = [(float(c.goal(v + h * e)) - float(c.goal(v - h * e))) / (2 * h) for e in np.eye(4)]
    np.testing.assert_allclose(c.goal_weights(v), numeric, rtol=1e-6, atol=1e-9)


def test_epsilon_bound_implies_every_objective_bound():
    # (44): ρ ≤ ε guarantees v_j ≤ ε_j (Definition 4), checked on random samples.
    c = copulacov.UtilityCopula([0.3, 0.65, 0.01, 0.01], 1.0)
    eps_j = np.array([0.5, 1.0, 0.2, 0.3])
    eps = c.epsilon(eps_j)
    rng = np.random.default_rng(7)
    v = rng.exponential(0.3, size=(20000, 4))
    inside = c.goal(v) <= eps
    assert inside.any()
    assert np.all(v[inside] <= eps_j + 1e-12)


@pytest.mark.parametrize(
    "indifference, delta",
    [([0.9, 0.9, 0.9], 1.0), ([1.0, 0.1], 1.0), ([-0.1, 0.2], 1.0), ([0.3, 0.3, 0.3], 0.0)],
)
def test_invalid_parameters_raise_value_error(indifference, delta):
    with pytest.raises(ValueError):
        copulacov.UtilityCopula(indifference, delta)


def test_scenario_error_is_a_value_error():
    assert issubclass(copulacov.ScenarioError, ValueError)
