"""Result.to_dataframe (tidy: time_s, robot, quantity, value) and Result.to_xarray: the record's arrays, reshaped.
pandas and xarray are installed by tools/setup.sh --dev; their absence is tested by hiding them."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import copulacov
from copulacov._core import parse_scenario
from scenario_texts import SMALL_SCENARIO

ROBOTS, OBSTACLES = 3, 1  # SMALL_SCENARIO's
TEAM_WIDE = {"covered_fraction", "sensed_covered_fraction", "connected", "all_within_range"}
PER_ROBOT = {
    "x_m",
    "y_m",
    "heading_rad",
    "control_v",
    "control_w",
    "safety_intervened",
    "value[avoidance]",
    "value[proximity]",
    "value[coverage]",
    "value[global_coverage]",
    "goal",
    "nearest_uncovered_x_m",
    "nearest_uncovered_y_m",
    "coverage_error",
    "nearest_robot_distance",
    "obstacle_distance[0]",
}


@pytest.fixture(scope="module")
def result() -> copulacov.Result:
    return copulacov.simulate(parse_scenario(SMALL_SCENARIO, "small.toml"), 2.0)


@pytest.fixture(scope="module")
def frame(result):
    return result.to_dataframe()


def _series(frame, quantity: str, robot: int) -> np.ndarray:
    rows = frame[(frame["quantity"] == quantity) & (frame["robot"] == robot)]
    return rows["value"].to_numpy()


def test_columns_and_shape(result, frame):
    assert list(frame.columns) == ["time_s", "robot", "quantity", "value"]
    assert frame["robot"].dtype.kind == "i" and frame["value"].dtype == np.float64
    samples = len(result.t)
    assert samples == 21
    # Each robot's distance to each other robot, besides the team-wide and per-robot quantities.
    series = len(TEAM_WIDE) + ROBOTS * len(PER_ROBOT) + ROBOTS * (ROBOTS - 1)
    assert len(frame) == samples * series
    assert set(frame.loc[frame["robot"] == -1, "quantity"]) == TEAM_WIDE
    robot_distances = {f"robot_distance[{j}]" for j in range(ROBOTS)}
    assert set(frame.loc[frame["robot"] >= 0, "quantity"]) == PER_ROBOT | robot_distances
    assert sorted(set(frame["robot"])) == [-1, 0, 1, 2]
    for (quantity, robot), rows in frame.groupby(["quantity", "robot"]):
        assert np.array_equal(rows["time_s"].to_numpy(), result.t), (quantity, robot)


def test_values_are_the_arrays(result, frame):
    for i in range(ROBOTS):
        assert np.array_equal(_series(frame, "x_m", i), result.poses[:, i, 0])
        assert np.array_equal(_series(frame, "y_m", i), result.poses[:, i, 1])
        assert np.array_equal(_series(frame, "heading_rad", i), result.poses[:, i, 2])
        assert np.array_equal(_series(frame, "control_v", i), result.controls[:, i, 0])
        assert np.array_equal(_series(frame, "control_w", i), result.controls[:, i, 1])
        assert np.array_equal(_series(frame, "goal", i), result.goal[:, i])
        assert np.array_equal(_series(frame, "value[coverage]", i), result.values[:, i, 2], equal_nan=True)
        assert np.array_equal(_series(frame, "obstacle_distance[0]", i), result.obstacle_distances[:, i, 0])
        assert np.array_equal(_series(frame, "safety_intervened", i), result.safety_intervened[:, i].astype(float))
    assert np.array_equal(_series(frame, "covered_fraction", -1), result.covered_fraction)
    assert set(_series(frame, "connected", -1)) <= {0.0, 1.0}
    assert np.array_equal(_series(frame, "connected", -1) == 1.0, result.connected)
    # Robot i's distance to robot j, for both robots of the pair: the distance of their positions.
    for i in range(ROBOTS):
        for j in range(ROBOTS):
            if i != j:
                expected = np.hypot(*(result.poses[:, i, :2] - result.poses[:, j, :2]).T)
                assert np.allclose(_series(frame, f"robot_distance[{j}]", i), expected)
    assert len(_series(frame, "robot_distance[0]", 0)) == 0


def test_xarray_holds_the_same_series(result, frame):
    ds = result.to_xarray()
    assert dict(ds.sizes) == {"time": len(result.t), "robot": ROBOTS}
    assert np.array_equal(ds["time"].to_numpy(), result.t)
    assert list(ds["robot_name"].to_numpy()) == list(result.robot_names)
    assert ds["x_m"].dims == ("time", "robot") and ds["covered_fraction"].dims == ("time",)
    assert np.array_equal(ds["heading_rad"].to_numpy(), result.poses[:, :, 2])
    assert ds["x_m"].attrs["units"] == "m" and ds["heading_rad"].attrs["units"] == "rad"
    assert np.isnan(ds["robot_distance[1]"].sel(robot=1)).all()
    # Round trip: every series of the DataFrame is the Dataset's variable at that robot, and nothing else is.
    assert set(ds.data_vars) == set(frame["quantity"])
    for (quantity, robot), rows in frame.groupby(["quantity", "robot"]):
        variable = ds[quantity] if robot == -1 else ds[quantity].sel(robot=robot)
        assert np.array_equal(rows["value"].to_numpy(), variable.to_numpy(), equal_nan=True), (quantity, robot)
    assert ds.attrs["scenario"] == "small"


def test_a_replayed_record_without_robot_distances_still_tabulates(result):
    arrays = dict(result.arrays)
    arrays["robot_pairs"] = np.zeros((0, 2), dtype=np.int32)
    arrays["robot_distances"] = np.zeros((len(result.t), 0))
    reduced = copulacov.Result(result.scenario, arrays, result.summary)
    frame = reduced.to_dataframe()
    assert not frame["quantity"].str.startswith("robot_distance").any()
    assert np.array_equal(_series(frame, "x_m", 1), result.poses[:, 1, 0])


@pytest.mark.parametrize("module, method", [("pandas", "to_dataframe"), ("xarray", "to_xarray")])
def test_without_the_library_the_message_names_the_extra(result, monkeypatch, module, method):
    monkeypatch.setitem(sys.modules, module, None)  # `import <module>` raises ImportError
    with pytest.raises(ImportError, match=rf"Result.{method} needs {module}: pip install copulacov\[analysis\]"):
        getattr(result, method)()
