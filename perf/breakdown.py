"""What a multi-process pipeline's CPU per frame is made of, and how far the bus floor is above a socket's.

A frame's CPU (30 fps) is read as the in-process pipeline's (the stages' own work) + its messages at
the bare-Zenoh floor (each message sent once and received once, at the floor measured for the
nearest payload size) + the remainder (everything else: the hub and launcher, idle upkeep of five
processes, lanepilot's encode and decode, the extra subscribers). The same messages at the plain
socket floor say what they would cost with no bus at all. The messages are the run's own per-frame
topics and sizes (``bytes_per_msg``); a run that reported none is read as the design's five (three of
200 B, two of 77 KB).
"""

from __future__ import annotations

import math
from typing import Any

from lanepilot.perf.pair import Floor

DEFAULT_MESSAGES: dict[str, int] = {"frames": 76_800, "edges": 76_800, "lanes": 200, "steering": 200,
                                    "decisions": 200}
"""The five per-frame topics and their sizes, for a run whose launcher printed no byte counts."""


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else math.nan


def nearest(floors: list[Floor], size: int) -> Floor:
    """The floor measured at the payload size nearest ``size`` on a log scale (9.7 KB packed edges
    are nearer 77 KB than 200 B)."""
    return min(floors, key=lambda f: abs(math.log(max(f.size_bytes, 1)) - math.log(max(size, 1))))


def floor_ratios(zenoh: list[Floor], socket: list[Floor]) -> list[dict[str, float]]:
    """Per payload size: each Zenoh figure over the socket's of the same size."""
    by_size = {f.size_bytes: f for f in socket}
    rows = []
    for z in zenoh:
        s = by_size.get(z.size_bytes)
        if s is None:
            continue
        rows.append({"size_bytes": z.size_bytes, "publish": _ratio(z.publish_us, s.publish_us),
                     "receive": _ratio(z.receive_us, s.receive_us), "both": _ratio(z.both_us, s.both_us),
                     "latency_p50": _ratio(z.latency_p50_ms, s.latency_p50_ms)})
    return rows


def messages_cost_ms(floors: list[Floor], messages: dict[str, int]) -> float:
    """CPU per frame of ``messages`` (topic -> bytes), each sent and received once at ``floors``."""
    return sum(nearest(floors, size).both_us for size in messages.values()) / 1e3


def breakdown(pipeline_ms: float, in_process_ms: float, messages: dict[str, int], zenoh: list[Floor],
              socket: list[Floor]) -> dict[str, Any]:
    """``pipeline_ms`` = ``in_process_ms`` + messages x Zenoh floor + remainder."""
    messages = messages or DEFAULT_MESSAGES
    bus_ms = messages_cost_ms(zenoh, messages)
    return {
        "pipeline_ms": pipeline_ms,
        "in_process_ms": in_process_ms,
        "messages": len(messages),
        "message_bytes": dict(messages),
        "zenoh_floor_ms": bus_ms,
        "remainder_ms": pipeline_ms - in_process_ms - bus_ms,
        "socket_floor_ms": messages_cost_ms(socket, messages) if socket else math.nan,
    }
