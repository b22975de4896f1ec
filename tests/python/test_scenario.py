"""Loading, overriding and rejecting scenarios (the schema lives in the C++ loader)."""

from pathlib import Path

import numpy as np
import pytest

import copulacov
from scenario_texts import SCENARIOS, SMALL_SCENARIO


@pytest.mark.parametrize("name", ["paper_simulation", "experiment1", "experiment2"])
def test_shipped_scenarios_load(name):
    s = copulacov.load_scenario(SCENARIOS / f"{name}.toml")
    assert s.name == name
    assert len(s.robots) in (3, 4)
    assert len(s.obstacles) == 2


def test_paper_scenario_matches_tables_1_and_2():
    s = copulacov.load_scenario(SCENARIOS / "paper_simulation.toml")
    assert s.domain.grid_shape == (101, 101)
    assert s.domain.grid_spacing == pytest.approx(0.1)
    assert [tuple(r.position_m) for r in s.robots] == [(8, 10), (10, 8), (10, 10)]
    assert all(r.heading_rad == pytest.approx(3 * np.pi / 4) for r in s.robots)
    assert all(r.indifference == [0.3, 0.65, 0.01, 0.01] for r in s.robots)
    np.testing.assert_allclose(s.obstacles[0].weight_matrix, np.diag([1.0, 0.5]))
    assert s.domain.d_max_m == pytest.approx(10 * np.sqrt(2))


def test_experiment_grid_is_160_by_160_with_the_papers_cell_area():
    s = copulacov.load_scenario(SCENARIOS / "experiment1.toml")
    assert s.domain.grid_shape == (160, 160)
    assert s.domain.grid_spacing**2 == pytest.approx(0.00079, rel=0.02)


def test_overrides_as_mapping_and_as_strings(small_scenario_path):
    s = copulacov.load_scenario(
        small_scenario_path, {"robots[1].heading_rad": 1.25, "controller.heading_error": "half_turn"}
    )
    assert s.robots[1].heading_rad == 1.25
    assert s.heading_error == "half_turn"
    s = copulacov.load_scenario(small_scenario_path, ["simulation.dt_s=0.05", "controller.nearest_uncovered=euclidean"])
    assert s.dt_s == 0.05
    assert s.nearest_uncovered == "euclidean"


def test_heterogeneous_robots(tmp_path):
    text = SMALL_SCENARIO.replace(
        "[[robots]]\nposition_m = [2.0, 3.0]",
        '[[robots]]\nobjectives = ["avoidance", "coverage"]\nindifference = [0.2, 0.1]\n'
        "sensing_radius_m = 0.5\nspeed_gain_mps = 0.3\nposition_m = [2.0, 3.0]",
    )
    path = tmp_path / "hetero.toml"
    path.write_text(text)
    s = copulacov.load_scenario(path)
    assert s.robots[2].objectives == ["avoidance", "coverage"]
    assert s.robots[2].sensing_radius_m == 0.5
    assert s.robots[0].objectives == ["avoidance", "proximity", "coverage", "global_coverage"]
    result = copulacov.simulate(s, t_max=5.0)
    assert np.all(np.isnan(result.values[:, 2, 1]))  # robot 3 has no proximity objective
    assert np.all(np.abs(result.controls[:, 2, 0]) <= 0.3 + 1e-12)


