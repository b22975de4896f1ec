"""The ``copulacov`` command line.

Every user mistake (a bad scenario, option or path) ends with one line on stderr and exit code 2; no
traceback is shown for it.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

EXIT_USAGE = 2


class UserError(Exception):
    """A mistake in the command line or its inputs, reported as one line with exit code 2."""


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a positive number of seconds")
    return value


def _format_summary(summary: dict) -> str:
    def fmt(value, unit="", digits=3):
        if value is None:
            return "not reached" if unit == " s" else "-"
        return f"{value:.{digits}g}{unit}" if isinstance(value, float) else f"{value}{unit}"

    lines = [
        f"coverage time      {fmt(summary['coverage_time_s'], ' s', 4)}",
        f"covered            {100 * summary['covered_fraction']:.2f} %",
        f"proximity (pairs)  {100 * summary['proximity_fraction']:.1f} % of samples",
        f"connected graph    {100 * summary['connected_fraction']:.1f} % of samples",
        f"collisions         {summary['collisions']}",
        f"min distances      robots {fmt(summary['min_robot_distance'], ' m')}, "
        f"obstacles {fmt(summary['min_obstacle_distance'], ' m')}",
        f"simulated          {summary['simulated_s']:.1f} s in {summary['steps']} steps, "
        f"{summary['wall_s']:.3f} s wall ({summary['realtime_factor']:.0f}x real time)",
    ]
    return "\n".join(lines)


def cmd_run(args: argparse.Namespace) -> int:
    from copulacov.scenario import load_scenario
    from copulacov.simulation import simulate

    scenario = load_scenario(args.scenario, args.set or [])
    out = Path(args.out) if args.out else Path("results") / (scenario.name or Path(args.scenario).stem)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    result = simulate(scenario, t_max=args.t_max)
    result.summary["overrides"] = list(args.set or [])
    try:
        written = result.save(out, plots=not args.no_plots)
    except OSError as e:
        raise UserError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    print(f"{scenario.name or args.scenario}: {scenario.source}")
    print(_format_summary(result.summary))
    print(f"wrote {len(written)} files to {out}/: " + ", ".join(p.name for p in written))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="copulacov",
        description="Multi-objective multi-robot coverage control with multiattribute utility copulas.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    run = sub.add_parser(
        "run",
        help="simulate a scenario in process and write summary.json, run.npz and figures",
        description="Simulate a scenario in process (the closed loop runs in C++) and write summary.json, "
        "run.npz and the paper's figures into the output folder.",
    )
    run.add_argument("scenario", help="scenario TOML file, e.g. scenarios/paper_simulation.toml")
    run.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario value before validation, e.g. --set robots[0].heading_rad=2.3 "
        "--set simulation.map_sharing=all (repeatable)",
    )
    run.add_argument("--t-max", type=_positive_seconds, metavar="S", help="time limit in seconds")
    run.add_argument("--out", metavar="DIR", help="output folder (default: results/<scenario name>)")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    run.set_defaults(handler=cmd_run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse reports its own usage errors with exit code 2
    from copulacov import ScenarioError

    try:
        return args.handler(args)
    except (ScenarioError, UserError) as e:
        print(f"copulacov: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("copulacov: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
