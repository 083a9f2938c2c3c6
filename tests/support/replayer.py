"""An attacker with a packet capture, placed on the path between a host and a device.

``python -m tests.support.replayer --to PORT --log FILE`` listens on a free loopback
port (printed) for the host, and forwards every datagram both ways, so that the device
sees this process's address as the host's and the host sees it as the device's. It
records every datagram it forwards (FILE) and sends each one again, as it was, at
random delays: twice within a period or two, and twice within ``--spread`` seconds.
Replays to the device leave from the host's address, replays to the host from the
device's, so they forge the source address a receiver trusts. It goes on (replaying
what it captured after the host has gone) until SIGTERM, and never runs longer than
``--limit`` seconds; it sends only to loopback.

The log is a sequence of records: direction (0 host to device, 1 device to host), 1 if
a replay, the monotonic time (s, float64), the length (u16), the bytes.
"""

from __future__ import annotations

import argparse
import heapq
import random
import select
import signal
import socket
import struct
import sys
import time

RECORD = struct.Struct("<BBdH")
TO_DEVICE, TO_HOST = 0, 1


def read_log(path) -> list[tuple[int, bool, float, bytes]]:
    """The records of a log: (direction, replayed, time, datagram)."""
    with open(path, "rb") as f:
        data = f.read()
    out, at = [], 0
    while at + RECORD.size <= len(data):
        d, r, t, n = RECORD.unpack_from(data, at)
        at += RECORD.size
        out.append((d, bool(r), t, data[at : at + n]))
        at += n
    return out


def main(argv: list[str]) -> int:
    a = argparse.ArgumentParser()
    a.add_argument("--to", type=int, required=True, help="the device's loopback port")
    a.add_argument("--log", required=True)
    a.add_argument("--spread", type=float, default=3.0)
    a.add_argument("--limit", type=float, default=600.0)
    a.add_argument("--seed", type=int, default=1)
    o = a.parse_args(argv)
    rng = random.Random(o.seed)
    device = ("127.0.0.1", o.to)
    down = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the host's side
    down.bind(("127.0.0.1", 0))
    up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the device's side
    up.bind(("127.0.0.1", 0))
    print(f"listening on 127.0.0.1:{down.getsockname()[1]}", flush=True)
    log = open(o.log, "wb")
    host = None
    due: list[tuple[float, int, int, bytes]] = []  # (when, order, direction, datagram)
    order = sent = 0
    start = flushed = time.monotonic()
    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    while True:
        now = time.monotonic()
        if now - flushed > 0.1:  # a reader follows the log as it grows
            log.flush()
            flushed = now
        if now - start > o.limit or stop["now"]:
            break
        wait = max(0.0, min(0.01, due[0][0] - now)) if due else 0.01
        ready, _, _ = select.select([down, up], [], [], wait)
        for sock in ready:
            try:
                data, addr = sock.recvfrom(4096)
            except OSError:
                continue
            now = time.monotonic()
            if sock is down:
                host, direction = addr, TO_DEVICE
                up.sendto(data, device)
            else:
                if host is None:
                    continue
                direction = TO_HOST
                down.sendto(data, host)
            log.write(RECORD.pack(direction, 0, now, len(data)) + data)
            for delay in (rng.uniform(0, 0.002), rng.uniform(0, 0.002),
                          rng.uniform(0, o.spread), rng.uniform(0, o.spread)):  # fmt: skip
                order += 1
                heapq.heappush(due, (now + delay, order, direction, data))
        now = time.monotonic()
        while due and due[0][0] <= now:
            _, _, direction, data = heapq.heappop(due)
            try:
                if direction == TO_DEVICE:
                    up.sendto(data, device)
                elif host is not None:
                    down.sendto(data, host)
            except OSError:
                continue
            sent += 1
            log.write(RECORD.pack(direction, 1, now, len(data)) + data)
    log.close()
    print(f"replayed {sent} datagrams", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
