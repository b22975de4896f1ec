"""Several "hosts" on one machine: network namespaces joined by veth pairs to a bridge, as computers to a switch.

The bridge lives in the caller's own network namespace, which must be a private one (``unshare -n``: see
:func:`copulacov.nodes.isolated_command`), so that nothing reaches the machine's real network. Each host is a
network namespace held by a ``sleep`` process; a command runs on a host through ``nsenter --net``. Every holder
gets SIGTERM when the process that made it dies (however it dies), and a namespace ends with its last process,
so no host outlives its LAN. Linux only, as root.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass, field

from copulacov.nodes import die_with_parent

IP = shutil.which("ip") or "/usr/sbin/ip"
NFT = shutil.which("nft") or "/usr/sbin/nft"
NSENTER = shutil.which("nsenter") or "/usr/bin/nsenter"
UNSHARE = shutil.which("unshare") or "/usr/bin/unshare"
MULTICAST_ROUTE = "224.0.0.0/4"
NAMESPACE_START_TIMEOUT_S = 30.0


def run(argv: list[str], stdin: str | None = None) -> str:
    """Runs argv, returns its output; RuntimeError naming the command and its words when it fails."""
    proc = subprocess.run(argv, input=stdin, capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return proc.stdout


def _net_namespace_of(pid: int | str) -> str:
    return os.readlink(f"/proc/{pid}/ns/net")


@dataclass
class Host:
    """A computer on the LAN: its own network namespace, its end of a veth pair, an IPv4 address."""

    name: str
    address: str
    holder: subprocess.Popen[bytes] = field(repr=False)

    @property
    def net_namespace(self) -> str:
        return f"/proc/{self.holder.pid}/ns/net"

    def prefix(self) -> list[str]:
        """Words that run the command after them on this host."""
        return [NSENTER, f"--net={self.net_namespace}", "--"]

    def run(self, argv: list[str], stdin: str | None = None) -> str:
        return run([*self.prefix(), *argv], stdin)

    def drop_incoming_udp(self, percent: int) -> None:
        """Drops ``percent`` % of the UDP datagrams arriving at this host (nftables, its input hook), counted."""
        rules = (
            "add table inet lan_loss\n"
            "add chain inet lan_loss input { type filter hook input priority 0; }\n"
            f"add rule inet lan_loss input meta l4proto udp numgen random mod 100 < {percent} counter drop\n"
        )
        self.run([NFT, "-f", "-"], stdin=rules)

    def dropped_datagrams(self) -> int:
        """How many datagrams :meth:`drop_incoming_udp` dropped so far."""
        return sum(self._counted_rules("lan_loss").values())

    def count_udp_from(self, addresses: list[str]) -> None:
        """Counts the UDP datagrams arriving at this host from each of ``addresses`` (:meth:`udp_from`)."""
        rules = [
            "add table inet lan_senders",
            "add chain inet lan_senders input { type filter hook input priority 0; }",
        ]
        rules += [f"add rule inet lan_senders input ip saddr {a} meta l4proto udp counter" for a in addresses]
        self.run([NFT, "-f", "-"], stdin="\n".join(rules) + "\n")

    def udp_from(self) -> dict[str, int]:
        """How many UDP datagrams arrived from each address that :meth:`count_udp_from` counts."""
        return self._counted_rules("lan_senders")

    def _counted_rules(self, table: str) -> dict[str, int]:
        """Packets counted by each rule of ``table``, by the value its first match compares with (or "")."""
        import json

        listing = json.loads(self.run([NFT, "-j", "list", "table", "inet", table]))
        counts: dict[str, int] = {}
        for item in listing["nftables"]:
            if "rule" not in item:
                continue
            exprs = item["rule"]["expr"]
            matched = next((str(e["match"]["right"]) for e in exprs if "match" in e), "")
            packets = sum(e["counter"]["packets"] for e in exprs if "counter" in e)
            counts[matched] = counts.get(matched, 0) + packets
        return counts


class Lan:
    """A bridge ``bridge_name`` in this network namespace at ``subnet.1/24``, and the hosts added to it.

    Multicast goes out of each host's veth (route 224.0.0.0/4) and the bridge floods it to every port (no IGMP
    snooping, so that no group depends on a querier), as an unmanaged switch does; this namespace takes part
    too, through the bridge's own interface, as the lab's control computer. Use as a context manager: leaving
    it ends every host.
    """

    def __init__(self, subnet: str = "10.76.0", bridge_name: str = "lan0") -> None:
        self.subnet = subnet
        self.bridge = bridge_name
        self.hosts: list[Host] = []
        run([IP, "link", "set", "lo", "up"])
        run([IP, "link", "add", "name", bridge_name, "type", "bridge", "mcast_snooping", "0"])
        run([IP, "addr", "add", f"{subnet}.1/24", "dev", bridge_name])
        run([IP, "link", "set", bridge_name, "up"])
        run([IP, "route", "replace", MULTICAST_ROUTE, "dev", bridge_name])

    def add_host(self, name: str) -> Host:
        """A new host ``name`` (at most 10 characters: interface names derive from it), joined to the bridge."""
        holder = subprocess.Popen(
            [UNSHARE, "-n", "sleep", "infinity"], stdin=subprocess.DEVNULL, preexec_fn=die_with_parent
        )
        host = Host(name, f"{self.subnet}.{len(self.hosts) + 2}", holder)
        self.hosts.append(host)
        own = _net_namespace_of("self")
        deadline = time.monotonic() + NAMESPACE_START_TIMEOUT_S
        while _net_namespace_of(holder.pid) == own:  # until unshare has made the namespace and gone on to sleep
            if holder.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"host {name}: unshare -n did not start (exit code {holder.poll()})")
            time.sleep(0.01)
        outside, inside = f"{name}-br", f"{name}-eth"
        run([IP, "link", "add", "name", outside, "type", "veth", "peer", "name", inside])
        run([IP, "link", "set", inside, "netns", str(holder.pid)])
        run([IP, "link", "set", outside, "master", self.bridge])
        run([IP, "link", "set", outside, "up"])
        host.run([IP, "link", "set", "lo", "up"])
        host.run([IP, "addr", "add", f"{host.address}/24", "dev", inside])
        host.run([IP, "link", "set", inside, "up"])
        host.run([IP, "route", "add", MULTICAST_ROUTE, "dev", inside])
        return host

    def close(self) -> None:
        """Ends every host (its namespace, and its veth pair with it)."""
        for host in self.hosts:
            if host.holder.poll() is None:
                host.holder.terminate()
        for host in self.hosts:
            try:
                host.holder.wait(10)
            except subprocess.TimeoutExpired:
                host.holder.kill()
                host.holder.wait()

    def __enter__(self) -> Lan:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
