"""The serial stage's decisions, as a pure state machine over explicit times.

What goes out, in order of precedence: an emergency stop (latched until armed), disarmed, stale
tracking output, tracking's own stop, else the steering value. A value is written when it changes,
and again every keepalive interval so the firmware's watchdog can tell a live link from a dead one.
What counts as stale follows the input's own rate (``staleness.StaleRule``).
"""

from __future__ import annotations

from dataclasses import dataclass

from lanepilot.base.messages import DECISION_REASONS
from lanepilot.base.protocol import STOP_VALUE, position_to_value
from lanepilot.stages.serial.latch import ControlState
from lanepilot.stages.serial.staleness import StaleRule


@dataclass(frozen=True)
class Decision:
    value: int
    send: bool
    reason: str

    @property
    def reason_index(self) -> int:
        return DECISION_REASONS.index(self.reason)


class SerialCore:
    def __init__(self, keepalive_ns: int, stale: StaleRule, armed: bool) -> None:
        self.keepalive_ns = keepalive_ns
        self.stale = stale
        self.control = ControlState(armed)
        self.last_sent_value: int | None = None
        self.last_sent_ns: int | None = None
        self.last_input_ns: int | None = None
        self._target = STOP_VALUE
        self._target_reason = "disarmed" if not armed else "stop"

    @property
    def armed(self) -> bool:
        return self.control.armed

    @property
    def estopped(self) -> bool:
        return self.control.estopped

    def command(self, name: str) -> None:
        """An operator command: arm, disarm or estop (``latch.ControlState``'s rules)."""
        self.control.apply(name)

    def arm(self) -> None:
        self.command("arm")

    def disarm(self) -> None:
        self.command("disarm")

    def estop(self) -> None:
        self.command("estop")

    def _gate(self, value: int, reason: str, now_ns: int) -> tuple[int, str]:
        if self.estopped:
            return STOP_VALUE, "estop"
        if not self.armed:
            return STOP_VALUE, "disarmed"
        if self.last_input_ns is None or now_ns - self.last_input_ns > self.stale.timeout_ns():
            return STOP_VALUE, "stale"
        return value, reason

    def on_steering(self, position: float | None, stop: bool, width: int, now_ns: int) -> Decision:
        """One decision per tracking message."""
        self.stale.observe(now_ns)
        self.last_input_ns = now_ns
        if stop or position is None:
            self._target, self._target_reason = STOP_VALUE, "stop"
        else:
            self._target, self._target_reason = position_to_value(position, width), "change"
        return self._decide(now_ns)

    def on_tick(self, now_ns: int) -> Decision:
        """Between messages: keepalive repeats, and the stop when input goes stale or on a command."""
        return self._decide(now_ns)

    def _decide(self, now_ns: int) -> Decision:
        value, reason = self._gate(self._target, self._target_reason, now_ns)
        if value != self.last_sent_value:
            return Decision(value, True, reason if value == STOP_VALUE else "change")
        if self.last_sent_ns is None or now_ns - self.last_sent_ns >= self.keepalive_ns:
            return Decision(value, True, "keepalive")
        return Decision(value, False, "unchanged")

    def sent(self, value: int, now_ns: int) -> None:
        """Record a successful write (a failed one leaves the state so the next tick retries)."""
        self.last_sent_value = value
        self.last_sent_ns = now_ns

    def forget_sent(self) -> None:
        """The far end was reset (a reopened port): what it last got is unknown, so send again at once."""
        self.last_sent_value = None
        self.last_sent_ns = None

    def next_deadline_ns(self, now_ns: int) -> int:
        """When a tick may have something to send: the next keepalive or the stale timeout."""
        deadlines = []
        if self.last_sent_ns is not None:
            deadlines.append(self.last_sent_ns + self.keepalive_ns)
        stale_ns = self.stale.timeout_ns()
        if self.last_input_ns is not None and now_ns - self.last_input_ns <= stale_ns:
            deadlines.append(self.last_input_ns + stale_ns + 1)
        return min(deadlines) if deadlines else now_ns + self.keepalive_ns
