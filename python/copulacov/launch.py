"""Running the distributed system on this machine: the motion-capture simulator, one robot process per robot
and an LCM logger, then the same outputs as ``copulacov run`` rebuilt from the log."""

from __future__ import annotations

import fcntl
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from copulacov.console import StatusLine
from copulacov.nodes import check_lcm_url, die_with_parent, in_isolated_namespace, node_executable
from copulacov.paths import LAUNCH_NAMES, STAGING_PREFIX, check_output_path, check_result_folder, figure_names
from copulacov.replay import SCENARIO_CHANNEL, replay
from copulacov.scenario import Scenario, check_time_limit, load_scenario
from copulacov.simulation import Result

if TYPE_CHECKING:  # for annotations only: a signed run imports copulacov.signing where it needs it
    from copulacov.signing import Signer

__all__ = ["DEFAULT_LCM_URL", "LaunchError", "LaunchOptionError", "check_launch_options", "launch", "parse_fault"]

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
# Map synchronisation travels on its own port, so its bulk never crowds out poses, commands and statuses.
DEFAULT_MAP_LCM_URL = "udpm://239.255.76.67:7668?ttl=0&recv_buf_size=4194304"


class LaunchError(RuntimeError):
    """A process of the distributed run failed; the message says which and why."""


class LaunchOptionError(ValueError):
    """Options of a launch that cannot work (a fault for a robot the scenario does not have, a real-time option in
    lockstep mode, an output folder or LCM URL that cannot be used), refused before anything starts; the message
    names the option, the value and why."""


MODES = ("realtime", "lockstep")
FAULT_ACTIONS = ("kill", "restart")  # the CLI's --kill-robot and --restart-robot
# The motion-capture simulator's options that only a real-time run takes (a lockstep frame is the truth, on time).
REALTIME_ONLY_SIM_FLAGS = ("--noise-m", "--noise-rad", "--dropout", "--pause-at-s")


def parse_fault(action: str, text: str) -> tuple[str, int, float]:
    """``ROBOT@SECONDS`` (``--kill-robot 1@20``) as a fault of :func:`launch`: ``("kill", 1, 20.0)``."""
    robot, _, when = text.partition("@")
    try:
        return action, int(robot), float(when)
    except ValueError:
        raise LaunchOptionError(f"--{action}-robot {text}: expected ROBOT@SECONDS, e.g. 1@20") from None


def _lab_keys(keys_dir: str | os.PathLike[str], robots: int) -> dict[str, Path]:
    """The key file of every process of a run of ``robots`` robots in a lab's folder (``copulacov keys``), after
    checking that its team file and every key can be read; ValueError naming the file and why otherwise."""
    from copulacov.signing import load_key, load_team

    lab = Path(keys_dir)
    load_team(lab / "team.toml")
    names = [f"robot{i}" for i in range(robots)] + ["mocap", "launcher"]
    keys = {name: lab / "keys" / f"{name}.key" for name in names}
    for path in keys.values():
        if not path.is_file():
            raise ValueError(f"keys {keys_dir}: no key file {path} (copulacov keys --robots {robots} --out DIR)")
        load_key(path)
    return keys


def check_launch_options(
    scenario: Scenario,
    *,
    isolated: bool,
    mode: str = "realtime",
    t_max: float | None = None,
    sim_args: Sequence[str] = (),
    faults: Sequence[tuple[str, int, float]] = (),
    loss_percent: float = 0.0,
) -> None:
    """Raises :class:`LaunchOptionError` unless these options of :func:`launch` can work together with
    ``scenario`` (and :class:`copulacov.ScenarioError` for a time limit beyond the core's step bound). ``isolated``
    says whether the run is in a private network namespace (``--isolated``), which loss emulation needs: its
    firewall rule must not drop the host's datagrams. :func:`launch` checks the same, ``isolated`` being whether it
    runs in the namespace that ``copulacov launch --isolated`` makes (:func:`copulacov.nodes.in_isolated_namespace`).
    """
    if mode not in MODES:
        raise LaunchOptionError(f"mode {mode!r}: choose realtime or lockstep")
    check_time_limit(scenario, t_max)
    sim_flags = _flag_values(list(sim_args))
    if mode == "lockstep" and any(sim_flags.get(f.lstrip("-").replace("-", "_")) for f in REALTIME_ONLY_SIM_FLAGS):
        raise LaunchOptionError("--mocap-noise-*, --mocap-dropout and --mocap-pause-at apply to --mode realtime only")
    robots = len(scenario.robots)
    for action, robot, when_s in faults:
        if action not in FAULT_ACTIONS:
            raise LaunchOptionError(f"fault {action!r}: choose {' or '.join(FAULT_ACTIONS)}")
        if not 0 <= robot < robots or not when_s >= 0:
            raise LaunchOptionError(f"--{action}-robot {robot}@{when_s:g}: robot must be 0..{robots - 1}, time >= 0")
    if not 0 <= loss_percent <= 100:
        raise LaunchOptionError(f"--emulate-loss {loss_percent:g}: a percentage must be in [0, 100]")
    if loss_percent and not isolated:
        raise LaunchOptionError("--emulate-loss needs --isolated (it sets a firewall rule in the private namespace)")
    if mode == "lockstep" and (faults or loss_percent):
        raise LaunchOptionError("--kill-robot, --restart-robot and --emulate-loss apply to --mode realtime only")


