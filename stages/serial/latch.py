"""The operator's arm / disarm / emergency-stop state, as one value that a new serial stage can take over.

The serial stage's core keeps this state while it runs; a restarted stage would start from the config
and forget an emergency stop. So the launcher keeps a copy from the same control messages and answers
a query for it (``control_state_key``), and every serial stage asks before its first byte. The state
travels as the one Control command that recreates it, so no new message type is needed. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass

from lanepilot.base.messages import CONTROL_COMMANDS


@dataclass
class ControlState:
    armed: bool
    estopped: bool = False

    def apply(self, command: str) -> None:
        """The serial core's rules: an emergency stop disarms and holds until ``arm``."""
        if command not in CONTROL_COMMANDS:
            raise ValueError(f"unknown control command {command!r}")
        if command == "arm":
            self.armed, self.estopped = True, False
        elif command == "disarm":
            self.armed = False
        else:
            self.armed, self.estopped = False, True

    def restoring_command(self) -> str:
        """The command that, applied to any state, gives this one."""
        if self.estopped:
            return "estop"
        return "arm" if self.armed else "disarm"
