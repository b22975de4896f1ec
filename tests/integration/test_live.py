"""What a user sees of a distributed run: its last samples, the covered share the viewer reports, the replay
video, the live view's word when it hears nothing and the launcher's progress lines."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from netns_helpers import SCENARIOS, requires_namespaces

pytestmark = requires_namespaces

T_MAX_S = 6.0


class LaunchRun:
    """A ``copulacov launch --isolated`` run whose stderr went to a pipe, each line kept with whether the run's
    results existed yet when it arrived."""

    def __init__(self, out: Path, returncode: int, stdout: str, lines: list[tuple[str, bool]], raw: bytes) -> None:
        self.out = out
        self.returncode = returncode
        self.stdout = stdout
        self.lines = lines
        self.raw_stderr = raw


def run_launch(out: Path, *extra: str, t_max_s: float = T_MAX_S) -> LaunchRun:
    argv = [sys.executable, "-m", "copulacov", "launch", str(SCENARIOS / "experiment1.toml"), "--isolated"]
    argv += ["--t-max", str(t_max_s), "--out", str(out), *extra]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    lines: list[tuple[str, bool]] = []
    raw = bytearray()

    def read() -> None:
        assert proc.stderr is not None
        for line in iter(proc.stderr.readline, b""):
            raw.extend(line)
            lines.append((line.decode(errors="replace").rstrip("\n"), (out / "summary.json").exists()))

    reader = threading.Thread(target=read)
    reader.start()
    assert proc.stdout is not None
    stdout = proc.stdout.read().decode()
    code = proc.wait(timeout=600)
    reader.join(timeout=60)
    return LaunchRun(out, code, stdout, lines, bytes(raw))


@pytest.fixture(scope="module")
def realtime_run(tmp_path_factory: pytest.TempPathFactory) -> LaunchRun:
    run = run_launch(tmp_path_factory.mktemp("live") / "run")
    assert run.returncode == 0, run.raw_stderr.decode(errors="replace")
    return run


def statuses_by_robot(log_path: Path) -> dict[int, list]:
    from copulacov_msgs import robot_status_t

    from copulacov.replay import log_events

    out: dict[int, list] = {}
    for event in log_events(log_path):
        if event.channel.startswith("COPULACOV_STATUS_"):
            st = robot_status_t.decode(event.data)
            out.setdefault(st.robot_id, []).append(st)
    return out


def test_final_samples_are_the_robots_last_control_step(realtime_run: LaunchRun) -> None:
    """The last sample of goal, values, controls and nearest uncovered point is what each robot's controller
    computed at its last control step, not the zeros of the stop message it sends as it ends."""
    data = np.load(realtime_run.out / "run.npz")
    by_robot = statuses_by_robot(realtime_run.out / "run.lcmlog")
    assert sorted(by_robot) == [0, 1, 2]
    for i, seq in by_robot.items():
        answered = [st for st in seq if st.active]  # the robots drove to the end: no pause, no dropout
        last = answered[-1]
        assert data["reporting"][-1, i]
        np.testing.assert_allclose(data["goal"][-1, i], last.goal)
        np.testing.assert_allclose(data["values"][-1, i], list(last.values))
        np.testing.assert_allclose(data["controls"][-1, i], (last.u1_mps, last.u2_radps))
        np.testing.assert_allclose(data["nearest_uncovered"][-1, i], (last.nearest_x_m, last.nearest_y_m))
        np.testing.assert_allclose(data["coverage_error"][-1, i], last.coverage_error)
        assert last.goal > 0 and np.hypot(last.nearest_x_m, last.nearest_y_m) > 0  # a real output, not zeros
    for name in ("goal", "values", "controls", "nearest_uncovered", "coverage_error"):
        assert np.all(np.isfinite(data[name][-1])), name