@dataclass
class _Process:
    name: str
    argv: list[str]
    stderr_path: Path
    popen: subprocess.Popen[bytes] | None = field(default=None, repr=False)

    def start(self, env: dict[str, str]) -> None:
        self._stderr = open(self.stderr_path, "w")
        self.popen = subprocess.Popen(
            self.argv, stdout=subprocess.DEVNULL, stderr=self._stderr, env=env, preexec_fn=die_with_parent
        )

    def exit_code(self) -> int | None:
        return None if self.popen is None else self.popen.poll()

    def describe_exit(self) -> str:
        code = self.exit_code()
        how = f"was killed by signal {-code}" if code is not None and code < 0 else f"exited with code {code}"
        self._stderr.flush()
        tail = [line for line in self.stderr_path.read_text(errors="replace").splitlines() if line.strip()][-3:]
        return f"{self.name} {how}" + (": " + " | ".join(tail) if tail else "")

    def stop(self, sig: int = signal.SIGTERM, wait_s: float = 3.0) -> None:
        if self.popen is None or self.popen.poll() is not None:
            return
        self.popen.send_signal(sig)
        try:
            self.popen.wait(wait_s)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()

    def close(self) -> None:
        if hasattr(self, "_stderr"):
            self._stderr.close()


LOCK_NAME = ".lock"
# A staging folder without a lock file is younger than this only while its launcher is creating the lock.
UNLOCKED_GRACE_S = 60.0


def _hold_lock(folder: Path) -> int:
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)
    return fd


def _remove_abandoned_staging(out: Path) -> None:
    """Removes the staging folders (``.partial-*``) of launches into ``out`` that died before cleaning up
    (SIGKILL, a power cut): those whose lock no live launcher holds."""
    for folder in out.glob(STAGING_PREFIX + "*"):
        if not folder.is_dir():
            continue
        try:
            fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CLOEXEC)
        except FileNotFoundError:
            try:
                if time.time() - folder.stat().st_mtime > UNLOCKED_GRACE_S:
                    shutil.rmtree(folder, ignore_errors=True)
            except OSError:
                pass
            continue
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            continue  # a launch in progress
        finally:
            os.close(fd)
        shutil.rmtree(folder, ignore_errors=True)


def _flag_values(args: list[str]) -> dict[str, object]:
    """``["--pause-at-s", "2", "--x"]`` as ``{"pause_at_s": 2.0, "x": True}``."""
    out: dict[str, object] = {}
    i = 0
    while i < len(args):
        key = args[i].lstrip("-").replace("-", "_")
        if i + 1 < len(args) and not args[i + 1].startswith("--"):
            try:
                out[key] = float(args[i + 1])
            except ValueError:
                out[key] = args[i + 1]
            i += 2
        else:
            out[key] = True
            i += 1
    return out


