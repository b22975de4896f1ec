"""The safety layer (docs/safety.md) from Python: its scenario keys, its record, and a hypothesis property
over random scenarios — with the layer on no robot enters an avoidance region."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import copulacov
from copulacov._core import parse_scenario
from copulacov.sweeps import SweepError, load_sweep
from scenario_texts import HEAD_ON_COVERAGE

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper_simulation.toml"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("safety.margin_m=-0.01", "safety.margin_m = -0.01: must be > 0"),
        ("safety.margin_m=0", "safety.margin_m = 0: must be > 0"),
        ("safety.enabled=yes", "safety.enabled = 'yes': expected true or false"),
        ("safety.radius=1", "safety.radius = 1: unknown key; [safety] takes: enabled, margin_m"),
    ],
)
def test_bad_safety_values_are_rejected_naming_file_key_value_and_reason(override, message):
    with pytest.raises(copulacov.ScenarioError) as error:
        copulacov.load_scenario(PAPER, [override])
    assert str(error.value).startswith(f"{PAPER} (--set {override.split('=')[0]})")
    assert message in str(error.value)


def test_safety_is_on_by_default_and_reported():
    scenario = copulacov.load_scenario(PAPER)
    assert scenario.safety is True
    assert scenario.safety_margin_m == 0.001
    assert copulacov.load_scenario(PAPER, {"safety.enabled": False}).safety is False
    r = copulacov.simulate(scenario, t_max=5.0)
    assert r.summary["options"]["safety"] is True
    assert r.summary["safety_interventions"] == int(r.safety_intervened[:-1].sum())
    assert r.safety_intervened.shape == r.poses.shape[:2]


def test_robots_that_only_cover_stop_short_of_each_other():
    on = copulacov.simulate(parse_scenario(HEAD_ON_COVERAGE, "head_on.toml"), t_max=3.0)
    raw = parse_scenario(HEAD_ON_COVERAGE, "head_on.toml", ["safety.enabled=false"])
    off = copulacov.simulate(raw, t_max=3.0)
    assert off.summary["collisions"] >= 1
    assert on.summary["collisions"] == 0
    assert on.summary["safety_interventions"] > 0
    assert on.summary["min_robot_distance"] >= 0.2 + 2 * 0.001 - 1e-12


# Random scenarios: 2–12 robots on a jittered lattice (so the loader accepts the start), 0–4 elliptic
# obstacles, random headings, gains, radii, dt, objective subsets (robots without the avoidance objective
# drive into things). Deterministic (derandomize): the same examples on every run.
OBJECTIVES = ["avoidance", "proximity", "coverage", "global_coverage"]


@st.composite
def scenarios(draw):
    n = draw(st.integers(2, 12))
    cols = math.ceil(math.sqrt(n))
    spacing = 0.8
    side = spacing * (cols + 1)
    dt = draw(st.floats(0.02, 0.2))
    margin = draw(st.floats(1e-4, 5e-3))
    lines = [
        "[simulation]",
        f"dt_s = {dt!r}",
        "stop_at_full_coverage = false",
        "[safety]",
        f"margin_m = {margin!r}",
        "[controller]",
        f'heading_error = "{draw(st.sampled_from(["wrap", "half_turn"]))}"',
        "[domain]",
        "min_m = [0.0, 0.0]",
        f"max_m = [{side!r}, {side!r}]",
        "grid_points = [21, 21]",
    ]
    for i in range(n):
        chosen = draw(st.lists(st.sampled_from(OBJECTIVES), min_size=1, max_size=4, unique=True))
        u = [0.0] if len(chosen) == 1 else [draw(st.floats(0.001, 0.9 / len(chosen))) for _ in chosen]
        r = draw(st.floats(0.05, 0.3))
        x = spacing * (1 + i % cols) + draw(st.floats(-0.1, 0.1))
        y = spacing * (1 + i // cols) + draw(st.floats(-0.1, 0.1))
        lines += [
            "[[robots]]",
            f"position_m = [{x!r}, {y!r}]",
            f"heading_rad = {draw(st.floats(0.0, 2 * math.pi))!r}",
            f"objectives = {json.dumps(chosen)}",
            f"indifference = {u!r}",
            f"speed_gain_mps = {draw(st.floats(0.2, 2.0))!r}",
            f"turn_gain_radps = {draw(st.floats(0.5, 3.0))!r}",
            f"avoidance_radius_m = {r!r}",
            f"detection_radius_m = {r + draw(st.floats(0.02, 0.6))!r}",
            f"communication_radius_m = {draw(st.floats(0.3, 3.0))!r}",
        ]
    for _ in range(draw(st.integers(0, 4))):
        r = draw(st.floats(0.05, 0.3))
        a, c = draw(st.floats(0.3, 2.0)), draw(st.floats(0.3, 2.0))
        b = draw(st.floats(-0.25, 0.25)) * math.sqrt(a * c)
        lines += [
            "[[obstacles]]",
            f"position_m = [{draw(st.floats(0.0, side))!r}, {draw(st.floats(0.0, side))!r}]",
            f"avoidance_radius_m = {r!r}",
            f"detection_radius_m = {r + draw(st.floats(0.02, 0.6))!r}",
            f"weight_matrix = [[{a!r}, {b!r}], [{b!r}, {c!r}]]",
        ]
    return "\n".join(lines) + "\n"


@settings(max_examples=100, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_no_avoidance_region_is_entered_with_the_layer_on(text):
    try:
        scenario = parse_scenario(text, "random.toml")
    except copulacov.ScenarioError:
        assume(False)  # an obstacle drawn over a robot's start, or an unsolvable copula (16)
    r = copulacov.simulate(scenario, t_max=150 * scenario.dt_s)
    entries = (r.entries_time, r.entries_robot, r.entries_other, r.entries_distance)
    assert r.summary["collisions"] == 0, entries
    # The recorded distances agree: every sampled pair distance beyond the larger radius of the pair.
    radii = np.array([robot.avoidance_radius_m for robot in scenario.robots])
    pair_r = np.maximum(radii[r.robot_pairs[:, 0]], radii[r.robot_pairs[:, 1]])
    assert np.all(r.robot_distances > pair_r)


def test_sweep_set_applies_to_every_run_and_is_validated():
    sweep = load_sweep(ROOT / "sweeps" / "paper_table3.toml", ["safety.enabled=false"])
    assert len(sweep.runs) == 240
    assert all(spec.overrides["safety.enabled"] is False for spec in sweep.runs)
    with pytest.raises(SweepError, match=r"safety\.margin_m = -1: must be > 0"):
        load_sweep(ROOT / "sweeps" / "paper_table3.toml", ["safety.margin_m=-1"])
    with pytest.raises(SweepError, match="expected KEY=VALUE"):
        load_sweep(ROOT / "sweeps" / "paper_table3.toml", ["safety.enabled"])
