"""The topic table: every topic declared once, with its type, rate, staleness and delivery policy.

Stages, the launcher's status line, health monitors and the perf suite all read this table, so a rate
or a policy is never restated elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from lanepilot.base.codec import Message
from lanepilot.base.messages import Control, Edges, Frame, Lanes, SerialDecision, Stats, Steering, Telemetry, ViewFrame

KEY_ROOT = "lanepilot"


class Delivery(Enum):
    """How a topic behaves under congestion.

    LATEST: frames and per-frame products. Drop when congested; a slow consumer sees the newest only.
    COMMAND: small control messages. Express (no batching), reliable, and published with congestion
    control "block", so no local subscriber misses one. Blocking stays local: a two-board hub downgrades
    the commands it sends over a remote link (to the other board or a laptop) to "drop", with a Zenoh
    ``qos.network`` overwrite (``remote_link_qos`` in ``bus/session.py``). There a command waits at most
    1 ms for room on the link and is then dropped, the next one replacing it, so a slow or stalled remote
    link never stalls tracking's commands to the serial stage.
    """

    LATEST = "latest"
    COMMAND = "command"


@dataclass(frozen=True)
class Topic:
    name: str
    suffix: str
    message: type[Message]
    rate_hz: float
    delivery: Delivery
    stale_s: float | None = None
    """Staleness timeout; default max(5 periods, 150 ms)."""

    def key(self, vehicle: str) -> str:
        return f"{KEY_ROOT}/{vehicle}/{self.suffix}"

    @property
    def stale_timeout_s(self) -> float:
        if self.stale_s is not None:
            return self.stale_s
        return max(5.0 / self.rate_hz, 0.150) if self.rate_hz > 0 else float("inf")


FRAMES = Topic("frames", "camera/frame", Frame, 30.0, Delivery.LATEST)
EDGES = Topic("edges", "preprocess/edges", Edges, 30.0, Delivery.LATEST)
LANES = Topic("lanes", "hough/lanes", Lanes, 30.0, Delivery.LATEST)
STEERING = Topic("steering", "tracking/steering", Steering, 30.0, Delivery.COMMAND)
DECISIONS = Topic("decisions", "serial/decision", SerialDecision, 30.0, Delivery.LATEST)
CONTROL = Topic("control", "control/command", Control, 0.0, Delivery.COMMAND)
STATS = Topic("stats", "stats/*", Stats, 1.0, Delivery.LATEST)
TELEMETRY = Topic("telemetry", "serial/telemetry", Telemetry, 10.0, Delivery.LATEST)
SIM_CAMERA = Topic("sim_camera", "sim/camera", Frame, 30.0, Delivery.LATEST)
"""The simulator's camera (640x480): the capture stage's ``sim`` source republishes it as ``frames``."""
VIEW = Topic("view", "view/frame", ViewFrame, 0.0, Delivery.LATEST)
"""The web view's rendered frames (lanepilot/tools/view): published only while someone watches, so no rate."""

TOPICS: dict[str, Topic] = {t.name: t for t in (FRAMES, EDGES, LANES, STEERING, DECISIONS, CONTROL, STATS, TELEMETRY,
                                                SIM_CAMERA, VIEW)}


def stats_key(vehicle: str, stage: str) -> str:
    return f"{KEY_ROOT}/{vehicle}/stats/{stage}"


def alive_key(vehicle: str, process: str) -> str:
    """Liveliness token key: held by each running process, watched by the launcher and monitors."""
    return f"{KEY_ROOT}/{vehicle}/alive/{process}"


def control_state_key(vehicle: str) -> str:
    """Queryable: the latched arm / disarm / emergency-stop state, held by the launcher that runs the serial
    stage, answered as the Control message that recreates it (``stages/serial/latch.py``)."""
    return f"{KEY_ROOT}/{vehicle}/control/state"
