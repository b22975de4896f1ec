"""A launch spread over three hosts of a virtual LAN (virtual_lan.py), as README's "On a lab network" describes.

    python several_hosts_run.py SCENARIO OUT --mode lockstep|realtime [--t-max S] [--set KEY=VALUE ...]
                                [--loss-percent P]

Host ``mocap`` runs the motion-capture simulator and the LCM logger, host ``hostb`` robot 0, host ``hostc`` the
other robots; this process is the launcher, on the bridge. Every process uses LCM URLs with ``ttl=1``, the main
one and the map one, and signs with its own key (copulacov.launch makes them). ``--loss-percent`` drops that
share of the UDP datagrams arriving at ``hostc``. Prints one JSON line: each process's host address, the UDP
datagrams each host received from each other host, and how many the loss rule dropped. Runs only in a private
network namespace (``unshare -n``), never on the machine's own network.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from copulacov.launch import DEFAULT_LCM_URL, DEFAULT_MAP_LCM_URL, launch
from copulacov.scenario import load_scenario
from virtual_lan import Lan

# One hop: across the bridge, never past a router.
LAN_LCM_URL = DEFAULT_LCM_URL.replace("ttl=0", "ttl=1")
LAN_MAP_LCM_URL = DEFAULT_MAP_LCM_URL.replace("ttl=0", "ttl=1")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("out")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), required=True)
    parser.add_argument("--t-max", type=float)
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    parser.add_argument("--loss-percent", type=int, default=0)
    args = parser.parse_args()
    if os.readlink("/proc/self/ns/net") == os.readlink(f"/proc/{os.getppid()}/ns/net"):
        sys.exit("several_hosts_run.py: run it in a private network namespace (unshare -n), not its caller's")
    assert "ttl=1" in LAN_LCM_URL and "ttl=1" in LAN_MAP_LCM_URL
    robots = len(load_scenario(args.scenario, args.overrides).robots)
    with Lan() as lan:
        mocap, host_b, host_c = lan.add_host("mocap"), lan.add_host("hostb"), lan.add_host("hostc")
        placement = {"mocap": mocap, "logger": mocap, "robot0": host_b}
        placement.update({f"robot{i}": host_c for i in range(1, robots)})
        hosts = (mocap, host_b, host_c)
        for host in hosts:
            host.count_udp_from([other.address for other in hosts if other is not host])
        if args.loss_percent:
            host_c.drop_incoming_udp(args.loss_percent)
        launch(
            args.scenario,
            args.out,
            mode=args.mode,
            t_max=args.t_max,
            overrides=args.overrides,
            lcm_url=LAN_LCM_URL,
            map_lcm_url=LAN_MAP_LCM_URL,
            plots=False,
            progress=False,
            command_prefixes={role: host.prefix() for role, host in placement.items()},
        )
        report = {
            "hosts": {role: host.address for role, host in placement.items()},
            "udp_from": {host.address: host.udp_from() for host in hosts},
            "dropped_at_hostc": host_c.dropped_datagrams() if args.loss_percent else 0,
        }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
