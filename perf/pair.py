"""One floor measurement: a publisher and a subscriber process, pinned to the same cores, at a fixed rate.

Both floors (bare Zenoh in ``floor``, a plain Unix socket in ``socketfloor``) run through this harness,
so they differ only in the transport: the same pinning, rate, payload sizes, settling time and CPU
window. A side is ``python -m MODULE sub|pub ENDPOINT RATE SECONDS SIZE``; the subscriber prints
``ready`` once it can receive, then, when done, one JSON line ``{"received": n, "p50": ms}``. The
payload starts with the publisher's ``time.monotonic_ns()`` (``STAMP``), from which the subscriber
takes the one-way latency.

CPU per message is the schedstat time of every thread of each side over a window inside the paced
part (after ``SETTLE_S``, so start-up and discovery are not counted), divided by the messages the
rate puts in that window: it includes waking the threads that carry a message.
"""

from __future__ import annotations

import json
import statistics
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

STAMP = struct.Struct("<q")
SETTLE_S = 1.5
"""The publisher's wait before its first message (Zenoh's discovery; the same for the socket)."""
RATE_HZ = 30.0
MATCH_TIMEOUT_S = 10.0
"""How much longer than ``SETTLE_S`` a publisher waits for its subscriber (discovery on a loaded machine)."""
WINDOW_MARGIN_S = 0.3
"""The CPU window opens this long after the settling and closes as long before the last message."""


@dataclass(frozen=True)
class Floor:
    size_bytes: int
    publish_us: float
    receive_us: float
    latency_p50_ms: float
    received: int
    rate_hz: float = RATE_HZ
    seconds: float = 0.0
    """How long the publisher sent: ``rate_hz * seconds`` messages were due."""

    @property
    def both_us(self) -> float:
        """CPU of one message, sent and received."""
        return self.publish_us + self.receive_us


def window_s(seconds: float) -> float:
    return max(0.5, seconds - 2 * WINDOW_MARGIN_S)


def measure(module: str, cpus: str, endpoint: str, size: int, seconds: float, rate: float = RATE_HZ) -> Floor:
    """Both sides of ``module`` pinned to ``cpus``, ``size``-byte messages at ``rate`` for ``seconds``."""
    from lanepilot.perf.procfs import cpu_seconds  # here, not at the top: the sides import this module

    def start(role: str) -> subprocess.Popen[str]:
        return subprocess.Popen(["taskset", "-c", cpus, sys.executable, "-m", module, role, endpoint, str(rate),
                                 str(seconds), str(size)], stdout=subprocess.PIPE, text=True)

    sub = start("sub")
    pub: subprocess.Popen[str] | None = None
    window = window_s(seconds)
    try:
        if sub.stdout is None or sub.stdout.readline().strip() != "ready":
            raise RuntimeError(f"{module} subscriber did not start")
        pub = start("pub")
        time.sleep(SETTLE_S + WINDOW_MARGIN_S)
        before = (cpu_seconds(pub.pid) or 0.0, cpu_seconds(sub.pid) or 0.0)
        time.sleep(window)
        after = (cpu_seconds(pub.pid) or 0.0, cpu_seconds(sub.pid) or 0.0)
        pub.wait(seconds + 30)
        result = json.loads(sub.communicate(timeout=seconds + 30)[0].strip().splitlines()[-1])
    finally:
        for proc in (pub, sub):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    messages = rate * window
    return Floor(size, (after[0] - before[0]) / messages * 1e6, (after[1] - before[1]) / messages * 1e6,
                 float(result["p50"]), int(result["received"]), rate, seconds)


def publish_paced(send: Callable[[bytes], object], rate: float, seconds: float, size: int,
                  ready: Callable[[], bool] | None = None) -> int:
    """``SETTLE_S`` after the start, and once ``ready()`` (a subscriber matched) if given, send a stamped
    ``size``-byte payload every ``1 / rate`` s for ``seconds`` (a late message is sent at once, so the
    count stays ``rate * seconds``); returns how many were sent."""
    settle_end = time.monotonic() + SETTLE_S
    while ready is not None and not ready() and time.monotonic() < settle_end + MATCH_TIMEOUT_S:
        time.sleep(0.01)
    time.sleep(max(0.0, settle_end - time.monotonic()))
    body = bytes(max(0, size - STAMP.size))
    start = time.monotonic()
    sent = 0
    while time.monotonic() - start < seconds:
        send(STAMP.pack(time.monotonic_ns()) + body)
        sent += 1
        delay = start + sent / rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return sent


def latency_ms(payload: bytes | memoryview) -> float:
    """One way, from the stamp the publisher put first in ``payload``."""
    return (time.monotonic_ns() - STAMP.unpack_from(payload)[0]) / 1e6


def to_json(floors: list[Floor]) -> list[dict[str, float]]:
    return [{**asdict(f), "both_us": f.both_us} for f in floors]


def report_received(latencies: list[float]) -> None:
    """The subscriber's last line, which ``measure`` reads."""
    p50 = statistics.median(latencies) if latencies else float("nan")
    sys.stdout.write(json.dumps({"received": len(latencies), "p50": p50}) + "\n")
    sys.stdout.flush()


def announce_ready() -> None:
    sys.stdout.write("ready\n")
    sys.stdout.flush()


def run_side(argv: list[str], sub: Callable[[str, float], None],
             pub: Callable[[str, float, float, int], None]) -> int:
    """``sub|pub ENDPOINT RATE SECONDS SIZE``: call ``sub(endpoint, seconds)`` or ``pub(endpoint, rate,
    seconds, size)``."""
    role, endpoint, rate, seconds, size = argv[0], argv[1], float(argv[2]), float(argv[3]), int(argv[4])
    if role == "sub":
        sub(endpoint, seconds)
    elif role == "pub":
        pub(endpoint, rate, seconds, size)
    else:
        raise SystemExit(f"unknown role {role!r}: sub or pub")
    return 0
