"""CPU share of each robot process in a real-time launch, signed (the default) against unsigned (--insecure),
measured in the same invocation: a share of one core = (user + system CPU time) / the process's wall life.

    .venv/bin/python bench/node_cpu.py [--scenario scenarios/experiment1.toml] [--t-max 20] [--repeats 1]

Every launch runs --isolated (a private network namespace), so no datagram leaves the machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TICKS = os.sysconf("SC_CLK_TCK")


def robot_processes() -> dict[int, tuple[float, float]]:
    """pid: (CPU seconds, start seconds since boot) of every copulacov-robot process."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if b"copulacov-robot" not in (entry / "cmdline").read_bytes().split(b"\0")[0]:
                continue
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        found[int(entry.name)] = ((int(fields[11]) + int(fields[12])) / TICKS, int(fields[19]) / TICKS)
    return found


def uptime() -> float:
    return float(Path("/proc/uptime").read_text().split()[0])


def launch_shares(scenario: str, t_max: float, insecure: bool, extra: list[str]) -> list[float]:
    seen: dict[int, tuple[float, float, float]] = {}  # pid: (cpu s, start, last seen)
    with tempfile.TemporaryDirectory() as out:
        argv = [
            sys.executable,
            "-m",
            "copulacov",
            "launch",
            scenario,
            "--isolated",
            "--t-max",
            str(t_max),
            "--no-plots",
            "--out",
            out,
            *extra,
        ] + (["--insecure"] if insecure else [])
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        while proc.poll() is None:
            now = uptime()
            for pid, (cpu, start) in robot_processes().items():
                seen[pid] = (cpu, start, now)
            time.sleep(0.2)
        if proc.returncode != 0:
            raise SystemExit(f"launch failed: {proc.stderr.read().decode()[-2000:]}")
    return [cpu / (last - start) for cpu, start, last in seen.values() if last - start > 1.0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenarios/experiment1.toml")
    parser.add_argument("--t-max", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--lcm-url", help="passed to copulacov launch")
    args = parser.parse_args()
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ),
        "?",
    )
    print(f"CPU: {cpu}, {os.cpu_count()} cores; {args.scenario}, {args.t_max:g} s real time each")
    extra = ["--lcm-url", args.lcm_url] if args.lcm_url else []
    results = {"unsigned": [], "signed": []}
    for _ in range(args.repeats):  # alternated, so that a change of load hits both alike
        results["unsigned"] += launch_shares(args.scenario, args.t_max, insecure=True, extra=extra)
        results["signed"] += launch_shares(args.scenario, args.t_max, insecure=False, extra=extra)
    for name, shares in results.items():
        print(
            f"{name:9s} robot processes: median {100 * statistics.median(shares):.2f} % of a core, "
            f"max {100 * max(shares):.2f} % ({len(shares)} processes)"
        )
    ratio = statistics.median(results["signed"]) / statistics.median(results["unsigned"])
    print(f"signed / unsigned (medians): {ratio:.2f}")


if __name__ == "__main__":
    main()
