"""A new serial stage takes over the operator's latched state from its launcher before its first byte.

Without it, a serial stage restarted after a crash would start from the config's ``armed`` and drive
again after ``lanepilot stop``. A stage run by a launcher that gets no answer starts disarmed: the
safe side. One run by hand (no launcher) keeps its config.
"""

from __future__ import annotations

import logging
import os
import time

import zenoh

from lanepilot.base.codec import DecodeError
from lanepilot.base.lifecycle import PARENT_ENV
from lanepilot.base.messages import CONTROL_COMMANDS, Control
from lanepilot.bus.topics import control_state_key

log = logging.getLogger("serial")

QUERY_TIMEOUT_S = 0.5
RETRY_S = 0.05


def latched_command(session: zenoh.Session, vehicle: str, deadline_s: float) -> str | None:
    """The command recreating the launcher's latched state, asked until ``deadline_s`` (monotonic).

    Asked again while nothing answers: a session just opened may not know the launcher's queryable yet.
    """
    key = control_state_key(vehicle)
    while True:
        for reply in session.get(key, timeout=QUERY_TIMEOUT_S):
            if reply.ok is None:
                continue
            try:
                return CONTROL_COMMANDS[Control.decode(reply.ok.payload.to_bytes()).command]
            except (DecodeError, ValueError, TypeError) as error:
                log.warning("malformed latched control state (%s)", error)
        if time.monotonic() + RETRY_S >= deadline_s:
            return None
        time.sleep(RETRY_S)


def startup_command(session: zenoh.Session, vehicle: str, timeout_s: float) -> str | None:
    """What to apply before the first byte: the latched state, ``disarm`` if a launcher should have
    answered and did not, or None (run by hand: the config stands)."""
    if PARENT_ENV not in os.environ:
        return None
    command = latched_command(session, vehicle, time.monotonic() + timeout_s)
    if command is None:
        log.warning("no latched control state from the launcher within %.1f s; starting DISARMED", timeout_s)
        return "disarm"
    return command
