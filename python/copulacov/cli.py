"""The ``copulacov`` command line.

Every user mistake (a bad scenario, option or path) ends with one line on stderr and exit code 2; no
traceback is shown for it. The checks live in the modules that take the inputs (the scenario loader, the sweep
file, the launcher, the output paths); this module parses the arguments, calls them, and turns their errors
into that line.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from copulacov import __version__

if TYPE_CHECKING:  # for annotations only: each command imports what it runs
    from copulacov.scenario import Scenario
    from copulacov.simulation import Result

EXIT_USAGE = 2


class UserError(Exception):
    """A mistake in the command line or its inputs, reported as one line with exit code 2."""


def _checked(check: Callable[..., object], *args: object, **kwargs: object) -> None:
    """Calls one of the modules' input checks, which raise ValueError with one line, as the user's mistake."""
    try:
        check(*args, **kwargs)
    except ValueError as e:
        raise UserError(str(e)) from None


def _positive_number(text: str, kind: str, positive: str) -> float:
    """An option's value: a finite number > 0, else one line naming the value and what it should be."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {kind}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r}: must be {positive}")
    return value


def _positive_seconds(text: str) -> float:
    return _positive_number(text, "a number of seconds", "a positive number of seconds")


def _positive_rate(text: str) -> float:
    return _positive_number(text, "a number", "a positive number per second")


def _positive_hz(text: str) -> float:
    return _positive_number(text, "a rate in Hz", "a positive rate in Hz")


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number >= 0")
    return value


def _write_mcap(log: Path, args: argparse.Namespace, scenario: Scenario | None) -> None:
    """``--mcap``: the log as an MCAP file (docs/mcap.md), and a line saying what it holds."""
    from copulacov.mcap_export import write_mcap

    try:
        counts = write_mcap(log, args.mcap, team=args.team, scenario=scenario, grid_rate_hz=args.mcap_grid_hz)
    except OSError as e:
        raise UserError(f"--mcap {args.mcap}: cannot write there ({e.strerror or e})") from None
    if not args.quiet:
        print(f"wrote {args.mcap}: {sum(counts.values())} messages on {len(counts)} topics")