def _fault_record(
    happened: list[dict[str, object]],
    planned: list[tuple[str, int, float]],
    loss_percent: float,
    sim_args: list[str],
    robot_args: list[str],
) -> dict[str, object]:
    """summary["faults"]: what was injected and when it happened (mission seconds since the simulator started).
    The scenario's own uncertainty is summary["uncertainty"]; these are the launch's additions."""
    done = {(h["action"], h["robot"], h["planned_s"]) for h in happened}
    return {
        "robot_processes": happened,
        "not_reached": [{"action": a, "robot": r, "planned_s": t} for a, r, t in planned if (a, r, t) not in done],
        "emulated_loss_percent": loss_percent,
        "mocap_sim": _flag_values(sim_args),
        "robot": _flag_values(robot_args),
    }


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _emulate_loss(percent: float) -> None:
    """Drops ``percent`` % of incoming UDP datagrams in this network namespace (whole datagrams)."""
    if not in_isolated_namespace():
        raise LaunchError("loss emulation changes the network namespace's firewall: use it with --isolated")
    nft = shutil.which("nft") or "/usr/sbin/nft"
    rules = (
        "add table inet copulacov\n"
        "add chain inet copulacov input { type filter hook input priority 0; }\n"
        f"add rule inet copulacov input meta l4proto udp numgen random mod 100 < {int(round(percent))} drop\n"
    )
    try:
        subprocess.run([nft, "-f", "-"], input=rules, text=True, check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError) as e:
        detail = getattr(e, "stderr", "") or str(e)
        raise LaunchError(f"could not set up loss emulation with nftables: {detail.strip()}") from None


# A robot counts as alive in the status line while its latest status is at most this old (wall seconds).
ROBOT_ALIVE_S = 2.0
# The status line in a log file or pipe: a plain line this often (seconds).
STATUS_INTERVAL_S = 2.0


class _LaunchMonitor:
    """What the launcher hears of its run, for its status line: the latest motion-capture frame's mission time
    and true covered share, and when each robot's status was last heard. A thread of its own listens; in a
    signed run only the team's genuine envelopes count. At most one message per channel each
    ``sample_every_s`` is opened, so that watching costs the run little (lockstep sends thousands a second)."""

    def __init__(self, lcm_url: str, robots: int, team_file: Path | None, sample_every_s: float = 0.2) -> None:
        import lcm

        self.robots = robots
        self.sample_every_s = sample_every_s
        self.first_utime: int | None = None
        self.mission_s: float | None = None
        self.covered_fraction: float | None = None
        self.heard_at = [-math.inf] * robots  # time.monotonic() of each robot's latest status
        self._opened_at: dict[str, float] = {}
        self._verifier = None
        if team_file is not None:
            from copulacov.signing import Verifier, load_team

            self._verifier = Verifier(load_team(team_file))
        self._lcm = lcm.LCM(lcm_url)
        self._lcm.subscribe("COPULACOV_STATUS_.*", self._on_status)
        self._lcm.subscribe("COPULACOV_MOCAP", self._on_frame)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._listen, name="launch-monitor", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def _listen(self) -> None:
        while not self._stop.is_set():
            self._lcm.handle_timeout(100)

    def _payload(self, channel: str, data: bytes) -> bytes | None:
        now = time.monotonic()
        if now - self._opened_at.get(channel, -math.inf) < self.sample_every_s:
            return None
        if self._verifier is not None:
            from copulacov.signing import Refused

            try:
                data = self._verifier.open(channel, data)[0]
            except Refused:
                return None
        self._opened_at[channel] = now
        return data

    def _on_status(self, channel: str, data: bytes) -> None:
        from copulacov_msgs import robot_status_t

        payload = self._payload(channel, data)
        if payload is None:
            return
        try:
            status = robot_status_t.decode(payload)
        except Exception:
            return
        if 0 <= status.robot_id < self.robots and channel == f"COPULACOV_STATUS_{status.robot_id}":
            self.heard_at[status.robot_id] = time.monotonic()

    def _on_frame(self, channel: str, data: bytes) -> None:
        from copulacov_msgs import mocap_poses_t

        payload = self._payload(channel, data)
        if payload is None:
            return
        try:
            frame = mocap_poses_t.decode(payload)
        except Exception:
            return
        if self.first_utime is None:
            self.first_utime = frame.utime
        self.mission_s = (frame.utime - self.first_utime) / 1e6
        if math.isfinite(frame.covered_fraction):
            self.covered_fraction = frame.covered_fraction

    def describe(self, t_max_s: float, alive_within_s: float = ROBOT_ALIVE_S) -> str:
        """One line: mission time of the time limit, covered share, robots heard from lately."""
        now = time.monotonic()
        alive = sum(now - t <= alive_within_s for t in self.heard_at)
        if self.mission_s is None:
            head = "waiting for motion capture"
        else:
            head = f"t = {self.mission_s:6.1f} s of {t_max_s:g} s"
        covered = "-" if self.covered_fraction is None else f"{100 * self.covered_fraction:5.1f} %"
        return f"{head}, covered {covered}, robots {alive}/{self.robots} alive"


