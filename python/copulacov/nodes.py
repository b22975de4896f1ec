"""Locating the LCM executables that `pip install .` installs, and private network namespaces."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

__all__ = ["check_lcm_url", "node_executable", "isolated_command", "in_isolated_namespace"]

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


def isolated_command(argv: list[str], own_pids: bool = False) -> list[str]:
    """``argv`` wrapped to run in a private network namespace whose loopback carries LCM's multicast, so that
    nothing leaves the machine (root: ``unshare -n``; other users: ``unshare -rn``). With ``own_pids``, also in a
    private PID namespace whose init is argv: when it ends, the kernel ends every process it started, and when
    unshare dies its child gets SIGTERM (--kill-child), so nothing outlives the command. (/proc still shows the
    host's PIDs there: a program that matches its own PID against /proc must not use it.)"""
    unshare = shutil.which("unshare")
    ip = shutil.which("ip") or "/usr/sbin/ip"
    if not unshare:
        raise FileNotFoundError("unshare not found (Debian package util-linux)")
    flags = "-n" if os.geteuid() == 0 else "-rn"
    inner = f'{ip} link set lo up && {ip} route add 224.0.0.0/4 dev lo && exec "$@"'
    pids = ["--pid", "--fork", "--kill-child=SIGTERM"] if own_pids else []
    return [unshare, flags, *pids, "sh", "-c", inner, "sh", *argv]


def die_with_parent(sig: int = 15) -> None:
    """For subprocess.Popen(preexec_fn=...): the child gets `sig` (SIGTERM) when the process that started it dies,
    even by SIGKILL (Linux PR_SET_PDEATHSIG, which follows the starting thread: start children from the main
    thread)."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    PR_SET_PDEATHSIG = 1
    libc.prctl(PR_SET_PDEATHSIG, sig, 0, 0, 0)


LCM_PROVIDERS = ("udpm", "mpudpm", "tcpq", "memq", "file")


def check_lcm_url(url: str, option: str = "--lcm-url") -> None:
    """Raises ValueError (one line naming the option and the URL) unless LCM can open ``url`` here."""
    import lcm

    scheme, sep, _ = url.partition("://")
    if not sep or scheme not in LCM_PROVIDERS:
        raise ValueError(
            f"{option} {url}: not an LCM provider URL (one of {', '.join(p + '://' for p in LCM_PROVIDERS)},"
            " e.g. udpm://239.255.76.67:7667?ttl=0)"
        )
    import tempfile

    # LCM's C library says why on file descriptor 2: keep its words for the one line.
    with tempfile.TemporaryFile() as said:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(said.fileno(), 2)
        try:
            lcm.LCM(url)
            failed = False
        except RuntimeError:
            failed = True
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        said.seek(0)
        words = " ".join(said.read().decode(errors="replace").split())
    if failed:
        raise ValueError(f"{option} {url}: LCM cannot open it ({words or 'no reason given'})")