def _probability(text: str) -> float:
    value = _non_negative(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a probability must be in [0, 1]")
    return value


def _probability_percent(text: str) -> float:
    value = _non_negative(text)
    if value > 100:
        raise argparse.ArgumentTypeError(f"{text!r}: a percentage must be in [0, 100]")
    return value


def _add_figure_format(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--format",
        action="append",
        metavar="FMT",
        help="figure file format: png (default), pdf or svg; repeatable or a comma list, e.g. --format png,pdf",
    )


def _figure_formats(args: argparse.Namespace) -> tuple[str, ...]:
    """The figure formats of --format (png when not given), checked before anything runs."""
    from copulacov.run_record import figure_formats

    try:
        return figure_formats(args.format or ["png"])
    except ValueError as e:
        raise UserError(f"--format: {e}") from None


def _format_summary(summary: dict[str, Any]) -> str:
    def fmt(value: object, unit: str = "", digits: int = 3) -> str:
        if value is None:
            return "not reached" if unit == " s" else "-"
        return f"{value:.{digits}g}{unit}" if isinstance(value, float) else f"{value}{unit}"

    lines = [
        f"coverage time      {fmt(summary['coverage_time_s'], ' s', 4)}",
        f"covered            {100 * summary['covered_fraction']:.2f} %",
        f"proximity (pairs)  {100 * summary['proximity_fraction']:.1f} % of samples",
        f"connected graph    {100 * summary['connected_fraction']:.1f} % of samples",
        f"collisions         {summary['collisions']} (avoidance-region entries)",
        "safety layer       "
        + (
            f"shortened {summary['safety_interventions']} commands"
            if summary.get("options", {}).get("safety", True)
            else "off (raw dynamics)"
        ),
        f"min distances      robots {fmt(summary['min_robot_distance'], ' m')}, "
        f"obstacles {fmt(summary['min_obstacle_distance'], ' m')}",
        f"simulated          {summary['simulated_s']:.1f} s in {summary['steps']} steps"
        + (
            f", {summary['wall_s']:.3f} s wall ({summary['realtime_factor']:.0f}x real time)"
            if summary.get("wall_s") and summary.get("realtime_factor")
            else ""
        ),
    ]
    inactive = {k: n for k, n in (summary.get("inactive_objective_steps") or {}).items() if n}
    if inactive:  # SPEC §5.3: w = exp(-v) underflowed, the copula ignored these objectives
        lines.append(
            "warning            objectives inactive (exp(-v) underflowed) in robot-samples: "
            + ", ".join(f"{k} {n}" for k, n in inactive.items())
        )
    return "\n".join(lines)


def _warn(scenario: Scenario) -> None:
    from copulacov.scenario import scenario_warnings

    for line in scenario_warnings(scenario):
        print(f"copulacov: warning: {line}", file=sys.stderr)


def _in_isolated() -> bool:
    from copulacov.nodes import in_isolated_namespace

    return in_isolated_namespace()


def _recorded_run_path(args: argparse.Namespace) -> Path | None:
    """The run to run again (``--from``, or a run's folder or summary.json in place of a scenario), else None."""
    if args.from_run is not None and args.scenario is not None:
        raise UserError(f"--from {args.from_run}: give either a scenario ({args.scenario}) or --from, not both")
    if args.from_run is not None:
        return Path(args.from_run)
    if args.scenario is None:
        raise UserError("give a scenario file, a run's folder or its summary.json, or --from RUN")
    given = Path(args.scenario)
    if given.suffix == ".toml":  # a scenario file, even if it is a folder (which the loader reports as such)
        return None
    return given if given.is_dir() or given.suffix == ".json" else None


def cmd_run(args: argparse.Namespace) -> int:
    from copulacov.paths import check_output_path, check_result_folder
    from copulacov.scenario import check_time_limit, load_recorded_run, load_scenario
    from copulacov.simulation import simulate

    formats = _figure_formats(args)
    recorded_path = _recorded_run_path(args)
    t_max = args.t_max
    if recorded_path is not None:
        recorded = load_recorded_run(recorded_path, args.set or [])
        scenario = recorded.scenario
        t_max = recorded.t_max_s if t_max is None else t_max
        run_dir = recorded.run_dir if recorded.run_dir.name else recorded.run_dir.resolve()
        default_out = run_dir.with_name(run_dir.name + "-rerun")
    else:
        scenario = load_scenario(args.scenario, args.set or [])
        default_out = Path("results") / (scenario.name or Path(args.scenario).stem)
    out = Path(args.out) if args.out else default_out
    _checked(check_output_path, out)
    _checked(check_result_folder, out)
    _warn(scenario)
    check_time_limit(scenario, t_max)
    result = simulate(scenario, t_max=t_max)
    result.summary["overrides"] = list(args.set or [])
    if recorded_path is not None:
        result.summary["rerun_of"] = str(recorded.summary_path)
    try:
        written = result.save(out, plots=not args.no_plots, formats=formats)
    except OSError as e:
        raise UserError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    if not args.quiet:
        print(f"{scenario.name or args.scenario}: {scenario.source}")
        print(_format_summary(result.summary))
        print(f"wrote {len(written)} files to {out}/: " + ", ".join(p.name for p in written))
    return 0


def _print_result(label: str, result: Result, out: Path, written: Sequence[Path]) -> None:
    print(label)
    print(_format_summary(result.summary))
    extra = result.summary.get("map_sync_bytes_per_s_per_robot")
    if extra:
        print("map sync           " + ", ".join(f"{b / 1024:.1f}" for b in extra) + " KiB/s per robot")
    print(f"wrote {len(written)} files to {out}/: " + ", ".join(sorted(p.name for p in written)))


def _mocap_sim_args(args: argparse.Namespace) -> list[str]:
    """The motion-capture simulator's options (copulacov-mocap-sim) that the --mocap-* options give."""
    sim_args: list[str] = []
    for flag, value in (
        ("--noise-m", args.mocap_noise_m),
        ("--noise-rad", args.mocap_noise_rad),
        ("--dropout", args.mocap_dropout),
        ("--pause-at-s", args.mocap_pause_at),
        ("--pause-for-s", args.mocap_pause_for),
        ("--rate-hz", args.mocap_rate_hz),
    ):
        if value is not None:
            sim_args += [flag, repr(value)]
    return sim_args


def cmd_launch(args: argparse.Namespace) -> int:
    from copulacov.launch import LaunchError, check_launch_options, launch, parse_fault
    from copulacov.nodes import in_isolated_namespace, isolated_command
    from copulacov.scenario import load_scenario

    formats = _figure_formats(args)
    scenario = load_scenario(args.scenario, args.set or [])  # a bad scenario fails here, before anything starts
    if args.mcap:
        from copulacov.paths import check_output_path

        _checked(check_output_path, args.mcap, "--mcap", file=True)
    faults = [
        parse_fault(action, spec)
        for action, specs in (("kill", args.kill_robot or []), ("restart", args.restart_robot or []))
        for spec in specs
    ]
    options = {
        "mode": args.mode,
        "t_max": args.t_max,
        "sim_args": _mocap_sim_args(args),
        "faults": faults,
        "loss_percent": args.emulate_loss or 0.0,
    }
    check_launch_options(scenario, isolated=args.isolated, **options)  # before the namespace is made
    if not (args.isolated and not _in_isolated()):
        _warn(scenario)  # once: by the launcher that runs it, not also by the one that isolates it
    if args.isolated and not in_isolated_namespace():
        import os
        import signal
        import subprocess

        from copulacov.nodes import die_with_parent

        argv = [sys.executable, "-m", "copulacov", *sys.argv[1:]] if args.argv is None else args.argv
        env = dict(os.environ, COPULACOV_ISOLATED="1")
        try:
            # The namespace dies with us (die_with_parent, and unshare --kill-child ends the launcher inside, which
            # stops its processes); a SIGTERM or SIGHUP to us is passed on so that it can keep the log so far.
            # unshare --fork ignores SIGTERM while it waits for its child: it gets SIGKILL if we die.
            inner = subprocess.Popen(
                isolated_command(argv, own_pids=True), env=env, preexec_fn=lambda: die_with_parent(signal.SIGKILL)
            )
        except FileNotFoundError as e:
            raise UserError(f"--isolated: {e}") from None

        def pass_on(signum: int, frame: FrameType | None) -> None:
            # To the launcher inside (unshare's child, which unshare waits for), else to unshare.
            try:
                children = Path(f"/proc/{inner.pid}/task/{inner.pid}/children").read_text().split()
            except OSError:
                children = []
            for pid in children or [str(inner.pid)]:
                try:
                    os.kill(int(pid), signal.SIGTERM)
                except ProcessLookupError:
                    pass

        for s in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, pass_on)
        while True:
            try:
                code = inner.wait()
                return code if code >= 0 else 128 - code
            except KeyboardInterrupt:
                pass_on(signal.SIGINT, None)  # it may have been sent to us alone; wait for the launcher to stop
    out = (
        Path(args.out)
        if args.out
        else Path("results") / ((scenario.name or Path(args.scenario).stem) + "-" + args.mode)
    )
    try:
        # Checks the options again in the namespace, and the output folder and LCM URLs, before it starts anything.
        result = launch(
            args.scenario,
            out,
            overrides=args.set or [],
            lcm_url=args.lcm_url,
            plots=not args.no_plots,
            formats=formats,
            viewer=args.viewer,
            signed=not args.insecure,
            keys_dir=args.keys,
            progress=not args.quiet,
            **options,
        )
    except LaunchError as e:
        print(f"copulacov: launch failed: {e}", file=sys.stderr)
        return 1
    except FileNotFoundError as e:
        raise UserError(str(e)) from None
    written = [p for p in out.iterdir() if p.is_file()]
    if not args.quiet:
        _print_result(f"{scenario.name} ({args.mode}): {scenario.source}", result, out, written)
    if args.mcap:
        _write_mcap(out / "run.lcmlog", args, result.scenario)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    import os

    from copulacov.launch import DEFAULT_LCM_URL
    from copulacov.nodes import check_lcm_url
    from copulacov.paths import check_output_path
    from copulacov.scenario import load_scenario
    from copulacov.viewer import live

    scenario = load_scenario(args.scenario, args.set or [])
    url = args.lcm_url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_LCM_URL
    if args.frames:
        _checked(check_output_path, args.frames, "--frames")
    _checked(check_lcm_url, url)
    view = live(scenario, url, frames_dir=args.frames, every_s=args.every, duration_s=args.duration, team=args.team)
    print(f"view ended at t = {view.t_s:.1f} s, {100 * view.covered_fraction():.1f} % covered")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from copulacov.paths import LAUNCH_NAMES, check_output_path, check_result_folder
    from copulacov.replay import replay
    from copulacov.scenario import load_scenario

    formats = _figure_formats(args)
    log = Path(args.log)
    if not log.is_file():
        raise UserError(f"{log}: no such log file")
    if args.set and not args.scenario:
        raise UserError(
            "--set applies to --scenario (for a log without its own); a log's own scenario is replayed as it ran"
        )
    out = Path(args.out) if args.out else log.with_suffix("").parent / (log.stem + "-replay")
    _checked(check_output_path, out)
    # Replayed into the folder of the launch that wrote the log, the launch's other files belong to the same run.
    own_launch = log.resolve() == (out / "run.lcmlog").resolve()
    _checked(check_result_folder, out, also=LAUNCH_NAMES if own_launch else (), writer="copulacov replay")
    if args.video:
        from copulacov.viewer import check_video_path

        _checked(check_output_path, args.video, "--video", file=True)
        _checked(check_video_path, args.video)
    if args.mcap:
        _checked(check_output_path, args.mcap, "--mcap", file=True)
    scenario = load_scenario(args.scenario, args.set or []) if args.scenario else None
    result = replay(log, scenario=scenario, team=args.team)
    try:
        written = result.save(out, plots=not args.no_plots, formats=formats)
    except OSError as e:
        raise UserError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    if not args.quiet:
        _print_result(f"replay of {log}", result, out, written)
    if args.video:
        from copulacov.viewer import export_video

        try:
            video = export_video(
                log,
                result.scenario,
                args.video,
                every_s=args.video_every,
                fps=args.fps,
                team=args.team,
                progress=not args.quiet,
            )
        except (FileNotFoundError, ValueError) as e:
            raise UserError(str(e)) from None
        if not args.quiet:
            print(f"wrote video {video}")
    if args.mcap:
        _write_mcap(log, args, result.scenario)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from copulacov.paths import check_output_path
    from copulacov.plots import plot_file

    formats = _figure_formats(args)
    run = Path(args.run)
    out = Path(args.out) if args.out else run if run.is_dir() else run.parent
    _checked(check_output_path, out)
    written = plot_file(run, out, title=args.title, formats=formats)
    print(f"wrote {len(written)} figures to {out}/: " + ", ".join(p.name for p in written))
    return 0


