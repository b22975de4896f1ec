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
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Ellipse, Rectangle

from copulacov._core import Scenario
from copulacov.replay import SensedCoverage, carries_control_output

if TYPE_CHECKING:  # for annotations only: imported where the view reads messages
    from copulacov_msgs import mocap_poses_t, robot_status_t

__all__ = ["CoverageView", "export_video", "live", "silence_warning"]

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
    """Accumulates what the robots and motion capture report and draws it.

    The heat map is the robots' fused coverage: the union of every robot's own sensing, h·S (27) at each
    motion-capture frame that tracked it, as its statuses report it (``sensed_*``), which is what the team's
    merged maps converge to. The covered share is the world's truth that motion capture carries in each frame
    (``covered_fraction``), the number a launch's ``summary.json`` reports; without frames, the heat map's own.
    Colours are fixed for the whole view: 0 to C*, every covered point the same green, so that frames compare.
    """

    def __init__(self, scenario: Scenario, figsize: tuple[float, float] = (7.5, 7.5), dpi: float = 100) -> None:
        self.scenario = scenario
        d = scenario.domain
        self.sensed = SensedCoverage(scenario)  # the heat map: the robots' reported sensing, each status once
        self.c_star = d.c_star
        n = len(scenario.robots)
        self.poses = np.full((n, 3), np.nan)
        self.nearest = np.full((n, 2), np.nan)
        self.active = np.zeros(n, dtype=bool)
        self.trails: list[list[tuple[float, float]]] = [[] for _ in range(n)]
        self.world_covered_fraction: float | None = None  # the truth of the latest motion-capture frame
        self.t0_utime: int | None = None
        self.t_s = 0.0
        self.messages = 0  # statuses and frames taken
        self.figure = Figure(figsize=figsize, dpi=dpi)

    def _clock(self, utime: int) -> float:
        if self.t0_utime is None:
            self.t0_utime = utime
        return (utime - self.t0_utime) / 1e6

    def add_status(self, status: robot_status_t) -> None:
        """Takes a robot's status: its pose, trail, nearest uncovered point and the sensing it reports."""
        i = status.robot_id
        if not 0 <= i < len(self.scenario.robots):
            return
        pose = np.array([status.x_m, status.y_m, status.theta_rad])
        if not np.all(np.isfinite(pose)):
            return
        self.sensed.add_status(status)
        self.poses[i] = pose
        self.trails[i].append((float(pose[0]), float(pose[1])))
        if carries_control_output(status):  # a stop message's (0, 0) is no point of the map
            self.nearest[i] = (status.nearest_x_m, status.nearest_y_m)
        self.active[i] = bool(status.active)
        self.t_s = max(self.t_s, self._clock(status.utime))
        self.messages += 1

    def add_poses(self, frame: mocap_poses_t) -> None:
        """Takes a motion-capture frame: the robots it tracked and the world's covered share."""
        for k, rid in enumerate(frame.robot_id):
            if 0 <= rid < len(self.scenario.robots) and frame.tracked[k]:
                self.poses[rid] = (frame.x_m[k], frame.y_m[k], frame.theta_rad[k])
        if math.isfinite(frame.covered_fraction):
            self.world_covered_fraction = float(frame.covered_fraction)
        self.t_s = max(self.t_s, self._clock(frame.utime))
        self.messages += 1

    def covered_fraction(self) -> float:
        """The covered share: the world's, from the latest motion-capture frame, else the heat map's."""
        if self.world_covered_fraction is not None:
            return self.world_covered_fraction
        return self.map_covered_fraction()

    def map_covered_fraction(self) -> float:
        """The share of grid points at which the fused map reaches C*."""
        return float(np.mean(self.sensed.grid.values >= self.c_star))

    def render(self, t_s: float | None = None) -> Figure:
        """Draws the current state into ``self.figure`` and returns it; the title gives mission time ``t_s``
        (default: the latest message's)."""
        fig = self.figure
        fig.clear()
        # Fixed places for the map, its colour bar and the legend below: frames of a video line up.
        ax = fig.add_axes((0.1, 0.12, 0.7, 0.76))
        cax = fig.add_axes((0.84, 0.16, 0.03, 0.68))
        d = self.scenario.domain
        q = self.sensed.grid.values
        h = d.grid_spacing
        x0, y0 = d.grid_origin
        nx, ny = q.shape
        extent = (x0 - h / 2, x0 + (nx - 0.5) * h, y0 - h / 2, y0 + (ny - 0.5) * h)
        im = ax.imshow(
            q.T,
            origin="lower",
            extent=extent,
            cmap="RdYlGn",
            interpolation="nearest",
            norm=Normalize(vmin=0.0, vmax=self.c_star, clip=True),
        )
        cbar = fig.colorbar(im, cax=cax)
        cbar.set_label("fused coverage Q (C* and above: covered)")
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
            if len(self.trails[i]) > 1:
                trail = np.asarray(self.trails[i])
                ax.plot(trail[:, 0], trail[:, 1], "-", color=colour, lw=1.2, alpha=0.9)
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
        shown_t_s = self.t_s if t_s is None else t_s
        ax.set_title(
            f"{self.scenario.name}: t = {shown_t_s:6.2f} s, covered {100 * self.covered_fraction():5.1f} %"
            "\n(x: nearest uncovered point; lines: paths; circles: r filled, R dashed, R̂ dotted)",
            fontsize=10,
        )
        handles, labels = ax.get_legend_handles_labels()
        if handles:  # below the map, outside the domain
            fig.legend(handles, labels, loc="lower center", ncol=min(len(handles), 5), fontsize=8, frameon=False)
        return fig

    def save_png(self, path: str | os.PathLike[str]) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(self.render())
        self.figure.savefig(path)