BAD_CASES = [
    ("[simulation]\ndt_s = 0.1", "[simulation]\ndt_s = 0.1\nstep = 3", "simulation.step", "unknown key"),
    ("dt_s = 0.1", "dt_s = -0.1", "simulation.dt_s", "must be in [1e-06, 10]"),
    ("dt_s = 0.1", 'dt_s = "fast"', "simulation.dt_s", "expected a number"),
    (
        "avoidance_radius_m = 0.1\ndetection_radius_m = 0.6",
        "avoidance_radius_m = -0.1\ndetection_radius_m = 0.6",
        "robot_defaults.avoidance_radius_m",
        "must be in (0, 10000000]",
    ),
    (
        "avoidance_radius_m = 0.1\ndetection_radius_m = 0.6",
        "avoidance_radius_m = 0.7\ndetection_radius_m = 0.6",
        "detection_radius_m",
        "greater than",
    ),
    (
        "indifference = [0.3, 0.65, 0.01, 0.01]",
        "indifference = [0.9, 0.9, 0.9, 0.9]\ndelta = 1.0",
        "robot_defaults.indifference",
        "(16)",
    ),
    (
        "indifference = [0.3, 0.65, 0.01, 0.01]",
        "indifference = [0.3, 0.65, 0.01, 0.01]\ndelta = 0.0",
        "robot_defaults.delta",
        "delta",
    ),
    ("position_m = [3.0, 1.0]", "position_m = [1.05, 1.0]", "robots[1].position_m", "avoidance region"),
    ("position_m = [2.0, 3.0]", "position_m = [2.0, 2.05]", "robots[2].position_m", "obstacles[0]"),
    ("grid_points = [41, 41]", "grid_points = [50001, 50001]", "domain.grid_points", "at most 2e9"),
    ("grid_points = [41, 41]", "grid_points = [41, 30]", "domain.grid_points", "square cells"),
    ("[simulation]", '[controller]\nheading_error = "sideways"\n[simulation]', "controller.heading_error", "wrap"),
    ("[simulation]", '[controller]\nproximity_sum = "fast"\n[simulation]', "controller.proximity_sum", "moments"),
]


@pytest.mark.parametrize("old, new, key, why", BAD_CASES)
def test_bad_scenarios_are_rejected_with_key_and_reason(tmp_path, old, new, key, why):
    assert old in SMALL_SCENARIO
    path = tmp_path / "bad.toml"
    path.write_text(SMALL_SCENARIO.replace(old, new, 1))
    with pytest.raises(copulacov.ScenarioError) as info:
        copulacov.load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    assert key in message
    assert why in message
    assert "\n" not in message


def test_unknown_key_lists_the_known_keys(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SMALL_SCENARIO.replace("[domain]", "[domain]\nspacing = 0.1"))
    with pytest.raises(ValueError, match="takes: min_m, max_m, grid_points, spacing_m"):
        copulacov.load_scenario(path)


def test_empty_robot_list_missing_file_and_invalid_toml(tmp_path):
    path = tmp_path / "norobots.toml"
    path.write_text(SMALL_SCENARIO.split("[[robots]]")[0])
    with pytest.raises(copulacov.ScenarioError, match="robots"):
        copulacov.load_scenario(path)
    with pytest.raises(copulacov.ScenarioError, match="cannot read"):
        copulacov.load_scenario(tmp_path / "missing.toml")
    path.write_text("name = \n")
    with pytest.raises(copulacov.ScenarioError, match="not valid TOML"):
        copulacov.load_scenario(path)


def test_bad_override_is_rejected(small_scenario_path):
    # An override edits an entry that exists; the message says how to change the number of entries.
    with pytest.raises(copulacov.ScenarioError, match=r"robots has 3 entries \(indices 0 to 2\).*set the whole list"):
        copulacov.load_scenario(small_scenario_path, ["robots[7].heading_rad=1"])
    with pytest.raises(copulacov.ScenarioError, match="--set simulation.dt_s"):
        copulacov.load_scenario(small_scenario_path, ["simulation.dt_s=0"])
    with pytest.raises(copulacov.ScenarioError, match="key=value"):
        copulacov.load_scenario(small_scenario_path, ["simulation.dt_s"])


def test_overrides_take_numpy_values(small_scenario_path):
    s = copulacov.load_scenario(
        small_scenario_path,
        {
            "robots[0].heading_rad": np.float64(2.3),
            "robots[1].position_m": np.array([2.5, 1.5]),
            "simulation.t_max_s": np.int64(40),
            "robot_defaults.indifference": np.array([0.2, 0.6, 0.01, 0.01], dtype=np.float32),
        },
    )
    assert s.robots[0].heading_rad == 2.3 and list(s.robots[1].position_m) == [2.5, 1.5] and s.t_max_s == 40.0
    assert s.robots[2].indifference == pytest.approx([0.2, 0.6, 0.01, 0.01], rel=1e-7)  # float32's own values