def cmd_keys(args: argparse.Namespace) -> int:
    from copulacov.paths import check_output_path
    from copulacov.signing import make_team

    out = Path(args.out)
    _checked(check_output_path, out)
    try:
        team, keys = make_team(args.robots, out, bridge=args.bridge)
    except FileExistsError as e:  # a team's folder: its private keys stay
        raise UserError(f"--out {e}") from None
    print(
        f"wrote {team} (public: every host) and {len(keys)} private keys in {out / 'keys'}/ "
        "(each only to the host that runs that process; docs/security.md)"
    )
    return 0


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be at least 1")
    return value


def cmd_sweep(args: argparse.Namespace) -> int:
    import os
    import time

    from copulacov.sweeps import load_sweep, run_sweep

    start = time.perf_counter()
    # Both refuse what cannot work before anything runs: load_sweep every trial's overrides, run_sweep its options.
    sweep = load_sweep(args.sweep, args.set or [], runs_per_trial=args.runs_per_trial)
    out = Path(args.out) if args.out else Path("results") / sweep.name
    try:
        outcome = run_sweep(
            sweep,
            out,
            workers=args.workers or os.cpu_count() or 1,
            resume=args.resume,
            executor=args.executor,
            scheduler=args.scheduler,
            progress=not (args.no_progress or args.quiet),
        )
    except OSError as e:
        raise UserError(f"{e.filename or args.out}: cannot write there ({e.strerror or e})") from None
    if args.quiet:
        return 0
    print(
        f"{sweep.name}: {len(sweep.trials)} trials x {sweep.runs_per_trial} runs: "
        f"{len(outcome.ran)} run now, {len(outcome.skipped)} kept from before, "
        f"{time.perf_counter() - start:.1f} s wall"
    )
    print(f"wrote {out}/runs/ and " + ", ".join(str(p) for p in outcome.report))
    return 0


