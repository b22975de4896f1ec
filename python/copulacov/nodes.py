"""Locating the LCM executables that `pip install .` installs, and private network namespaces."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

__all__ = ["node_executable", "isolated_command", "in_isolated_namespace"]

ISOLATED_ENV = "COPULACOV_ISOLATED"


def node_executable(name: str) -> str:
    """Path of a copulacov node (``copulacov-robot``, ``copulacov-mocap-sim``).

    Looks in $COPULACOV_NODE_DIR (a development build), next to this Python, then on PATH.
    """
    candidates = []
    if os.environ.get("COPULACOV_NODE_DIR"):
        candidates.append(Path(os.environ["COPULACOV_NODE_DIR"]) / name)
    candidates.append(Path(sys.executable).parent / name)
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return str(c)
    found = shutil.which(name)
    if found:
        return found
    raise FileNotFoundError(f"{name} not found: install copulacov with `pip install .` (it builds the nodes)")


def in_isolated_namespace() -> bool:
    return os.environ.get(ISOLATED_ENV) == "1"


def isolated_command(argv: list[str]) -> list[str]:
    """``argv`` wrapped to run in a private network namespace whose loopback carries LCM's multicast, so that
    nothing leaves the machine (root: ``unshare -n``; other users: ``unshare -rn``)."""
    unshare = shutil.which("unshare")
    ip = shutil.which("ip") or "/usr/sbin/ip"
    if not unshare:
        raise FileNotFoundError("unshare not found (Debian package util-linux)")
    flags = "-n" if os.geteuid() == 0 else "-rn"
    inner = f"{ip} link set lo up && {ip} route add 224.0.0.0/4 dev lo && exec \"$@\""
    return [unshare, flags, "sh", "-c", inner, "sh", *argv]
