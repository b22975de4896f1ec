"""Helpers of the multi-process tests: every run happens inside a private network namespace."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


def _namespaces_work() -> bool:
    if not shutil.which("unshare"):
        return False
    flags = "-n" if os.geteuid() == 0 else "-rn"
    probe = subprocess.run(["unshare", flags, "sh", "-c", "ip link set lo up"], capture_output=True)
    return probe.returncode == 0


requires_namespaces = pytest.mark.skipif(
    not _namespaces_work(), reason="private network namespaces (unshare -n / -rn) are not available here"
)


def run_copulacov(*args: object, timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m copulacov ARGS`` with its output captured (``launch --isolated`` makes its own namespace)."""
    return subprocess.run(
        [sys.executable, "-m", "copulacov", *map(str, args)], capture_output=True, text=True, timeout=timeout
    )


def in_namespace(argv: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    """Runs argv inside a fresh private network namespace with multicast routed over loopback."""
    from copulacov.nodes import isolated_command

    return subprocess.run(isolated_command(argv), capture_output=True, text=True, timeout=timeout)
