"""Where each frame's decision goes besides the wire: the bus, the trace file and the 1 Hz stats.

The decision is published only while someone listens (a viewer, a recorder, the simulator, an unpaced
capture's in-flight window); the launcher needs none of it per frame. It reads the count, the last
command and the latencies from the stats report, and the trace, which joins a frame's steering with
its decision, is written here, where both are at hand, instead of by a launcher that would have to
receive two messages a frame to join them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any, Protocol

from lanepilot.base.codec import STAGES
from lanepilot.base.messages import DECISION_REASONS, SIDE_STATUSES, SMOOTHINGS, SerialDecision, Steering


class DecisionSink(Protocol):
    def put(self, msg: SerialDecision) -> int: ...


def trace_record(steering: Steering | None, decision: SerialDecision) -> dict[str, Any]:
    """One trace line: the stage stamps, the lanes, the three positions and the byte sent."""
    header = decision.header
    stamps = {s: (t - header.capture_ns) / 1e6 if t else None for s, t in zip(STAGES, header.stamps, strict=True)}
    record: dict[str, Any] = {
        "frame": header.frame_id,
        "capture_ns": header.capture_ns,
        "stage_ms": stamps,
        "latency_ms": (decision.write_ns - header.capture_ns) / 1e6,
        "value": decision.value,
        "sent": decision.sent,
        "reason": DECISION_REASONS[decision.reason],
        "armed": decision.armed,
        "truth_center": decision.truth_center,
    }
    if steering is not None:
        record.update({
            "left": [steering.left_slope, steering.left_intercept] if steering.left_slope is not None else None,
            "right": [steering.right_slope, steering.right_intercept] if steering.right_slope is not None else None,
            "left_status": SIDE_STATUSES[steering.left_status],
            "right_status": SIDE_STATUSES[steering.right_status],
            "width": steering.width,
            "position_raw": steering.position_raw,
            "position_paa": steering.position_paa,
            "position_kalman": steering.position_kalman,
            "smoothing": SMOOTHINGS[steering.smoothing],
            "position": steering.position,
            "stop": steering.stop,
        })
    return record


class DecisionReport:
    """Publishes each decision, appends its trace line, and keeps the figures for the next stats report."""

    def __init__(self, publisher: DecisionSink | None, trace: str = "") -> None:
        self._publisher = publisher
        # Appended and line-buffered: a restarted stage continues the launcher's file, and a reader
        # polling it during the run sees every frame decided so far.
        self._trace: IO[str] | None = Path(trace).open("a", buffering=1) if trace else None
        self._latencies_ms: list[float] = []
        self.decisions = 0
        self._last: SerialDecision | None = None

    def add(self, steering: Steering, decision: SerialDecision) -> None:
        if self._publisher is not None:
            self._publisher.put(decision)
        self.decisions += 1
        self._last = decision
        self._latencies_ms.append(round((decision.write_ns - decision.header.capture_ns) / 1e6, 3))
        if self._trace is not None:
            self._trace.write(json.dumps(trace_record(steering, decision)) + "\n")

    def stats(self) -> dict[str, Any]:
        """The count, the last command and the latencies since the last report (then forgotten)."""
        latencies, self._latencies_ms = self._latencies_ms, []
        last = self._last
        return {"decisions": self.decisions, "latency_ms": latencies,
                "last_command": [last.value, DECISION_REASONS[last.reason]] if last is not None else None}

    def close(self) -> None:
        if self._trace is not None:
            self._trace.close()
            self._trace = None