def _add_mcap_options(command: argparse.ArgumentParser) -> None:
    from copulacov.mcap_export import DEFAULT_GRID_RATE_HZ

    group = command.add_argument_group("MCAP export (Foxglove, Lichtblick; docs/mcap.md)")
    group.add_argument("--mcap", metavar="FILE", help="also write the run's log as FILE.mcap")
    group.add_argument(
        "--mcap-grid-hz",
        type=_positive_hz,
        default=DEFAULT_GRID_RATE_HZ,
        metavar="HZ",
        help=f"fused-coverage grids per second of mission time in the MCAP file (default {DEFAULT_GRID_RATE_HZ:g})",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="copulacov",
        description="Multi-objective multi-robot coverage control with multiattribute utility copulas.",
    )
    parser.add_argument("--version", action="version", version=f"copulacov {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    run = sub.add_parser(
        "run",
        help="simulate a scenario in process and write summary.json, run.npz and figures",
        description="Simulate a scenario in process (the closed loop runs in C++) and write summary.json, "
        "run.npz and the paper's figures into the output folder.",
    )
    run.add_argument(
        "scenario",
        nargs="?",
        help="scenario TOML file, e.g. scenarios/paper_simulation.toml; or a finished run's folder or its "
        "summary.json, to run its recorded scenario again (as --from)",
    )
    run.add_argument(
        "--from",
        dest="from_run",
        metavar="RUN",
        help="run again the scenario a finished run recorded (its folder or summary.json), with its time limit; "
        "output to RUN-rerun unless --out",
    )
    run.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario value before validation, e.g. --set robots[0].heading_rad=2.3 "
        "--set simulation.map_sharing=all (repeatable)",
    )
    run.add_argument("--t-max", type=_positive_seconds, metavar="S", help="time limit in seconds")
    run.add_argument(
        "--out", metavar="DIR", help="output folder (default: results/<scenario name>, or <run folder>-rerun)"
    )
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    run.add_argument("--quiet", action="store_true", help="print only warnings and errors")
    _add_figure_format(run)
    run.set_defaults(handler=cmd_run)

    la = sub.add_parser(
        "launch",
        help="run the distributed system: motion-capture simulator, one process per robot, LCM logger",
        description="Start copulacov-mocap-sim, one copulacov-robot per robot and an LCM logger; wait for full "
        "coverage or the time limit; stop everything; write summary.json, run.npz, the figures and run.lcmlog.",
    )
    la.add_argument("scenario", help="scenario TOML file")
    la.add_argument(
        "--mode",
        choices=["realtime", "lockstep"],
        default="realtime",
        help="realtime: wall-clock rates, as on the testbed; lockstep: the simulator waits for every "
        "robot each step (reproduces `copulacov run` exactly)",
    )
    la.add_argument(
        "--isolated",
        action="store_true",
        help="run everything inside a private network namespace so no LCM traffic leaves the machine",
    )
    la.add_argument(
        "--viewer",
        action="store_true",
        help="show the live view (a window with a display, else PNG frames in OUT/view)",
    )
    la.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario value (repeatable)")
    la.add_argument("--t-max", type=_positive_seconds, metavar="S", help="time limit in seconds")
    la.add_argument("--out", metavar="DIR", help="output folder (default: results/<scenario>-<mode>)")
    la.add_argument("--lcm-url", metavar="URL", help="LCM provider URL, e.g. udpm://239.255.76.67:7667?ttl=1")
    la.add_argument("--no-plots", action="store_true", help="skip the figures")
    la.add_argument("--quiet", action="store_true", help="no header, status line or summary: only warnings and errors")
    _add_figure_format(la)
    la.add_argument(
        "--insecure",
        action="store_true",
        help="run unsigned (by default each process gets fresh keys and only the team's signed messages "
        "count, docs/security.md); needed for an unsigned run whose --lcm-url leaves the machine",
    )
    la.add_argument("--keys", metavar="DIR", help="a lab's keys (copulacov keys) instead of fresh ones for the run")
    mocap = la.add_argument_group("motion-capture simulator (real time)")
    mocap.add_argument("--mocap-rate-hz", type=_positive_hz, metavar="HZ", help="frame rate (default 100)")
    mocap.add_argument(
        "--mocap-noise-m", type=_non_negative, metavar="M", help="Gaussian position noise, standard deviation"
    )
    mocap.add_argument(
        "--mocap-noise-rad", type=_non_negative, metavar="RAD", help="Gaussian heading noise, standard deviation"
    )
    mocap.add_argument(
        "--mocap-dropout", type=_probability, metavar="P", help="probability a robot is untracked in a frame"
    )
    mocap.add_argument("--mocap-pause-at", type=_non_negative, metavar="S", help="stop broadcasting at this time ...")
    mocap.add_argument("--mocap-pause-for", type=_non_negative, metavar="S", help="... for this long")
    faults = la.add_argument_group("fault injection (real time)")
    faults.add_argument(
        "--emulate-loss",
        type=_probability_percent,
        metavar="PERCENT",
        help="drop this share of all UDP datagrams (nftables, with --isolated)",
    )
    faults.add_argument("--kill-robot", action="append", metavar="ID@S", help="kill robot ID's process at S seconds")
    faults.add_argument("--restart-robot", action="append", metavar="ID@S", help="start robot ID again at S seconds")
    _add_mcap_options(la)
    la.set_defaults(handler=cmd_launch, argv=None, team=None)

    rp = sub.add_parser(
        "replay",
        help="rebuild summary, arrays and figures from a run.lcmlog",
        description="Rebuild summary.json, run.npz and the figures from an LCM log of `copulacov launch`.",
    )
    rp.add_argument("log", help="LCM log file (run.lcmlog)")
    rp.add_argument("--scenario", help="scenario file (default: the one recorded in the log)")
    rp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario value (repeatable)")
    rp.add_argument("--out", metavar="DIR", help="output folder (default: <log name>-replay next to the log)")
    rp.add_argument("--no-plots", action="store_true", help="skip the figures")
    rp.add_argument("--quiet", action="store_true", help="print only warnings and errors")
    _add_figure_format(rp)
    rp.add_argument("--team", metavar="FILE", help="a signed run's team file (default: team.toml beside the log)")
    rp.add_argument("--video", metavar="FILE", help="also render the run as FILE.gif (or FILE.mp4 with ffmpeg)")
    rp.add_argument(
        "--video-every",
        type=_positive_seconds,
        default=0.25,
        metavar="S",
        help="mission seconds between video frames (default 0.25)",
    )
    rp.add_argument(
        "--fps",
        type=_positive_rate,
        metavar="N",
        help="video playback frames per second (default 1 / --video-every: the run's own pace)",
    )
    _add_mcap_options(rp)
    rp.set_defaults(handler=cmd_replay)

    pl = sub.add_parser(
        "plot",
        help="draw a run's figures again from its run.npz",
        description="Draw the five figures of a run from its run.npz (docs/run_format.md), checked field by field.",
    )
    pl.add_argument("run", help="run.npz, or the folder that holds it")
    pl.add_argument("--out", metavar="DIR", help="folder for the figures (default: the one of run.npz)")
    pl.add_argument("--title", help="prefix of every figure's title (default: the scenario of summary.json)")
    _add_figure_format(pl)
    pl.set_defaults(handler=cmd_plot)

    vw = sub.add_parser(
        "view",
        help="live view of a running system (fused coverage, robots, radii)",
        description="Live view like the paper's Fig. 12: an interactive window when a display is "
        "available, otherwise PNG frames (--frames DIR).",
    )
    vw.add_argument("--scenario", required=True, help="the scenario the robots run")
    vw.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario value (repeatable)")
    vw.add_argument("--lcm-url", metavar="URL", help="LCM provider URL (default: the launcher's)")
    vw.add_argument("--frames", metavar="DIR", help="write PNG frames into DIR instead of opening a window")
    vw.add_argument("--every", type=_positive_seconds, default=1.0, metavar="S", help="seconds between frames")
    vw.add_argument("--duration", type=_positive_seconds, metavar="S", help="stop after this many seconds")
    vw.add_argument("--team", metavar="FILE", help="show only what this team signed (a signed run's team.toml)")
    vw.set_defaults(handler=cmd_view)

    ks = sub.add_parser(
        "keys",
        help="make a team's keys for a lab (several hosts): team.toml and one key per process",
        description="Writes DIR/team.toml (every sender's id, role and public key; give it to every "
        "host) and DIR/keys/<name>.key (private, mode 0600; give each only to the host that runs that "
        "process): robot0 … robotN-1, mocap, launcher and, with --bridge, bridge (docs/security.md).",
    )
    ks.add_argument("--robots", type=_positive_int, required=True, help="number of robots")
    ks.add_argument("--out", metavar="DIR", required=True, help="folder to write into (must not hold keys yet)")
    ks.add_argument("--bridge", action="store_true", help="also a key for the ROS bridge")
    ks.set_defaults(handler=cmd_keys)

    sw = sub.add_parser(
        "sweep",
        help="run a parameter sweep (trials x seeded perturbed runs) and write a report table",
        description="Run every trial of a sweep file (a list of trials or a grid of scenario overrides), "
        "runs_per_trial times each with seeded perturbations of the initial conditions; write each run to "
        "OUT/runs/trial-XXX/run-YYY.json as it finishes and the report OUT/table.csv, OUT/table.md and "
        "OUT/coverage_times.png at the end. Ctrl-C stops cleanly; --resume continues.",
    )
    sw.add_argument("sweep", help="sweep TOML file, e.g. sweeps/paper_table3.toml")
    sw.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario value in every run (repeatable), e.g. safety.enabled=false",
    )
    sw.add_argument(
        "--runs-per-trial",
        type=_positive_int,
        metavar="N",
        help="runs of every trial instead of the file's runs_per_trial (run r keeps its draws)",
    )
    sw.add_argument(
        "--workers", type=_positive_int, metavar="N", help="parallel simulations (threads; default: the number of CPUs)"
    )
    sw.add_argument("--out", metavar="DIR", help="output folder (default: results/<sweep name>)")
    sw.add_argument(
        "--resume",
        action="store_true",
        help="keep the runs already finished in OUT and run only the missing or invalid ones",
    )
    sw.add_argument(
        "--executor",
        choices=["local", "dask"],
        default="local",
        help="local threads (default) or a Dask cluster (pip install copulacov[dask])",
    )
    sw.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    sw.add_argument("--quiet", action="store_true", help="no progress bar or report lines: only warnings and errors")
    sw.set_defaults(handler=cmd_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse reports its own usage errors with exit code 2
    from copulacov import ScenarioError
    from copulacov.launch import LaunchOptionError
    from copulacov.paths import shorten
    from copulacov.sweeps import SweepError

    try:
        code: int = args.handler(args)
        return code
    except (ScenarioError, SweepError, LaunchOptionError, UserError) as e:
        print(f"copulacov: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as e:
        print(f"copulacov: {e or 'interrupted'}", file=sys.stderr)
        return 130
    except OSError as e:
        # A path the checks above did not foresee (a full disk, a folder removed meanwhile): still one line.
        where = shorten(str(e.filename)) + ": " if e.filename else ""
        print(f"copulacov: error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