def _messages_from_log(
    log_path: Path, team: str | os.PathLike[str] | None = None
) -> Iterator[tuple[int, robot_status_t | mocap_poses_t]]:
    """A log's robot statuses and motion-capture frames, in the log's order, each with its utime."""
    from copulacov_msgs import mocap_poses_t, robot_status_t

    from copulacov.replay import _opened_events, team_verifier

    for event in _opened_events(log_path, None, team_verifier(log_path, team)):
        try:
            if event.channel.startswith("COPULACOV_STATUS_"):
                status = robot_status_t.decode(event.data)
                yield status.utime, status
            elif event.channel == "COPULACOV_MOCAP":
                frame = mocap_poses_t.decode(event.data)
                yield frame.utime, frame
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


DEFAULT_VIDEO_EVERY_S = 0.25


def export_video(
    log_path: str | os.PathLike[str],
    scenario: Scenario,
    video_path: str | os.PathLike[str],
    every_s: float = DEFAULT_VIDEO_EVERY_S,
    fps: float | None = None,
    team: str | os.PathLike[str] | None = None,
    progress: bool = True,
) -> Path:
    """Renders a run's log as a GIF (``.gif``, Pillow) or MP4 (``.mp4``, needs ffmpeg): a frame at every
    multiple of ``every_s`` seconds of mission time up to the log's last message, each showing what the log held
    by then, with the robots' paths so far. ``fps`` is the playback rate; by default ``1 / every_s``, so that the
    video plays at the run's own pace. Written to a temporary file beside ``video_path`` and moved there when
    complete. With ``progress``, counts the frames on stderr (:func:`copulacov.console.progress_bar`). Returns the
    written path."""
    from copulacov_msgs import robot_status_t
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from copulacov.console import progress_bar

    if not (every_s > 0 and math.isfinite(every_s)):
        raise ValueError(f"--video-every {every_s!r}: must be a positive number of seconds")
    playback_fps = 1.0 / every_s if fps is None else fps
    if not (playback_fps > 0 and math.isfinite(playback_fps)):
        raise ValueError(f"--fps {fps!r}: must be a positive number of frames per second")
    video_path = Path(video_path)
    check_video_path(video_path)
    suffix = video_path.suffix.lower()
    video_path.parent.mkdir(parents=True, exist_ok=True)
    # Both writers take a fractional rate (Pillow: a frame lasts 1000 / fps ms); matplotlib's stubs say int.
    writer_class = FFMpegWriter if suffix == ".mp4" else PillowWriter
    writer = writer_class(fps=playback_fps)  # type: ignore[arg-type]
    view = CoverageView(scenario)
    FigureCanvasAgg(view.figure)
    partial = video_path.with_name("." + video_path.name + ".partial" + suffix)
    frame_index = 0  # the next video frame shows mission time frame_index * every_s
    bar = progress_bar(desc=f"video {video_path.name}", unit="frame", disable=not progress)

    def grab_until(t_s: float) -> None:
        nonlocal frame_index
        while frame_index * every_s < t_s - 1e-9:
            view.render(frame_index * every_s)
            writer.grab_frame()
            frame_index += 1
            bar.update(1)

    try:
        with writer.saving(view.figure, str(partial), dpi=view.figure.dpi):
            for utime, message in _messages_from_log(Path(log_path), team):
                if view.t0_utime is not None:
                    grab_until((utime - view.t0_utime) / 1e6)  # the frames before this message's time
                if isinstance(message, robot_status_t):
                    view.add_status(message)
                else:
                    view.add_poses(message)
            grab_until(view.t_s + 1e-6)  # up to and including the last multiple of every_s
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    finally:
        bar.close()
    os.replace(partial, video_path)
    return video_path


