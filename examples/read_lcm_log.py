"""Reading the LCM log of a distributed run: its channels, the robots' statuses, a replay and an MCAP file.

    python examples/read_lcm_log.py results/experiment1-lockstep/run.lcmlog
    python examples/read_lcm_log.py                # first launches a short isolated lockstep run (Linux, root
                                                   # or unprivileged user namespaces) and reads its log

``copulacov launch`` logs every message the motion-capture simulator and the robot processes exchange
(``run.lcmlog``; signed envelopes, with ``team.toml`` beside it to check them). This script counts the messages
per channel, decodes the robots' statuses with the types of ``copulacov_msgs``, rebuilds the run with
``copulacov.replay.replay`` (in lockstep it equals ``copulacov run`` of the same scenario), and writes the log as
MCAP for Foxglove or Lichtblick (docs/mcap.md).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import copulacov
from copulacov.mcap_export import write_mcap
from copulacov.replay import log_events, replay

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_simulation.toml"


def launch_short_run(out: Path, t_max_s: float) -> Path:
    """A lockstep run of the paper scenario in a private network namespace; returns its log."""
    command = [sys.executable, "-m", "copulacov", "launch", str(SCENARIO), "--isolated", "--mode", "lockstep"]
    command += ["--t-max", str(t_max_s), "--out", str(out), "--no-plots", "--quiet"]
    subprocess.run(command, check=True)
    return out / "run.lcmlog"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", nargs="?", type=Path, help="a run.lcmlog (default: launch a short run first)")
    parser.add_argument("--t-max", type=float, default=10.0, help="mission seconds of the short run (default 10)")
    args = parser.parse_args(argv)

    scratch = Path(tempfile.mkdtemp(prefix="copulacov-log-"))
    try:
        log = args.log or launch_short_run(scratch / "run", args.t_max)

        # 1. Every message, as the nodes take it (signatures checked against team.toml beside the log).
        per_channel = Counter(event.channel for event in log_events(log))
        for channel, count in sorted(per_channel.items()):
            print(f"{channel:28s} {count:6d} messages")

        # 2. One robot's statuses, decoded.
        from copulacov_msgs import robot_status_t

        statuses = [robot_status_t.decode(e.data) for e in log_events(log) if e.channel == "COPULACOV_STATUS_0"]
        goals = np.array([s.goal for s in statuses if s.active])
        print(f"robot 0: {len(statuses)} statuses, goal from {goals[0]:.4g} to {goals[-1]:.4g}")

        # 3. The run rebuilt from the log: the same Result as copulacov.simulate gives.
        result = replay(log)
        print(f"replay: {100 * result.summary['covered_fraction']:.2f} % covered in {result.summary['steps']} steps")
        if result.summary.get("mode") == "lockstep":
            alone = copulacov.simulate(result.scenario, t_max=result.summary["simulated_s"])
            same = np.array_equal(alone.poses, result.poses)
            print(f"lockstep poses equal to copulacov.simulate's: {same}")

        # 4. The log as MCAP, for robotics viewers.
        topics = write_mcap(log, scratch / "run.mcap")
        print(f"MCAP: {sum(topics.values())} messages on {len(topics)} topics, e.g. " + ", ".join(sorted(topics)[:4]))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
