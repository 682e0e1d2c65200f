"""The bus floor: one bare Zenoh publisher and subscriber, no lanepilot stage code, on the same cores.

What one message costs on this machine before any stage does anything with it: CPU per message on
each side (from /proc, so it includes waking the threads that carry it) and the one-way latency, at
30 Hz, with lanepilot's own session settings (peer mode on loopback, shared memory on). The suite
measures it next to the pipeline so that the bus overheads it reports can be read against it: a
frame crosses five messages (frames, edges, lanes, steering, decisions). ``socketfloor`` measures
the same with a plain Unix socket, the limit below it.

``python -m lanepilot.perf.floor sub|pub ENDPOINT RATE SECONDS SIZE`` runs one side (``pair``);
``measure`` runs both and returns the figures.
"""

from __future__ import annotations

import sys
import time

from lanepilot.perf.pair import Floor, announce_ready, latency_ms, publish_paced, report_received, run_side
from lanepilot.perf.pair import measure as measure_pair
from lanepilot.perf.pair import to_json as to_json

KEY = "lanepilot/perf-floor/x"
MODULE = "lanepilot.perf.floor"
LINGER_S = 1.0
"""How long the subscriber listens after the publisher's last message is due."""

__all__ = ["Floor", "measure", "to_json"]


def _sub(endpoint: str, seconds: float) -> None:
    import zenoh

    from lanepilot.bus.session import BusConfig, open_hub_session
    from lanepilot.perf.pair import SETTLE_S

    latencies: list[float] = []

    def on_sample(sample: zenoh.Sample) -> None:
        latencies.append(latency_ms(sample.payload.to_bytes()))

    with open_hub_session(BusConfig(topology="peer", router_endpoint=endpoint)) as session:
        subscriber = session.declare_subscriber(KEY, on_sample)
        announce_ready()
        time.sleep(seconds + SETTLE_S + LINGER_S)
        subscriber.undeclare()
    report_received(latencies)


def _pub(endpoint: str, rate: float, seconds: float, size: int) -> None:
    import zenoh

    from lanepilot.bus.session import BusConfig, open_stage_session

    with open_stage_session(BusConfig(topology="peer", router_endpoint=endpoint)) as session:
        publisher = session.declare_publisher(KEY, congestion_control=zenoh.CongestionControl.DROP, express=True)
        publish_paced(publisher.put, rate, seconds, size, ready=lambda: publisher.matching_status.matching)


def measure(cpus: str, endpoint: str, size: int, seconds: float) -> Floor:
    """Both sides pinned to ``cpus``; CPU is taken over the paced part only, per message sent."""
    return measure_pair(MODULE, cpus, endpoint, size, seconds)


if __name__ == "__main__":
    raise SystemExit(run_side(sys.argv[1:], _sub, _pub))
