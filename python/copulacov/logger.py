"""A standard LCM logger (the file reads with ``lcm-logplayer`` and ``lcm.EventLog``) that never drops a
message because its handler fell behind: unlike ``lcm-logger``, whose subscription queue holds 30 messages,
its queue is unbounded in practice, which lockstep runs (thousands of messages per second) need on a busy
machine.

    python -m copulacov.logger FILE [--lcm-url URL]      (stops on SIGINT or SIGTERM)
"""

from __future__ import annotations

import argparse
import signal
import sys
import time


def main(argv: list[str] | None = None) -> int:
    import lcm

    parser = argparse.ArgumentParser(prog="python -m copulacov.logger", description=__doc__.splitlines()[0])
    parser.add_argument("file", help="log file to write (overwritten)")
    parser.add_argument("--lcm-url", help="LCM provider URL (default: $LCM_DEFAULT_URL)")
    args = parser.parse_args(argv)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    lc = lcm.LCM(args.lcm_url) if args.lcm_url else lcm.LCM()
    log = lcm.EventLog(args.file, "w", overwrite=True)

    def write(channel: str, data: bytes) -> None:
        log.write_event(int(time.time() * 1e6), channel, data)

    subscription = lc.subscribe(".*", write)
    subscription.set_queue_capacity(10_000_000)
    while not stop:
        lc.handle_timeout(100)
    # Drain what is still queued, then close the file.
    while lc.handle_timeout(0):
        pass
    log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