def _publish_scenario(
    lcm_url: str | None, text: str, source: str, overrides: list[str], mode: str, signer: Signer | None = None
) -> None:
    import lcm

    lc = lcm.LCM(lcm_url) if lcm_url else lcm.LCM()
    payload = json.dumps({"text": text, "source": source, "overrides": overrides, "mode": mode}).encode()
    lc.publish(SCENARIO_CHANNEL, signer.wrap(SCENARIO_CHANNEL, payload) if signer else payload)


def launch(
    scenario_path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    mode: str = "realtime",
    t_max: float | None = None,
    overrides: list[str] | None = None,
    lcm_url: str | None = None,
    map_lcm_url: str | None = None,
    plots: bool = True,
    formats: Sequence[str] = ("png",),
    sim_args: list[str] | None = None,
    robot_args: list[str] | None = None,
    faults: list[tuple[str, int, float]] | None = None,
    loss_percent: float = 0.0,
    viewer: bool = False,
    signed: bool = True,
    keys_dir: str | os.PathLike[str] | None = None,
    progress: bool = True,
    command_prefixes: Mapping[str, Sequence[str]] | None = None,
) -> Result:
    """Starts the logger, the robots and the motion-capture simulator; waits for full coverage or the time
    limit; stops everything; writes ``summary.json``, ``run.npz``, the figures (in each of ``formats``) and
    ``run.lcmlog`` into ``out``.

    ``viewer`` also starts ``copulacov view`` (a window when a display is available, else PNG frames in
    ``out/view``). ``faults`` injects failures for robustness studies: ``("kill", robot, t)`` kills robot ``robot``'s
    process t seconds after the start, ``("restart", robot, t)`` starts it again (with empty maps: it must
    recover them from its peers). ``loss_percent`` drops that share of all UDP datagrams arriving in this
    network namespace (nftables; only inside ``--isolated``).

    ``signed`` (the default) makes fresh keys for the run: every process signs what it publishes and takes only
    envelopes its team signed (docs/security.md); ``OUT/team.toml`` keeps the public keys, with which the log is
    replayed. ``keys_dir`` uses a lab's keys instead (``copulacov keys``: ``team.toml`` and ``keys/<name>.key``).
    ``signed=False`` runs unsigned (and lets the nodes use an LCM URL that leaves the machine).

    ``progress`` prints a header (scenario, mode, robots, output folder, LCM URL) on stderr as the run starts,
    then a status line (mission time, true covered share, robots heard from in the last 2 s): redrawn in place
    on a terminal, a plain line every 2 s in a log file or pipe.

    ``command_prefixes`` puts words before the command line of a process, by its role (``"logger"``,
    ``"mocap"``, ``"robot0"``, ``"robot1"``, ..., ``"viewer"``): ``["nsenter", "--net=/proc/PID/ns/net"]`` runs
    it in another network namespace, a host of its own on a virtual network. The launcher itself publishes the
    scenario and (with ``progress``) listens from its own namespace, so that namespace must reach the others
    over ``lcm_url``; the processes share this machine's files (keys, log).

    Raises :class:`copulacov.ScenarioError` for a bad scenario and :class:`LaunchOptionError` for options that
    cannot work (:func:`check_launch_options`, an output folder that cannot be made, an LCM URL that LCM cannot
    open), before anything starts, and :class:`LaunchError` when a process fails (naming it, with its last words).
    """
    overrides = list(overrides or [])
    scenario = load_scenario(scenario_path, overrides)  # reject a bad scenario before anything runs
    faults = list(faults or [])
    check_launch_options(
        scenario,
        isolated=in_isolated_namespace(),
        mode=mode,
        t_max=t_max,
        sim_args=sim_args or [],
        faults=faults,
        loss_percent=loss_percent,
    )
    roles = {"logger", "mocap", "viewer", *(f"robot{i}" for i in range(len(scenario.robots)))}
    unknown = sorted(set(command_prefixes or {}) - roles)
    if unknown:
        raise LaunchOptionError(
            f"command prefix for {', '.join(unknown)}: no such process (roles: logger, mocap, viewer,"
            f" robot0..robot{len(scenario.robots) - 1})"
        )
    faults.sort(key=lambda f: f[2])
    env = dict(os.environ)
    # Map synchronisation sends bursts of large datagrams: give every socket a large receive buffer so that
    # poses, commands and statuses are not dropped beside them (the kernel caps it at net.core.rmem_max).
    lcm_url = lcm_url or env.get("LCM_DEFAULT_URL") or DEFAULT_LCM_URL
    env["LCM_DEFAULT_URL"] = lcm_url
    map_lcm_url = map_lcm_url or DEFAULT_MAP_LCM_URL
    try:  # before anything is created or started
        check_output_path(out)
        check_result_folder(out, also=LAUNCH_NAMES, writer="copulacov launch")
        check_lcm_url(lcm_url, "--lcm-url")
        check_lcm_url(map_lcm_url, "--map-lcm-url")
        lab_keys = _lab_keys(keys_dir, len(scenario.robots)) if signed and keys_dir is not None else {}
    except ValueError as e:
        raise LaunchOptionError(str(e)) from None
    if loss_percent:
        _emulate_loss(loss_percent)
    text = Path(scenario_path).read_text()
    robot_exe, sim_exe = node_executable("copulacov-robot"), node_executable("copulacov-mocap-sim")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _remove_abandoned_staging(out)
    staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
    # Held until this process ends (however it ends): a later launch into `out` removes only folders whose
    # lock nobody holds.
    staging_lock = _hold_lock(staging)
    team_file: Path | None = None
    keys: dict[str, Path] = {}
    signer: Signer | None = None
    if signed:
        from copulacov.signing import Signer, load_key, load_team, make_team

        if keys_dir is None:
            team_file, keys = make_team(len(scenario.robots), staging)
        else:
            team_file, keys = staging / "team.toml", lab_keys
            shutil.copyfile(Path(keys_dir) / "team.toml", team_file)
        signer = Signer(load_team(team_file), load_key(keys["launcher"]))

    def identity(name: str) -> list[str]:
        return ["--team", str(team_file), "--key", str(keys[name])] if signed else ["--insecure"]

    def placed(role: str, argv: list[str]) -> list[str]:
        return [*(command_prefixes or {}).get(role, ()), *argv]

    common = ["--scenario", str(scenario_path), "--mode", mode]
    for o in overrides:
        common += ["--set", o]
    log_path = staging / "run.lcmlog"
    logger = _Process(
        "LCM logger (python -m copulacov.logger)",
        placed("logger", [sys.executable, "-m", "copulacov.logger", str(log_path)]),
        staging / "logger.stderr",
    )
    robots = [
        _Process(
            f"robot {i} (copulacov-robot --robot {i})",
            placed(
                f"robot{i}",
                [
                    robot_exe,
                    *common,
                    *identity(f"robot{i}"),
                    "--robot",
                    str(i),
                    "--map-lcm-url",
                    map_lcm_url,
                    *(robot_args or []),
                ],
            ),
            staging / f"robot{i}.stderr",
        )
        for i in range(len(scenario.robots))
    ]
    sim_argv = [sim_exe, *common, *identity("mocap"), *(sim_args or [])]
    if t_max is not None:
        sim_argv += ["--t-max", repr(float(t_max))]
    sim = _Process(
        "motion-capture simulator (copulacov-mocap-sim)", placed("mocap", sim_argv), staging / "mocap-sim.stderr"
    )
    everything = [logger, *robots, sim]
    view = None
    if viewer:
        view_argv = [
            sys.executable,
            "-m",
            "copulacov",
            "view",
            "--scenario",
            str(scenario_path),
            "--lcm-url",
            lcm_url,
            *(["--team", str(team_file)] if signed else []),
        ]
        for o in overrides:
            view_argv += ["--set", o]
        if not os.environ.get("DISPLAY"):
            view_argv += ["--frames", str(out / "view")]
        view = _Process("viewer (copulacov view)", placed("viewer", view_argv), staging / "viewer.stderr")
        everything.append(view)
    status = StatusLine(enabled=progress, plain_interval_s=STATUS_INTERVAL_S)
    t_max_s = float(t_max) if t_max is not None else scenario.t_max_s
    status.print(
        f"copulacov launch: {scenario.name or scenario_path} ({scenario_path}), {mode}, "
        f"{len(scenario.robots)} robots, {'signed' if signed else 'unsigned'}, out {out}, LCM {lcm_url}"
    )
    monitor = _LaunchMonitor(lcm_url, len(scenario.robots), team_file) if progress else None
    start = time.perf_counter()
    failure: str | None = None
    # SIGTERM and SIGHUP end the run as Ctrl-C does: every process stopped, the log so far kept (only the main
    # thread can set handlers; elsewhere the caller's own handling stands).
    handling = threading.current_thread() is threading.main_thread()
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)} if handling else {}
    if handling:
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGHUP, _interrupt)
    try:
        logger.start(env)
        deadline = time.monotonic() + 5.0
        while not log_path.exists() and time.monotonic() < deadline and logger.exit_code() is None:
            time.sleep(0.02)
        time.sleep(0.2)
        if monitor is not None:
            monitor.start()
        _publish_scenario(lcm_url, text, str(scenario_path), overrides, mode, signer)
        for r in robots:
            r.start(env)
        if view is not None:
            view.start(env)
        time.sleep(0.2)
        sim.start(env)
        started = time.monotonic()
        killed: set[int] = set()
        pending = list(faults)
        happened: list[dict[str, object]] = []
        while True:
            while pending and time.monotonic() - started >= pending[0][2]:
                action, robot, planned = pending.pop(0)
                happened.append(
                    {
                        "action": action,
                        "robot": robot,
                        "planned_s": planned,
                        "at_s": round(time.monotonic() - started, 3),
                    }
                )
                if action == "kill":
                    robots[robot].stop(signal.SIGKILL)
                    killed.add(robot)
                else:
                    robots[robot].close()
                    robots[robot].stderr_path = staging / f"robot{robot}-restarted.stderr"
                    robots[robot].start(env)
                    killed.discard(robot)
            code = sim.exit_code()
            if code is not None:
                if code != 0:
                    failure = sim.describe_exit()
                break
            dead = [p for i, p in enumerate(robots) if i not in killed and p.exit_code() not in (None, 0)]
            if dead or logger.exit_code() is not None:
                failure = "; ".join(p.describe_exit() for p in (dead or [logger]))
                break
            if monitor is not None:
                status.update(monitor.describe(t_max_s))
            time.sleep(0.05)
        if monitor is not None:
            status.update(monitor.describe(t_max_s), force=True)
        status.close()
        wall = time.perf_counter() - start
        # Robots stop by themselves after the last frame; give them a moment, then ask.
        settle = time.monotonic() + 3.0
        while time.monotonic() < settle and any(r.exit_code() is None for r in robots):
            time.sleep(0.05)
        if failure is None:
            late = [r for i, r in enumerate(robots) if i not in killed and r.exit_code() not in (None, 0)]
            if late:
                failure = "; ".join(r.describe_exit() for r in late)
    except KeyboardInterrupt as e:
        for s in previous:
            signal.signal(s, signal.SIG_IGN)  # a second signal must not cut the clean-up short
        for p in reversed(everything):
            p.stop(signal.SIGINT)
        for p in everything:
            p.close()
        kept = out / "interrupted-run"
        shutil.rmtree(kept, ignore_errors=True)
        why = str(e) or "SIGINT"
        (staging / "INTERRUPTED").write_text(
            f"interrupted by {why} after {time.perf_counter() - start:.1f} s; run.lcmlog holds the run so far\n"
        )
        shutil.rmtree(staging / "keys", ignore_errors=True)  # private: no use beyond the run
        os.replace(staging, kept)  # the log so far, and each process's messages
        os.close(staging_lock)
        raise KeyboardInterrupt(f"interrupted; the log so far is in {kept}") from None
    finally:
        status.close()
        if monitor is not None:
            monitor.stop()
        for r in robots:
            r.stop()
        sim.stop()
        if view is not None:
            view.stop(signal.SIGINT)
        logger.stop(signal.SIGINT)
        for p in everything:
            p.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    if failure:
        kept = out / "failed-run"
        shutil.rmtree(kept, ignore_errors=True)
        shutil.rmtree(staging / "keys", ignore_errors=True)
        os.replace(staging, kept)
        os.close(staging_lock)
        raise LaunchError(f"{failure} (logs in {kept})")
    try:
        result = replay(log_path, scenario=scenario, wall_s=wall, mode=mode, check_scenario=False, team=team_file)
        result.summary["signed"] = signed
        result.summary["mode"] = mode
        result.summary["overrides"] = overrides
        result.summary["faults"] = _fault_record(happened, faults, loss_percent, sim_args or [], robot_args or [])
        written = result.save(staging / "results", plots=plots, formats=formats)
        for f in sorted((staging / "results").iterdir()):
            os.replace(f, out / f.name)
        for name in figure_names():  # an earlier run's figures this run did not draw (--no-plots)
            if not any(w.name == name for w in written):
                (out / name).unlink(missing_ok=True)
        if team_file is not None:
            os.replace(team_file, out / "team.toml")  # the public keys: `copulacov replay` verifies the log with them
        else:
            (out / "team.toml").unlink(missing_ok=True)  # an earlier signed run's, not this log's
        os.replace(log_path, out / "run.lcmlog")
        return result
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        os.close(staging_lock)
