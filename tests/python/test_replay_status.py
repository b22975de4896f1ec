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
