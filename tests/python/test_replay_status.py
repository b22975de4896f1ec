"""Which robot statuses carry a control step's output (the replay records and the viewer draws only those)."""

from __future__ import annotations

from copulacov_msgs import robot_status_t

from copulacov.replay import carries_control_output


def status(active: int, goal: float = 0.0, nearest: tuple[float, float] = (0.0, 0.0)) -> robot_status_t:
    st = robot_status_t()
    st.active = active
    st.goal = goal
    st.nearest_x_m, st.nearest_y_m = nearest
    st.values = [0.0] * 4
    st.coverage_error = 0.0
    return st


def test_a_stop_message_carries_no_output() -> None:
    assert not carries_control_output(status(0))  # a robot's last words: zero command, empty output


def test_a_driving_robots_status_carries_its_output() -> None:
    assert carries_control_output(status(1))  # even where every value happens to be 0
    assert carries_control_output(status(1, goal=0.58, nearest=(1.5, 3.7)))


def test_a_robot_stopped_by_stale_poses_keeps_its_last_output() -> None:
    assert carries_control_output(status(0, goal=0.58, nearest=(1.5, 3.7)))


def sensing_status(robot_id: int, step: int, first_version: int, xs: list[float]) -> robot_status_t:
    st = status(1)
    st.robot_id, st.step, st.x_m, st.y_m = robot_id, step, xs[-1], 1.0
    st.sensed_from_version = first_version
    st.num_sensed = len(xs)
    st.sensed_x_m, st.sensed_y_m, st.sensed_dt_s = list(xs), [1.0] * len(xs), [0.1] * len(xs)
    return st


def test_the_viewer_and_the_export_count_each_reported_credit_once(small_scenario_path) -> None:
    import numpy as np

    import copulacov
    from copulacov._core import CoverageGrid
    from copulacov.viewer import CoverageView

    scenario = copulacov.load_scenario(small_scenario_path)
    view = CoverageView(scenario)
    first, later = sensing_status(0, 1, 0, [1.0, 1.1]), sensing_status(0, 2, 2, [1.2])
    for st in (first, first, later):  # a status heard twice (a repeat, an overheard copy) adds nothing more
        view.add_status(st)
    d, robot = scenario.domain, scenario.robots[0]
    want = CoverageGrid(d.grid_origin, d.grid_spacing, d.grid_shape)
    for x in (1.0, 1.1, 1.2):
        want.add_sensing(np.array([x, 1.0]), robot.sensing_peak, robot.sensing_radius_m, 0.1)
    assert np.array_equal(view.sensed.grid.values, want.values)
    assert view.sensed.gaps == 0
