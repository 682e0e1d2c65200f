"""Change-only sending with keepalive, stale input, arming and the emergency stop."""

from __future__ import annotations

from lanepilot.stages.serial.core import SerialCore
from lanepilot.stages.serial.staleness import StaleRule

MS = 1_000_000


def _core(armed: bool = True) -> SerialCore:
    return SerialCore(keepalive_ns=100 * MS, stale=StaleRule.fixed(166 * MS), armed=armed)


def _send(core: SerialCore, position: float | None, t_ms: int, stop: bool = False):  # type: ignore[no-untyped-def]
    decision = core.on_steering(position, stop, 320, t_ms * MS)
    if decision.send:
        core.sent(decision.value, t_ms * MS)
    return decision


def test_sends_on_change_only_then_keepalive() -> None:
    core = _core()
    assert _send(core, 160, 0).send
    assert not _send(core, 160.5, 33).send
    assert not _send(core, 160.2, 66).send
    d = _send(core, 160.2, 100)
    assert d.send and d.reason == "keepalive" and d.value == 50
    d = _send(core, 100, 133)
    assert d.send and d.reason == "change" and d.value == 32


def test_keepalive_repeats_between_messages() -> None:
    core = _core()
    _send(core, 160, 0)
    assert not core.on_tick(50 * MS).send
    tick = core.on_tick(101 * MS)
    assert tick.send and tick.value == 50


def test_stale_input_sends_stop_within_timeout() -> None:
    core = _core()
    _send(core, 100, 0)
    assert core.on_tick(150 * MS).value == 32
    d = core.on_tick(167 * MS)
    assert d.send and d.value == 0 and d.reason == "stale"
    assert core.next_deadline_ns(10 * MS) <= 167 * MS


def test_tracking_stop_sends_zero() -> None:
    core = _core()
    _send(core, 100, 0)
    d = _send(core, None, 33, stop=True)
    assert d.send and d.value == 0


def test_disarmed_and_estop_force_zero_until_armed() -> None:
    core = _core(armed=False)
    assert _send(core, 100, 0).value == 0
    core.arm()
    assert _send(core, 100, 33).value == 32
    core.estop()
    d = _send(core, 100, 66)
    assert d.value == 0 and d.reason == "estop"
    core.arm()
    assert _send(core, 100, 99).value == 32
