"""The socket floor: a plain Unix socket between two Python processes, the limit under any bus.

The same measurement as the bare Zenoh floor (``floor``, through ``pair``: the same cores, 30 Hz,
payload sizes, settling and CPU window), with the transport replaced by one ``SOCK_SEQPACKET`` Unix
socket: one ``send`` a message on one side, one blocking ``recv_into`` a kept buffer on the other, no
threads, no serialisation. What Zenoh costs above this is the price of the binding, its threads and
what it gives (discovery, routing, shared memory, two boards); the suite reports the ratio.

The socket is in the abstract namespace (Linux): nothing to clean up, and the name is the endpoint.
``python -m lanepilot.perf.socketfloor sub|pub NAME RATE SECONDS SIZE`` runs one side; ``measure``
runs both and returns the figures.
"""

from __future__ import annotations

import os
import socket
import sys

from lanepilot.perf.pair import Floor, announce_ready, latency_ms, publish_paced, report_received, run_side
from lanepilot.perf.pair import measure as measure_pair

MODULE = "lanepilot.perf.socketfloor"
MAX_MESSAGE = 1 << 20
"""The receive buffer: larger than any floor payload, so no message is cut."""


def endpoint_name(tag: str) -> str:
    """An abstract-namespace name no other measurement uses at the same time."""
    return f"lanepilot-perf-socketfloor-{os.getpid()}-{tag}"


def _address(name: str) -> str:
    return "\0" + name


def _sub(name: str, seconds: float) -> None:
    latencies: list[float] = []
    buffer = bytearray(MAX_MESSAGE)
    view = memoryview(buffer)
    with socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET) as server:
        server.bind(_address(name))
        server.listen(1)
        announce_ready()
        conn, _ = server.accept()
        with conn:
            while (n := conn.recv_into(buffer)) > 0:
                latencies.append(latency_ms(view[:n]))
    report_received(latencies)


def _pub(name: str, rate: float, seconds: float, size: int) -> None:
    if size > MAX_MESSAGE:
        raise SystemExit(f"{size} bytes: the socket floor carries at most {MAX_MESSAGE}")
    with socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET) as client:
        client.connect(_address(name))
        publish_paced(client.send, rate, seconds, size)


def measure(cpus: str, size: int, seconds: float) -> Floor:
    """Both sides pinned to ``cpus``; CPU is taken over the paced part only, per message sent."""
    return measure_pair(MODULE, cpus, endpoint_name(str(size)), size, seconds)


if __name__ == "__main__":
    raise SystemExit(run_side(sys.argv[1:], _sub, _pub))
