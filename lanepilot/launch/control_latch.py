"""The launcher's copy of the operator's arm / disarm / emergency-stop state, which outlives a serial stage.

It hears the same control messages as the serial stage and answers ``control_state_key`` with the
command that recreates the state, so a restarted serial stage is emergency-stopped (or disarmed) before
its first byte if the one it replaces was (``stages/serial/latch.py``).
"""

from __future__ import annotations

import logging
import threading

import zenoh

from lanepilot.base.codec import DecodeError
from lanepilot.base.messages import CONTROL_COMMANDS, Control
from lanepilot.bus.topics import CONTROL, control_state_key
from lanepilot.stages.serial.latch import ControlState

log = logging.getLogger("launcher")

ORIGIN = b"launcher latch"


class ControlLatch:
    def __init__(self, session: zenoh.Session, vehicle: str, armed: bool) -> None:
        self.state = ControlState(armed)
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(CONTROL.key(vehicle), self._on_control)
        self._queryable = session.declare_queryable(control_state_key(vehicle), self._on_query)

    def _on_control(self, sample: zenoh.Sample) -> None:
        try:
            msg = Control.decode(sample.payload.to_bytes())
        except (DecodeError, ValueError, TypeError) as error:
            log.warning("dropped malformed control message (%s)", error)
            return
        with self._lock:
            self.state.apply(CONTROL_COMMANDS[msg.command])

    def _on_query(self, query: zenoh.Query) -> None:
        with self._lock:
            command = self.state.restoring_command()
        reply = Control(command=CONTROL_COMMANDS.index(command), origin=ORIGIN)
        query.reply(query.key_expr, reply.encode())

    def close(self) -> None:
        self._queryable.undeclare()
        self._sub.undeclare()
