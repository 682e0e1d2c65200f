"""The bus floor: one bare Zenoh publisher and subscriber, no lanepilot stage code, on the same cores.

What one message costs on this machine before any stage does anything with it: CPU per message on
each side (from /proc, so it includes waking the threads that carry it) and the one-way latency, at
30 Hz, with lanepilot's own session settings (peer mode on loopback, shared memory on). The suite
measures it next to the pipeline so that the bus overheads it reports can be read against it: a
frame crosses five messages (frames, edges, lanes, steering, decisions).

``python -m lanepilot.perf.floor sub|pub ENDPOINT RATE SECONDS SIZE`` runs one side; ``measure``
runs both and returns the figures.
"""

from __future__ import annotations

import json
import statistics
import struct
import subprocess
import sys
import time
from dataclasses import asdict, dataclass

from lanepilot.perf.procfs import cpu_seconds

KEY = "lanepilot/perf-floor/x"
STAMP = struct.Struct("<q")
SETTLE_S = 1.5
RATE_HZ = 30.0


@dataclass(frozen=True)
class Floor:
    size_bytes: int
    publish_us: float
    receive_us: float
    latency_p50_ms: float
    received: int


def _sub(endpoint: str, seconds: float) -> None:
    import zenoh

    from lanepilot.bus.session import BusConfig, open_hub_session

    latencies: list[float] = []

    def on_sample(sample: zenoh.Sample) -> None:
        payload = sample.payload.to_bytes()
        latencies.append((time.monotonic_ns() - STAMP.unpack_from(payload)[0]) / 1e6)

    with open_hub_session(BusConfig(topology="peer", router_endpoint=endpoint)) as session:
        subscriber = session.declare_subscriber(KEY, on_sample)
        sys.stdout.write("ready\n")
        sys.stdout.flush()
        time.sleep(seconds + SETTLE_S + 1.0)
        subscriber.undeclare()
    sys.stdout.write(json.dumps({"received": len(latencies), "p50": statistics.median(latencies) if latencies
                                 else float("nan")}) + "\n")


def _pub(endpoint: str, rate: float, seconds: float, size: int) -> None:
    import zenoh

    from lanepilot.bus.session import BusConfig, open_stage_session

    with open_stage_session(BusConfig(topology="peer", router_endpoint=endpoint)) as session:
        publisher = session.declare_publisher(KEY, congestion_control=zenoh.CongestionControl.DROP, express=True)
        time.sleep(SETTLE_S)
        body = bytes(size - STAMP.size)
        start = time.monotonic()
        sent = 0
        while time.monotonic() - start < seconds:
            publisher.put(STAMP.pack(time.monotonic_ns()) + body)
            sent += 1
            delay = start + sent / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)


def measure(cpus: str, endpoint: str, size: int, seconds: float) -> Floor:
    """Both sides pinned to ``cpus``; CPU is taken over the paced part only, per message sent."""
    def start(*role: str) -> subprocess.Popen[str]:
        return subprocess.Popen(["taskset", "-c", cpus, sys.executable, "-m", "lanepilot.perf.floor", *role,
                                 endpoint, str(RATE_HZ), str(seconds), str(size)], stdout=subprocess.PIPE, text=True)

    sub = start("sub")
    if sub.stdout is not None:
        sub.stdout.readline()
    pub = start("pub")
    window = max(0.5, seconds - 0.6)
    try:
        time.sleep(SETTLE_S + 0.3)
        before = (cpu_seconds(pub.pid) or 0.0, cpu_seconds(sub.pid) or 0.0)
        time.sleep(window)
        after = (cpu_seconds(pub.pid) or 0.0, cpu_seconds(sub.pid) or 0.0)
        pub.wait(seconds + 30)
        result = json.loads(sub.communicate(timeout=seconds + 30)[0].strip().splitlines()[-1])
    finally:
        for proc in (pub, sub):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    messages = RATE_HZ * window
    return Floor(size, (after[0] - before[0]) / messages * 1e6, (after[1] - before[1]) / messages * 1e6,
                 float(result["p50"]), int(result["received"]))


def to_json(floors: list[Floor]) -> list[dict[str, float]]:
    return [asdict(f) for f in floors]


def main(argv: list[str]) -> int:
    role, endpoint, rate, seconds, size = argv[0], argv[1], float(argv[2]), float(argv[3]), int(argv[4])
    if role == "sub":
        _sub(endpoint, seconds)
    else:
        _pub(endpoint, rate, seconds, size)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
