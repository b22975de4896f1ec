"""The live view of a distributed run (the paper's Fig. 12): fused coverage heat map, robots in their colours
with avoidance, detection and communication radii, each robot's nearest uncovered point and the mission time.

The same renderer draws live (an interactive window), headless PNG frames, and GIF/MP4 videos of a log.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Ellipse, Rectangle

from copulacov._core import CoverageGrid, Scenario

if TYPE_CHECKING:  # for annotations only: imported where the view reads messages
    from copulacov_msgs import mocap_poses_t, robot_status_t

__all__ = ["CoverageView", "export_video", "live"]

COLOURS = [
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
]


class CoverageView:
    """Accumulates what the robots report and draws it.

    The fused coverage is the union Σ_k dt·S_k at the poses each robot sensed from (its statuses), which is
    what the team's merged maps converge to.
    """

    def __init__(self, scenario: Scenario, figsize: tuple[float, float] = (7.5, 7.0), dpi: float = 100) -> None:
        self.scenario = scenario
        d = scenario.domain
        self.grid = CoverageGrid(d.grid_origin, d.grid_spacing, d.grid_shape)
        self.c_star = d.c_star
        n = len(scenario.robots)
        self.poses = np.full((n, 3), np.nan)
        self.nearest = np.full((n, 2), np.nan)
        self.active = np.zeros(n, dtype=bool)
        self.t0_utime: int | None = None
        self.t_s = 0.0
        self.figure = Figure(figsize=figsize, dpi=dpi)
        self._artists = None

    def add_status(self, status: robot_status_t) -> None:
        i = status.robot_id
        if not 0 <= i < len(self.scenario.robots):
            return
        robot = self.scenario.robots[i]
        pose = np.array([status.x_m, status.y_m, status.theta_rad])
        if not np.all(np.isfinite(pose)):
            return
        if status.active:
            self.grid.add_sensing(pose[:2], robot.sensing_peak, robot.sensing_radius_m, self.scenario.dt_s)
        self.poses[i] = pose
        self.nearest[i] = (status.nearest_x_m, status.nearest_y_m)
        self.active[i] = bool(status.active)
        if self.t0_utime is None:
            self.t0_utime = status.utime
        self.t_s = max(self.t_s, (status.utime - self.t0_utime) / 1e6)

    def add_poses(self, frame: mocap_poses_t) -> None:
        for k, rid in enumerate(frame.robot_id):
            if 0 <= rid < len(self.scenario.robots) and frame.tracked[k]:
                self.poses[rid] = (frame.x_m[k], frame.y_m[k], frame.theta_rad[k])

    def covered_fraction(self) -> float:
        return float(np.mean(self.grid.values >= self.c_star))

    def render(self) -> Figure:
        """Draws the current state into ``self.figure`` and returns it."""
        fig = self.figure
        fig.clear()
        ax = fig.add_subplot()
        d = self.scenario.domain
        q = self.grid.values
        h = d.grid_spacing
        x0, y0 = d.grid_origin
        nx, ny = q.shape
        extent = (x0 - h / 2, x0 + (nx - 0.5) * h, y0 - h / 2, y0 + (ny - 0.5) * h)
        qmax = max(float(q.max()), self.c_star * 1.001)
        im = ax.imshow(
            q.T,
            origin="lower",
            extent=extent,
            cmap="RdYlGn",
            interpolation="nearest",
            norm=TwoSlopeNorm(vmin=0.0, vcenter=self.c_star, vmax=qmax),
        )
        cbar = fig.colorbar(im, ax=ax, shrink=0.8, pad=0.02)
        cbar.set_label("fused coverage Q (C* at the centre of the scale)")
        for o in self.scenario.obstacles:
            P = np.asarray(o.weight_matrix)
            w, v = np.linalg.eigh(P)
            angle = math.degrees(math.atan2(v[1, 0], v[0, 0]))
            for radius, style, colour in ((o.avoidance_radius_m, "-", "k"), (o.detection_radius_m, "--", "k")):
                ax.add_patch(
                    Ellipse(
                        tuple(o.position_m),
                        2 * radius / math.sqrt(w[0]),
                        2 * radius / math.sqrt(w[1]),
                        angle=angle,
                        fill=False,
                        ls=style,
                        ec=colour,
                        lw=1.0,
                    )
                )
            ax.plot(*o.position_m, "ko", ms=4)
        for i, robot in enumerate(self.scenario.robots):
            x, y, th = self.poses[i]
            if not np.isfinite(x):
                continue
            colour = COLOURS[i % len(COLOURS)]
            circles = [
                Circle((x, y), robot.avoidance_radius_m, fill=True, alpha=0.35, color=colour),
                Circle((x, y), robot.detection_radius_m, fill=False, ls="--", ec=colour, lw=1.0),
                Circle((x, y), robot.communication_radius_m, fill=False, ls=":", ec=colour, lw=0.8),
            ]
            ax.add_collection(PatchCollection(circles, match_original=True))
            ax.annotate(
                "",
                xy=(
                    x + 0.4 * robot.detection_radius_m * math.cos(th),
                    y + 0.4 * robot.detection_radius_m * math.sin(th),
                ),
                xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.2},
            )
            ax.plot(x, y, "o", color=colour, mec="k", ms=6, label=robot.name + ("" if self.active[i] else " (stopped)"))
            nxp, nyp = self.nearest[i]
            if np.isfinite(nxp):
                ax.plot(nxp, nyp, "x", color=colour, mew=2.0, ms=8)
                ax.plot([x, nxp], [y, nyp], ":", color=colour, lw=0.8)
        ax.add_patch(
            Rectangle(tuple(d.min_m), d.max_m[0] - d.min_m[0], d.max_m[1] - d.min_m[1], fill=False, ec="k", lw=1.5)
        )
        margin = 0.05 * max(d.max_m[0] - d.min_m[0], d.max_m[1] - d.min_m[1])
        ax.set_xlim(d.min_m[0] - margin, d.max_m[0] + margin)
        ax.set_ylim(d.min_m[1] - margin, d.max_m[1] + margin)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(
            f"{self.scenario.name}: t = {self.t_s:6.1f} s, covered {100 * self.covered_fraction():5.1f} %"
            "\n(x: nearest uncovered point; circles: r filled, R dashed, R̂ dotted)",
            fontsize=10,
        )
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
        return fig

    def save_png(self, path: str | os.PathLike[str]) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(self.render())
        self.figure.savefig(path)


def _statuses_from_log(log_path: Path, team: str | os.PathLike[str] | None = None) -> Iterator[robot_status_t]:
    from copulacov_msgs import robot_status_t

    from copulacov.replay import _opened_events, team_verifier

    for event in _opened_events(log_path, None, team_verifier(log_path, team)):
        if event.channel.startswith("COPULACOV_STATUS_"):
            try:
                yield robot_status_t.decode(event.data)
            except Exception:
                continue


def check_video_path(video_path: str | os.PathLike[str]) -> None:
    """Raises ValueError (one line) unless ``video_path`` names a video this machine can write: a ``.gif``, or a
    ``.mp4`` with ffmpeg installed. Called before anything else is written."""
    video_path = Path(video_path)
    suffix = video_path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--video {video_path}: use a .gif or .mp4 file name")
    if suffix == ".mp4" and not shutil.which("ffmpeg"):
        raise ValueError("--video *.mp4 needs ffmpeg (apt-get install ffmpeg); use a .gif instead")
    if video_path.is_dir():
        raise ValueError(f"--video {video_path}: is a directory")


def export_video(
    log_path: str | os.PathLike[str],
    scenario: Scenario,
    video_path: str | os.PathLike[str],
    every_s: float = 2.0,
    fps: int = 10,
    team: str | os.PathLike[str] | None = None,
) -> Path:
    """Renders a run's log as a GIF (``.gif``, Pillow) or MP4 (``.mp4``, needs ffmpeg), one frame every
    ``every_s`` seconds of mission time. Returns the written path."""
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    video_path = Path(video_path)
    check_video_path(video_path)
    suffix = video_path.suffix.lower()
    video_path.parent.mkdir(parents=True, exist_ok=True)
    writer = FFMpegWriter(fps=fps) if suffix == ".mp4" else PillowWriter(fps=fps)
    view = CoverageView(scenario)
    FigureCanvasAgg(view.figure)
    partial = video_path.with_name("." + video_path.name + ".partial" + suffix)
    next_frame = 0.0
    with writer.saving(view.figure, str(partial), dpi=view.figure.dpi):
        for status in _statuses_from_log(Path(log_path), team):
            view.add_status(status)
            if view.t_s >= next_frame:
                view.render()
                writer.grab_frame()
                next_frame += every_s
        view.render()
        writer.grab_frame()
    os.replace(partial, video_path)
    return video_path


def live(
    scenario: Scenario,
    lcm_url: str | None = None,
    frames_dir: str | os.PathLike[str] | None = None,
    every_s: float = 1.0,
    duration_s: float | None = None,
    team: str | os.PathLike[str] | None = None,
) -> CoverageView:
    """Shows the running system: an interactive window when a display is available, else (or with
    ``frames_dir``) PNG frames every ``every_s`` seconds of wall time. Stops on Ctrl-C or after
    ``duration_s``. With ``team`` (a signed run's team file) it shows only what the team signed."""
    import time

    import lcm
    from copulacov_msgs import mocap_poses_t, robot_status_t

    view = CoverageView(scenario)
    lc = lcm.LCM(lcm_url) if lcm_url else lcm.LCM()
    verifier = None
    if team is not None:
        from copulacov.signing import Refused, Verifier, load_team

        verifier = Verifier(load_team(team))

    def opened(channel: str, data: bytes) -> bytes | None:
        if verifier is None:
            return data
        try:
            return verifier.open(channel, data)[0]
        except Refused:
            return None

    def on_status(channel: str, data: bytes) -> None:
        try:
            view.add_status(robot_status_t.decode(opened(channel, data)))
        except Exception:
            pass

    def on_poses(channel: str, data: bytes) -> None:
        try:
            view.add_poses(mocap_poses_t.decode(opened(channel, data)))
        except Exception:
            pass

    lc.subscribe("COPULACOV_STATUS_.*", on_status)
    lc.subscribe("COPULACOV_MOCAP", on_poses)
    frames: Path | None = None  # where the PNG frames go, when there is no window
    if frames_dir is None and os.environ.get("DISPLAY"):
        import matplotlib.pyplot as plt

        plt.ion()
        view.figure = plt.figure(figsize=(7.5, 7.0))
    else:
        frames = Path(frames_dir or "view-frames")
        frames.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    next_draw = start
    count = 0
    try:
        while duration_s is None or time.monotonic() - start < duration_s:
            lc.handle_timeout(50)
            if time.monotonic() >= next_draw:
                next_draw += every_s
                if frames is None:
                    import matplotlib.pyplot as plt

                    view.render()
                    plt.pause(0.001)
                else:
                    view.save_png(frames / f"frame{count:05d}.png")
                count += 1
    except KeyboardInterrupt:
        pass
    return view
