"""What a user sees of a distributed run: its last samples, the covered share the viewer reports, the replay
video, the live view's word when it hears nothing and the launcher's progress lines."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from copulacov.viewer import CoverageView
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


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory: pytest.TempPathFactory) -> LaunchRun:
    run = run_launch(tmp_path_factory.mktemp("live") / "lockstep", "--mode", "lockstep", "--no-plots")
    assert run.returncode == 0, run.raw_stderr.decode(errors="replace")
    return run


def view_of_log(log_path: Path) -> CoverageView:
    from copulacov_msgs import mocap_poses_t, robot_status_t

    from copulacov.replay import log_events, scenario_from_log, team_verifier

    scenario, _ = scenario_from_log(log_path, team_verifier(log_path))
    assert scenario is not None
    view = CoverageView(scenario)
    for event in log_events(log_path):
        if event.channel.startswith("COPULACOV_STATUS_"):
            view.add_status(robot_status_t.decode(event.data))
        elif event.channel == "COPULACOV_MOCAP":
            view.add_poses(mocap_poses_t.decode(event.data))
    return view


@pytest.mark.parametrize("which", ["realtime_run", "lockstep_run"])
def test_viewer_covered_share_is_the_summarys(request: pytest.FixtureRequest, which: str) -> None:
    run: LaunchRun = request.getfixturevalue(which)
    summary = json.loads((run.out / "summary.json").read_text())
    view = view_of_log(run.out / "run.lcmlog")
    assert view.covered_fraction() == pytest.approx(summary["covered_fraction"], abs=1e-12)
    assert 0 < summary["covered_fraction"] < 1
    # The heat map is the robots' fused sensing: close to the world's truth (a robot may miss a frame).
    assert view.map_covered_fraction() == pytest.approx(summary["covered_fraction"], abs=0.02)


def test_viewer_draws_paths_and_no_line_to_the_origin(realtime_run: LaunchRun) -> None:
    view = view_of_log(realtime_run.out / "run.lcmlog")
    by_robot = statuses_by_robot(realtime_run.out / "run.lcmlog")
    ax = view.render().axes[0]
    lines = [np.asarray(line.get_xydata()) for line in ax.lines]
    for i, seq in by_robot.items():
        path = np.array([(st.x_m, st.y_m) for st in seq])
        assert any(line.shape == path.shape and np.allclose(line, path) for line in lines), f"robot {i}'s trail"
        assert np.all(np.hypot(*view.nearest[i]) > 0), "nearest uncovered point at the origin"
    for line in lines:
        assert not np.any(np.all(line == 0.0, axis=1)), "a line drawn to (0, 0)"


def gif_frames(path: Path) -> list[np.ndarray]:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        return [np.asarray(frame.convert("RGB"), dtype=int) for frame in ImageSequence.Iterator(im)]


def test_replay_video_has_a_frame_per_interval_and_a_fixed_colour_scale(realtime_run: LaunchRun, tmp_path) -> None:
    from PIL import Image

    log = realtime_run.out / "run.lcmlog"
    video = tmp_path / "run.gif"
    proc = subprocess.run(
        [sys.executable, "-m", "copulacov", "replay", str(log), "--out", str(tmp_path / "replay"), "--no-plots"]
        + ["--video", str(video), "--video-every", "0.5"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr and "frame" in proc.stderr  # the frame count, as plain lines in a pipe
    frames = gif_frames(video)
    # A frame at 0, 0.5, ..., 6 s of mission time (the log's last message may fall a frame either side).
    assert abs(len(frames) - (T_MAX_S / 0.5 + 1)) <= 1, len(frames)
    with Image.open(video) as im:
        assert im.info["duration"] == 500  # plays at the run's pace: 0.5 s of mission per 0.5 s
    # The colour bar (right of the map) and its labels are the same in every frame.
    height, width, _ = frames[0].shape
    bar = (slice(int(0.1 * height), int(0.82 * height)), slice(int(0.82 * width), width))
    first, last = frames[0][bar], frames[-1][bar]
    assert np.mean(np.abs(first - last)) < 2.0
    assert not np.array_equal(frames[0], frames[-1])  # the map itself changed


def test_launch_prints_its_header_at_once_and_plain_status_lines(realtime_run: LaunchRun) -> None:
    """With stderr to a pipe: the header and status lines arrive while the run goes on, each a whole line."""
    assert b"\r" not in realtime_run.raw_stderr
    header = [(line, done) for line, done in realtime_run.lines if line.startswith("copulacov launch: ")]
    assert len(header) == 1, realtime_run.lines
    text, results_existed = header[0]
    assert not results_existed
    for part in ("experiment1", "realtime", "3 robots", str(realtime_run.out), "udpm://"):
        assert part in text
    during = [line for line, done in realtime_run.lines if "robots 3/3 alive" in line and not done]
    assert during, realtime_run.lines
    assert all(line.startswith("t = ") and "covered" in line for line in during)


def test_launch_quiet_prints_no_progress(tmp_path: Path) -> None:
    run = run_launch(tmp_path / "run", "--quiet", "--no-plots", t_max_s=3.0)
    assert run.returncode == 0, run.raw_stderr.decode(errors="replace")
    assert not any(line.startswith(("copulacov launch: ", "t = ")) for line, _ in run.lines), run.lines
    assert "alive" not in run.raw_stderr.decode() and run.stdout == ""
    assert (run.out / "summary.json").is_file()


def test_view_hearing_nothing_says_so_once_and_keeps_waiting(tmp_path: Path) -> None:
    from netns_helpers import in_namespace

    frames = tmp_path / "frames"
    argv = [sys.executable, "-m", "copulacov", "view", "--scenario", str(SCENARIOS / "experiment1.toml")]
    proc = in_namespace([*argv, "--frames", str(frames), "--every", "1", "--duration", "5"])
    assert proc.returncode == 0, proc.stderr
    said = [line for line in proc.stderr.splitlines() if "nothing heard" in line]
    assert len(said) == 1, proc.stderr
    for reason in ("--isolated", "nsenter", "--viewer", "--lcm-url", "still waiting"):
        assert reason in said[0]
    assert len(list(frames.glob("*.png"))) >= 3  # it went on drawing after the warning


PUBLISH_UNSIGNED_STATUSES = """
import time, lcm
from copulacov_msgs import robot_status_t
lc = lcm.LCM()
st = robot_status_t()
st.robot_id, st.num_robots, st.layer_versions, st.active = 0, 1, [0], 1
end = time.monotonic() + 8
while time.monotonic() < end:
    lc.publish("COPULACOV_STATUS_0", st.encode())
    time.sleep(0.05)
"""


def test_view_hearing_only_messages_its_team_did_not_sign_says_so(tmp_path: Path) -> None:
    from netns_helpers import in_namespace

    keys = subprocess.run(
        [sys.executable, "-m", "copulacov", "keys", "--robots", "3", "--out", str(tmp_path / "lab")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert keys.returncode == 0, keys.stderr
    view = [sys.executable, "-m", "copulacov", "view", "--scenario", str(SCENARIOS / "experiment1.toml")]
    view += ["--team", str(tmp_path / "lab" / "team.toml"), "--frames", str(tmp_path / "frames"), "--duration", "5"]
    script = f"{sys.executable} -c '{PUBLISH_UNSIGNED_STATUSES}' & sleep 0.5; exec \"$@\""
    proc = in_namespace(["sh", "-c", script, "sh", *view])
    assert proc.returncode == 0, proc.stderr
    said = [line for line in proc.stderr.splitlines() if "copulacov view:" in line]
    assert len(said) == 1 and "none that" in said[0] and "team.toml" in said[0], proc.stderr
