"""copulacov.ScenarioSpec: scenarios as Python objects. The C++ loader is the judge throughout: a spec read from a
file builds into the scenario the loader reads from that file, an edit builds into what the loader makes of the
same edit written as an override or as TOML text, and a bad value is refused with the loader's own message."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import copulacov
from copulacov import Obstacle, Robot, ScenarioError, ScenarioSpec, load_scenario
from copulacov._core import parse_scenario
from copulacov.scenario import toml_module
from copulacov.scenario_spec import UnknownKeyError
from scenario_texts import SCENARIOS

SCENARIO_FILES = sorted(SCENARIOS.glob("*.toml"))
PAPER = SCENARIOS / "paper_simulation.toml"
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None)


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=[p.stem for p in SCENARIO_FILES])
def test_every_shipped_scenario_builds_into_what_the_loader_reads(path):
    spec = ScenarioSpec.from_toml(path)
    assert spec.build().to_toml() == load_scenario(path).to_toml()
    # Its own text reads back into the same spec, and the same scenario.
    again = ScenarioSpec.from_text(spec.to_toml(), source=str(path))
    assert again == spec
    assert again.build().to_toml() == load_scenario(path).to_toml()
    assert spec.to_dict() == toml_module().loads(path.read_text())


def test_overrides_are_those_of_load_scenario():
    overrides = ["robots[1].heading_rad=2.3", "simulation.map_sharing=all", 'controller.progress="reach"']
    spec = ScenarioSpec.from_toml(PAPER, overrides)
    assert spec.build().to_toml() == load_scenario(PAPER, overrides).to_toml()
    mapping = {"simulation.t_max_s": 100, "robot_defaults.delta": 2.0}
    assert ScenarioSpec.from_toml(PAPER, mapping).build().to_toml() == load_scenario(PAPER, mapping).to_toml()


@pytest.mark.parametrize(
    "key, value",
    [
        ("controller.heading_error", "half_turn"),
        ("simulation.dt_s", 0.05),
        ("safety.enabled", False),
        ("robots[2].position_m", [9.5, 9.25]),
        ("obstacle_defaults.weight_matrix", [[1.0, 0.0], [0.0, 1.0]]),
        ("uncertainty.profile", "optitrack_lab"),
        ("name", "edited"),
    ],
)
def test_an_attribute_edit_builds_into_the_same_edit_as_an_override(key, value):
    spec = ScenarioSpec.from_toml(PAPER)
    table, _, name = key.rpartition(".")
    if not table:
        setattr(spec, name, value)
    elif table.startswith("robots["):
        setattr(spec.robots[int(table[len("robots[") : -1])], name, value)
    else:
        setattr(getattr(spec, table), name, value)
    assert spec.build().to_toml() == load_scenario(PAPER, {key: value}).to_toml()


@pytest.mark.parametrize("how", ["copy", "deepcopy", "pickle"])
def test_an_edit_of_a_copy_leaves_the_original(how):
    import copy as copy_module
    import pickle

    spec = ScenarioSpec.from_toml(PAPER)
    copy = {
        "copy": spec.copy,
        "deepcopy": lambda: copy_module.deepcopy(spec),
        "pickle": lambda: pickle.loads(pickle.dumps(spec)),
    }[how]()
    assert copy == spec and copy.source == spec.source
    copy.robots.append({"position_m": [1.0, 1.0], "heading_rad": 0.0})
    assert isinstance(copy.robots[-1], Robot)
    del copy.robots[-1]
    copy.controller.heading_error = "literal"
    copy.robots[0].heading_rad = 0.0
    del copy.robots[2]
    assert spec.controller.heading_error == "wrap"
    assert spec.robots[0].heading_rad == 2.356194490192345
    assert len(spec.robots) == 3 and len(copy.robots) == 2
    assert spec.build().to_toml() == load_scenario(PAPER).to_toml()


APPENDED = '\n[[robots]]\nname = "robot4"\nposition_m = [1.0, 2.0]\nheading_rad = 0.3\n'


def test_an_appended_robot_is_one_more_entry_taking_robot_defaults():
    spec = ScenarioSpec.from_toml(PAPER)
    spec.robots.append(Robot(name="robot4", position_m=(1, 2), heading_rad=0.3))
    expected = parse_scenario(PAPER.read_text() + APPENDED, str(PAPER))
    built = spec.build()
    assert built.to_toml() == expected.to_toml()
    assert [r.name for r in built.robots] == ["robot1", "robot2", "robot3", "robot4"]
    assert built.robots[3].communication_radius_m == 8.0  # the file's [robot_defaults], not the entry's


def test_mappings_become_entries():
    spec = ScenarioSpec.from_toml(PAPER)
    spec.robots.append({"name": "robot4", "position_m": [1.0, 2.0], "heading_rad": 0.3})
    assert isinstance(spec.robots[-1], Robot)
    assert spec.build().to_toml() == parse_scenario(PAPER.read_text() + APPENDED, str(PAPER)).to_toml()
    spec.robots = [{"position_m": [2.0, 2.0], "heading_rad": 0.0}, Robot(position_m=[6.0, 6.0], heading_rad=1.0)]
    spec.robots[1] = {"position_m": [7.0, 7.0], "heading_rad": 1.0}
    spec.obstacles.insert(0, {"position_m": [5.0, 5.0]})
    assert all(isinstance(r, Robot) for r in spec.robots) and isinstance(spec.obstacles[0], Obstacle)
    built = spec.build()
    assert [list(r.position_m) for r in built.robots] == [[2.0, 2.0], [7.0, 7.0]]
    assert [list(o.position_m) for o in built.obstacles] == [[5.0, 5.0], [3.0, 5.0], [7.0, 2.0]]
    with pytest.raises(ScenarioError, match="not a Robot or a mapping"):
        spec.robots.append("robot5")


def test_a_deleted_robot_is_gone_from_the_scenario():
    spec = ScenarioSpec.from_toml(PAPER)
    del spec.robots[1]
    assert [r.name for r in spec.build().robots] == ["robot1", "robot3"]


def test_numpy_values_are_taken_as_plain_numbers_and_lists():
    spec = ScenarioSpec.from_toml(PAPER)
    spec.domain.grid_points = np.array([51, 51], dtype=np.int64)
    spec.robots[0].position_m = np.array([7.5, 9.5])
    spec.robots[0].heading_rad = np.float64(1.25)
    spec.robot_defaults.weight_matrix = np.array([[2.0, 0.0], [0.0, 1.0]])
    spec.simulation.stop_at_full_coverage = np.bool_(False)
    spec.uncertainty.seed = np.int64(7)
    text = spec.to_toml()
    document = toml_module().loads(text)
    assert document["domain"]["grid_points"] == [51, 51]
    assert document["robots"][0]["position_m"] == [7.5, 9.5]
    built = spec.build()
    assert tuple(built.domain.grid_shape) == (51, 51)
    assert list(built.robots[0].position_m) == [7.5, 9.5] and built.robots[0].heading_rad == 1.25
    np.testing.assert_array_equal(built.robots[1].weight_matrix, [[2.0, 0.0], [0.0, 1.0]])
    assert built.stop_at_full_coverage is False and built.uncertainty.seed == 7
    with pytest.raises(ScenarioError, match=r"robots\[\]\.heading_rad = .*object is not a scenario value"):
        spec.robots[0].heading_rad = object()


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6), st.floats(0.0, 4.0))
@SETTINGS
def test_floats_round_trip_exactly(heading_rad, x_m):
    spec = ScenarioSpec.from_toml(PAPER)
    spec.robots[0].heading_rad = heading_rad
    spec.robots[0].position_m = (x_m, 9.0)
    again = ScenarioSpec.from_text(spec.to_toml())
    assert again.robots[0].heading_rad == heading_rad and again.robots[0].position_m == [x_m, 9.0]
    built = spec.build()
    assert built.robots[0].heading_rad == heading_rad and built.robots[0].position_m[0] == x_m


def test_unset_keys_read_none_and_resolve_as_in_toml():
    spec = ScenarioSpec.from_toml(PAPER)
    robot = spec.robots[0]
    assert robot.delta is None and robot.sensing_peak is None and spec.simulation.record_robot_maps is None
    spec.robot_defaults.delta = 2.0
    assert spec.entry_value(robot, "delta") == 2.0
    assert spec.entry_value(robot, "sensing_peak") == 1.0  # the loader's default: no table sets it
    assert spec.build().robots[0].delta == 2.0
    robot.delta = 3.0
    assert spec.entry_value(robot, "delta") == 3.0 and spec.build().robots[0].delta == 3.0
    robot.delta = None  # unset again: [robot_defaults] applies
    assert "delta" not in robot.to_dict() and spec.build().robots[0].delta == 2.0
    del spec.robot_defaults.delta
    assert spec.build().robots[0].delta == 1.0
    assert "record_robot_maps" not in spec.to_toml()


def test_an_unknown_key_is_refused_naming_it_and_the_nearest():
    spec = ScenarioSpec.from_toml(PAPER)
    with pytest.raises(UnknownKeyError) as error:
        spec.simulation.dtt = 0.1
    message = str(error.value)
    assert "simulation.dtt" in message and "did you mean dt_s?" in message and "\n" not in message
    assert isinstance(error.value, AttributeError) and isinstance(error.value, ScenarioError)
    with pytest.raises(UnknownKeyError, match=r"robots\[\]\.headng_rad: unknown key; did you mean heading_rad\?"):
        _ = spec.robots[0].headng_rad
    with pytest.raises(UnknownKeyError, match="controler: unknown key; did you mean controller"):
        spec.controler.heading_error = "wrap"
    assert not hasattr(spec, "controler") and hasattr(spec, "controller")
    with pytest.raises(UnknownKeyError, match=r"inline\.toml: robot: unknown key; did you mean robots\?"):
        ScenarioSpec.from_dict({"robot": [{"position_m": [1, 1]}]}, source="inline.toml")
    with pytest.raises(UnknownKeyError, match=r"inline\.toml: robots\[1\]\.headin_rad: unknown key"):
        ScenarioSpec.from_text("[[robots]]\nheading_rad = 0.0\n[[robots]]\nheadin_rad = 0.0\n", source="inline.toml")
    with pytest.raises(UnknownKeyError, match=r"robots\[\]\.postion_m: unknown key; did you mean position_m\?"):
        Robot(postion_m=(1, 2))
    with pytest.raises(UnknownKeyError, match=r"paper_simulation\.toml: domain\.gridpoints: unknown key"):
        ScenarioSpec.from_toml(PAPER, ["domain.gridpoints=[11, 11]"])


# The spec's message for a bad value is the loader's for a file holding the spec's text, without that file's line
# number (a line of text the user never saw).
BAD_VALUES = [
    ("simulation", "dt_s", -1.0, "must be in [1e-06, 10]"),
    ("controller", "heading_error", "sideways", "wrap, half_turn, literal"),
    ("safety", "margin_m", 0.0, "> 0"),
    ("simulation", "t_max_s", "long", "expected a number"),
]


@pytest.mark.parametrize("table, key, value, why", BAD_VALUES, ids=[f"{b[0]}.{b[1]}" for b in BAD_VALUES])
def test_a_bad_value_is_refused_with_the_loaders_message(table, key, value, why, tmp_path):
    path = tmp_path / "edited.toml"
    spec = ScenarioSpec.from_toml(PAPER)
    spec.source = str(path)
    setattr(getattr(spec, table), key, value)
    path.write_text(spec.to_toml())
    with pytest.raises(ScenarioError) as loader_error:
        load_scenario(path)
    location, rest = str(loader_error.value).split(": ", 1)
    assert location.startswith(f"{path}:")  # the file and its line
    with pytest.raises(ScenarioError) as spec_error:
        spec.validate()
    assert str(spec_error.value) == f"{path}: {rest}"
    assert f"{table}.{key} = " in rest and why in rest
    with pytest.raises(ScenarioError):
        copulacov.simulate(spec, t_max=1.0)


def test_a_missing_file_and_bad_toml_are_one_line_errors(tmp_path):
    with pytest.raises(ScenarioError, match=r"nothere\.toml: cannot read the scenario"):
        ScenarioSpec.from_toml(tmp_path / "nothere.toml")
    with pytest.raises(ScenarioError, match=r"bad\.toml:1: not valid TOML"):
        ScenarioSpec.from_text("x = [1,", source="bad.toml")
    with pytest.raises(ScenarioError, match="safety = 3: expected a table"):
        ScenarioSpec.from_dict({"safety": 3})


def test_simulate_takes_a_spec(small_scenario_path):
    spec = ScenarioSpec.from_toml(small_scenario_path)
    spec.controller.heading_error = "half_turn"
    from_spec = copulacov.simulate(spec, t_max=3.0)
    from_scenario = copulacov.simulate(load_scenario(small_scenario_path, ["controller.heading_error=half_turn"]), 3.0)
    assert from_spec.scenario.to_toml() == from_scenario.scenario.to_toml()
    np.testing.assert_array_equal(from_spec.poses, from_scenario.poses)
    assert math.isfinite(from_spec.poses[-1, 0, 0])


def test_repr_and_docs_name_the_keys():
    spec = ScenarioSpec.from_toml(PAPER)
    assert repr(spec) == f"<ScenarioSpec 'paper_simulation' from {PAPER}: 3 robots, 2 obstacles>"
    assert repr(spec.robots[0]) == "Robot(name='robot1', position_m=[8.0, 10.0], heading_rad=2.356194490192345)"
    assert "``heading_rad``" in (Robot.__doc__ or "") and "``dt_s``" in (type(spec.simulation).__doc__ or "")
    assert "dt_s" in dir(spec.simulation) and "robots" in dir(spec)


# ----------------------------------------------------------------------------------------------------------
# copulacov.placement


def _positions(entries) -> list[list[float]]:
    return [list(e.position_m) for e in entries]


def test_placement_is_seeded():
    def placed(seed: int):
        spec = ScenarioSpec.from_toml(PAPER)
        robots = copulacov.placement.random_robots(spec, 6, seed=seed)
        obstacles = copulacov.placement.random_obstacles(spec, 3, seed=seed + 1)
        return spec, robots, obstacles

    spec, robots, obstacles = placed(11)
    again_spec, again_robots, again_obstacles = placed(11)
    assert _positions(robots) == _positions(again_robots) and _positions(obstacles) == _positions(again_obstacles)
    assert [r.heading_rad for r in robots] == [r.heading_rad for r in again_robots]
    assert spec.to_toml() == again_spec.to_toml()
    assert _positions(placed(12)[1]) != _positions(robots)
    # Appended after the file's own entries, which stay as they were.
    assert spec.robots[3:] == robots and spec.obstacles[2:] == obstacles and len(spec.robots) == 9
    assert spec.robots[:3] == ScenarioSpec.from_toml(PAPER).robots


def _weighted(d: np.ndarray, weight: np.ndarray) -> float:
    return float(np.sqrt(d @ weight @ d))


@given(st.integers(0, 2**32), st.integers(1, 25), st.integers(0, 6), st.floats(0.0, 0.5))
@SETTINGS
def test_placed_robots_and_obstacles_keep_their_clearances(seed, robots, obstacles, clearance_m):
    spec = ScenarioSpec.from_toml(PAPER)
    copulacov.placement.random_obstacles(spec, obstacles, seed=seed, clearance_m=clearance_m)
    copulacov.placement.random_robots(spec, robots, seed=seed, clearance_m=clearance_m, heading=0.5)
    built = spec.build()  # the loader accepts every start
    lo, hi = np.asarray(built.domain.min_m), np.asarray(built.domain.max_m)
    placed = built.robots[3:]
    assert len(placed) == robots and all(r.heading_rad == 0.5 for r in placed)
    for i, a in enumerate(built.robots):
        x = np.asarray(a.position_m)
        if i >= 3:
            assert np.all(x >= lo + a.avoidance_radius_m) and np.all(x <= hi - a.avoidance_radius_m)
        for b in built.robots[i + 1 :]:
            if i >= 3 or b in placed:
                limit = max(a.avoidance_radius_m, b.avoidance_radius_m) + clearance_m
                assert np.linalg.norm(x - np.asarray(b.position_m)) > limit
        for k, o in enumerate(built.obstacles):
            if i >= 3 or k >= 2:
                d = x - np.asarray(o.position_m)
                assert _weighted(d, np.asarray(o.weight_matrix)) > o.avoidance_radius_m + clearance_m
    for k, o in enumerate(built.obstacles[2:], start=2):
        assert np.all(np.asarray(o.position_m) >= lo) and np.all(np.asarray(o.position_m) <= hi)
        for other in built.obstacles[:k]:
            # P = diag(1, 0.5): a region's largest extent is r / sqrt(0.5).
            extents = (o.avoidance_radius_m + other.avoidance_radius_m) / np.sqrt(0.5)
            assert np.linalg.norm(np.asarray(o.position_m) - np.asarray(other.position_m)) > extents + clearance_m


def test_placement_that_cannot_fit_is_refused_and_changes_nothing():
    spec = ScenarioSpec.from_toml(PAPER)
    spec.domain.min_m, spec.domain.max_m, spec.domain.grid_points = [0.0, 0.0], [1.0, 1.0], [11, 11]
    spec.domain.d_max_m, spec.domain.centroid_m = 1.0, [0.5, 0.5]
    spec.robots, spec.obstacles = [], []
    before = spec.to_toml()
    with pytest.raises(ScenarioError) as error:
        copulacov.placement.random_robots(spec, 40, seed=1, clearance_m=0.05, max_tries=200)
    message = str(error.value)
    assert "\n" not in message and "random_robots" in message and "no free position after 200 draws" in message
    assert spec.to_toml() == before
    with pytest.raises(ScenarioError, match="random_obstacles: obstacle 2 of 2 finds no free position"):
        copulacov.placement.random_obstacles(spec, 2, seed=1, clearance_m=1.0, max_tries=50)
    assert spec.to_toml() == before


def test_placement_reads_the_radii_of_the_spec():
    spec = ScenarioSpec.from_toml(PAPER)
    del spec.robot_defaults.avoidance_radius_m
    with pytest.raises(ScenarioError, match=r"robots\[0\]\.avoidance_radius_m is set neither by the entry nor in "):
        copulacov.placement.random_robots(spec, 1, seed=0)
    for existing in spec.robots:
        existing.avoidance_radius_m = 0.1
    with pytest.raises(ScenarioError, match=r"robots\[3\]\.avoidance_radius_m .*; set random_robots\(\.\.\., avoid"):
        copulacov.placement.random_robots(spec, 1, seed=0)
    # Given for the new robots only, as a key of each.
    (robot,) = copulacov.placement.random_robots(spec, 1, seed=0, avoidance_radius_m=0.5, name="big")
    assert robot.avoidance_radius_m == 0.5 and robot.name == "big"
    for other in spec.robots[:3]:
        assert np.linalg.norm(np.subtract(robot.position_m, other.position_m)) > 0.5
    with pytest.raises(ScenarioError, match=r"n = -1: must be a whole number"):
        copulacov.placement.random_obstacles(spec, -1, seed=0)


def test_a_scenario_built_from_nothing():
    spec = ScenarioSpec(source="team.py")
    spec.name = "random_team"
    spec.domain = {"min_m": [0.0, 0.0], "max_m": [6.0, 4.0], "grid_points": [61, 41]}
    spec.robot_defaults.update(
        {"indifference": [0.3, 0.65, 0.01, 0.01], "detection_radius_m": 0.6, "communication_radius_m": 3.0}
    )
    copulacov.placement.random_obstacles(spec, 2, seed=5, avoidance_radius_m=0.2, detection_radius_m=0.5)
    copulacov.placement.random_robots(spec, 4, seed=5, avoidance_radius_m=0.1)
    with pytest.raises(ScenarioError, match=r"^team\.py: "):
        ScenarioSpec(source="team.py").validate()  # no [domain], no robots: the loader's refusal, naming the spec
    built = spec.build()
    assert (built.name, len(built.robots), len(built.obstacles)) == ("random_team", 4, 2)
    assert built.to_toml() == parse_scenario(spec.to_toml(), "team.py").to_toml()
    result = copulacov.simulate(spec, t_max=2.0)
    assert result.poses.shape[1:] == (4, 3)


def test_a_sweep_takes_a_spec(tmp_path):
    spec = ScenarioSpec.from_toml(PAPER)
    spec.robots[0].heading_rad = 2.0
    copulacov.sweep(spec, trials=[{}], t_max_s=2.0, workers=1, progress=False, out=tmp_path / "sweep")
    (run_file,) = sorted((tmp_path / "sweep" / "runs").glob("trial-*/run-*.json"))
    record = json.loads(run_file.read_text())
    expected = load_scenario(PAPER, {"robots[0].heading_rad": 2.0, "simulation.t_max_s": 2.0}).to_toml()
    assert record["scenario"] == expected