# The live view says once that it hears nothing after this many seconds.
SILENCE_WARNING_S = 2.0


def silence_warning(lcm_url: str | None, waited_s: float) -> str:
    """The live view's one line when nothing arrives: what it listens to and why it may hear nothing."""
    url = lcm_url or "the default LCM URL"
    return (
        f"copulacov view: nothing heard on {url} in {waited_s:g} s; still waiting. Is a run going? "
        "A `copulacov launch --isolated` run is in its own network namespace and invisible outside it: use "
        "the launcher's --viewer, or run `copulacov view` inside that namespace (nsenter --target PID --net, "
        "with --user unless root, PID one of the run's processes). "
        "Otherwise the run may use another --lcm-url."
    )


def live(
    scenario: Scenario,
    lcm_url: str | None = None,
    frames_dir: str | os.PathLike[str] | None = None,
    every_s: float = 1.0,
    duration_s: float | None = None,
    team: str | os.PathLike[str] | None = None,
    progress: bool = True,
) -> CoverageView:
    """Shows the running system: an interactive window when a display is available, else (or with
    ``frames_dir``) PNG frames every ``every_s`` seconds of wall time. Stops on Ctrl-C or after
    ``duration_s``. With ``team`` (a signed run's team file) it shows only what the team signed.

    Having heard nothing for :data:`SILENCE_WARNING_S` seconds it says so once on stderr, with the likely
    reasons, and keeps waiting. With ``progress`` a status line on stderr (mission time, covered share, robots
    heard from in the last 2 s) is redrawn on a terminal, or printed as a plain line every 5 s elsewhere."""
    import sys
    import time

    import lcm
    from copulacov_msgs import mocap_poses_t, robot_status_t

    from copulacov.console import StatusLine

    view = CoverageView(scenario)
    lc = lcm.LCM(lcm_url) if lcm_url else lcm.LCM()
    verifier = None
    if team is not None:
        from copulacov.signing import Refused, Verifier, load_team

        verifier = Verifier(load_team(team))

    arrivals = [0]  # messages heard on the view's channels, genuine or not

    def opened(channel: str, data: bytes) -> bytes | None:
        arrivals[0] += 1
        if verifier is None:
            return data
        try:
            return verifier.open(channel, data)[0]
        except Refused:
            return None

    heard_at = [-math.inf] * len(scenario.robots)  # time.monotonic() of each robot's latest status

    def on_status(channel: str, data: bytes) -> None:
        try:
            status = robot_status_t.decode(opened(channel, data))
        except Exception:
            return
        view.add_status(status)
        if 0 <= status.robot_id < len(heard_at):
            heard_at[status.robot_id] = time.monotonic()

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
    warned = False
    status_line = StatusLine(enabled=progress)
    try:
        while duration_s is None or time.monotonic() - start < duration_s:
            lc.handle_timeout(50)
            now = time.monotonic()
            if not warned and not view.messages and now - start >= SILENCE_WARNING_S:
                warned = True
                if arrivals[0]:
                    why = (
                        f"that {team} signed (is it this run's team.toml?)"
                        if team is not None
                        else "that decodes as a robot status or a motion-capture frame"
                    )
                    said = (
                        f"copulacov view: heard {arrivals[0]} messages in {SILENCE_WARNING_S:g} s but none {why}; "
                        "still waiting"
                    )
                else:
                    said = silence_warning(lcm_url, SILENCE_WARNING_S)
                if progress:
                    status_line.print(said)  # above the status line
                else:
                    print(said, file=sys.stderr, flush=True)
            if view.messages:
                alive = sum(now - t <= 2.0 for t in heard_at)
                status_line.update(
                    f"view: t = {view.t_s:6.1f} s, covered {100 * view.covered_fraction():5.1f} %, "
                    f"robots {alive}/{len(heard_at)} heard"
                )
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
    finally:
        status_line.close()
    return view
