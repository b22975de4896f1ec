"""The distributed system on a lab network: the motion-capture simulator and the logger on one host, robot 0 on a
second, robots 1 and 2 on a third, joined by a switch, with LCM URLs of ``ttl=1`` and signed envelopes (README,
"On a lab network"). The hosts are network namespaces on a bridge (virtual_lan.py) inside a private namespace,
so nothing reaches the machine's real network; several_hosts_run.py places the launcher's processes on them.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import copulacov
from netns_helpers import assert_connected_maps_agree, assert_launch_equals_run, read_statuses, requires_namespaces
from virtual_lan import IP, NFT, NSENTER

HERE = Path(__file__).parent
DRIVER = HERE / "several_hosts_run.py"
SMALL_TEAM = HERE / "scenarios" / "small_team.toml"
RUN_TIMEOUT_S = 600.0
EXIT_TIMEOUT_S = 30.0


def _why_no_virtual_lan() -> str | None:
    """Why hosts on a virtual LAN cannot be made here, or None when they can."""
    if os.geteuid() != 0:
        return "hosts on a virtual LAN need root (veth pairs and a bridge in a network namespace)"
    for tool in (IP, NFT, NSENTER):
        if not os.access(tool, os.X_OK):
            return f"{tool} is missing (iproute2, nftables, util-linux)"
    probe = subprocess.run(
        [
            "unshare",
            "-n",
            "sh",
            "-c",
            f"{IP} link add name probe0 type bridge && {IP} link add name probe1 type veth peer name probe2"
            f" && {NFT} add table inet probe",
        ],
        capture_output=True,
        text=True,
    )
    if probe.returncode != 0:
        return f"no bridge, veth pair or nftables in a private network namespace: {probe.stderr.strip()}"
    return None


WHY_NO_VIRTUAL_LAN = _why_no_virtual_lan()
pytestmark = [
    requires_namespaces,
    pytest.mark.skipif(WHY_NO_VIRTUAL_LAN is not None, reason=str(WHY_NO_VIRTUAL_LAN)),
]


def _named_namespaces() -> str:
    return subprocess.run([IP, "netns", "list"], capture_output=True, text=True).stdout


def _session_alive(session_id: int) -> bool:
    try:
        os.killpg(session_id, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.fixture
def several_hosts():
    """Runs several_hosts_run.py with the given arguments in a private network namespace and returns its report;
    asserts that it left no process (so no host namespace: each ends with its last process) and no named
    namespace. Its finalizer kills whatever a failed run left behind."""
    from copulacov.nodes import isolated_command

    package_dir = str(Path(copulacov.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [package_dir, os.environ.get("PYTHONPATH")])))
    started: list[subprocess.Popen[str]] = []
    namespaces_before = _named_namespaces()

    def run(*args: object) -> dict:
        argv = isolated_command([sys.executable, str(DRIVER), *map(str, args)])
        proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True
        )
        started.append(proc)
        stdout, stderr = proc.communicate(timeout=RUN_TIMEOUT_S)
        assert proc.returncode == 0, stderr[-3000:]
        deadline = time.monotonic() + EXIT_TIMEOUT_S
        while _session_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _session_alive(proc.pid), "a process of the run outlived it"
        assert _named_namespaces() == namespaces_before
        return json.loads(stdout.strip().splitlines()[-1])

    yield run
    for proc in started:
        if _session_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def test_lockstep_across_hosts_equals_copulacov_run(several_hosts, copulacov_cli, tmp_path):
    out = tmp_path / "lockstep"
    report = several_hosts(SMALL_TEAM, out, "--mode", "lockstep", "--t-max", 8)
    hosts = report["hosts"]
    assert hosts["mocap"] == hosts["logger"] and len({hosts["mocap"], hosts["robot0"], hosts["robot1"]}) == 3
    assert hosts["robot1"] == hosts["robot2"]
    heard = report["udp_from"]  # receiving host → sending host → datagrams
    for receiver in (hosts["mocap"], hosts["robot0"], hosts["robot1"]):
        senders = heard[receiver]
        assert len(senders) == 2 and all(count > 0 for count in senders.values()), heard
    # Poses, commands, statuses and maps crossed the switch, and the run is `copulacov run`'s to the bit.
    _, summary = assert_launch_equals_run(out, SMALL_TEAM, [], 8.0)
    assert summary["mode"] == "lockstep" and summary["signed"] is True
    # Every process took every envelope it heard from the other hosts as genuine.
    assert summary["refused_envelopes"] == [{}, {}, {}], summary["refused_envelopes"]
    # The log, written on the first host, holds the scenario the launcher published from the switch's side, and
    # replays with the team's public keys alone.
    proc = copulacov_cli("replay", out / "run.lcmlog", "--out", tmp_path / "replay", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(np.load(tmp_path / "replay" / "run.npz")["poses"], np.load(out / "run.npz")["poses"])


def test_realtime_across_hosts_with_a_lossy_link_keeps_maps_converged(several_hosts, tmp_path):
    out = tmp_path / "realtime"
    # In range of each other throughout, so that every sample compares maps that synchronise.
    radius = ["--set", "robot_defaults.communication_radius_m=5"]
    report = several_hosts(SMALL_TEAM, out, "--mode", "realtime", "--t-max", 10, "--loss-percent", 20, *radius)
    assert report["dropped_at_hostc"] > 0  # the third host's link lost datagrams
    assert all(count > 0 for senders in report["udp_from"].values() for count in senders.values()), report
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "realtime" and summary["signed"] is True
    assert summary["covered_fraction"] > 0.0
    assert all(b > 0 for b in summary["map_sync_bytes_per_robot"]), summary["map_sync_bytes_per_robot"]
    statuses, frames = read_statuses(out / "run.lcmlog")
    assert frames and {st.robot_id for _, st in statuses} == {0, 1, 2}
    # The robot alone on its host and the two behind the lossy link keep each other's maps as the single-host
    # loss test requires.
    assert_connected_maps_agree(statuses, copulacov.load_scenario(SMALL_TEAM, [radius[1]]))