def test_an_override_with_a_list_of_dicts_sets_the_whole_list(small_scenario_path):
    robots = [{"position_m": [1.0, 1.0], "heading_rad": 0.0}, {"position_m": np.array([3.0, 1.0]), "heading_rad": 1.5}]
    s = copulacov.load_scenario(small_scenario_path, {"robots": robots})
    assert [list(r.position_m) for r in s.robots] == [[1.0, 1.0], [3.0, 1.0]]
    assert s.robots[1].heading_rad == 1.5
    base = copulacov.load_scenario(small_scenario_path)
    assert s.robots[1].delta == base.robots[0].delta  # the other keys still come from [robot_defaults]


def test_scenario_files_are_commented():
    for path in Path(SCENARIOS).glob("*.toml"):
        assert path.read_text().count("#") > 10, path


def test_every_option_name_loads_and_reads_back_as_itself():
    """copulacov._core.option_names() is the loader's own table (option_names.hpp): each name of each enumerated
    option, set in a scenario, is what the Scenario reports for it."""
    from copulacov._core import option_names

    names = option_names()
    assert names["controller.heading_error"] == ["wrap", "half_turn", "literal"]
    assert names["robots[].objectives"] == ["avoidance", "proximity", "coverage", "global_coverage"]
    path = Path(__file__).resolve().parents[2] / "scenarios" / "paper_simulation.toml"
    for key, values in names.items():
        if key.startswith("robots[]"):
            continue
        for name in values:
            scenario = copulacov.load_scenario(path, {key: name})
            owner = scenario.uncertainty if key.startswith("uncertainty.") else scenario
            assert getattr(owner, key.split(".")[1]) == name, (key, name)
        with pytest.raises(ValueError, match="choose one of " + ", ".join(values)):
            copulacov.load_scenario(path, {key: "no_such_name"})


def test_maps_beyond_this_machines_memory_are_a_warning_and_a_stated_limit_a_refusal(tmp_path):
    """1000 robots on 3001 x 3001 points may need about 67 GiB of coverage maps: the scenario loads on any
    machine, scenario_warnings says it exceeds this one, and simulation.memory_limit_gib refuses it everywhere."""
    import os

    from copulacov.scenario import scenario_warnings

    robots = "".join(
        f"[[robots]]\nposition_m = [{1.0 + 0.29 * k:.2f}, 150.0]\nheading_rad = 0.0\n" for k in range(1000)
    )
    path = tmp_path / "huge.toml"
    path.write_text(
        "[domain]\nmin_m = [0.0, 0.0]\nmax_m = [300.0, 300.0]\nspacing_m = 0.1\n"
        "[robot_defaults]\nindifference = [0.01, 0.97, 0.001, 0.01]\ndelta = 1.0\nspeed_gain_mps = 0.5\n"
        "turn_gain_radps = 2.0\nsensing_radius_m = 0.6\nsensing_peak = 100.0\navoidance_radius_m = 0.1\n"
        "detection_radius_m = 0.2\ncommunication_radius_m = 1.5\n" + robots
    )
    scenario = copulacov.load_scenario(path)
    assert scenario.memory_limit_gib is None
    memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    warnings = [w for w in scenario_warnings(scenario) if "coverage maps" in w]
    if 0.8 * memory < 67 * 2**30:  # every machine of this project's kinds (24 GiB)
        assert len(warnings) == 1 and "1000 robots on 3001 x 3001 points may need 67" in warnings[0], warnings
    with pytest.raises(ValueError, match=r"simulation\.memory_limit_gib.*is 8 GiB.*may need 67"):
        copulacov.load_scenario(path, {"simulation.memory_limit_gib": 8})
    assert copulacov.load_scenario(path, {"simulation.memory_limit_gib": 100}).memory_limit_gib == 100.0
    small = copulacov.load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "paper_simulation.toml")
    assert not [w for w in scenario_warnings(small) if "coverage maps" in w]
