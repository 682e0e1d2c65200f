"""Staleness follows the input's rate: no stop between frames at 5, 6 or 30 fps, a stall still stops in time.

The serial core is driven on explicit times, as the stage drives it: a message per frame with jitter,
and a tick every millisecond in between (the stage ticks at its next deadline, which is never later).
"""

from __future__ import annotations

import random

import pytest

from lanepilot.base.config import ConfigError, load_config
from lanepilot.stages.serial.core import SerialCore
from lanepilot.stages.serial.staleness import StaleRule

MS = 1_000_000


def _rule(fps: float) -> StaleRule:
    cfg = load_config().serial
    return StaleRule.from_config(cfg.stale_periods, cfg.stale_min_ms, cfg.stale_max_ms, fps)


def _drive(core: SerialCore, arrivals_ns: list[int], until_ns: int) -> list[tuple[int, str]]:
    """Feed messages at ``arrivals_ns`` and tick each ms up to ``until_ns``; (time, reason) of each stop sent
    after the first message (before it, there is nothing to be fresh)."""
    stops = []
    pending = iter(arrivals_ns)
    next_msg = next(pending, None)
    for t in range(0, until_ns, MS):
        if next_msg is not None and t >= next_msg:
            decision = core.on_steering(120.0, False, 320, t)
            next_msg = next(pending, None)
        else:
            decision = core.on_tick(t)
        if decision.send:
            core.sent(decision.value, t)
            if decision.value == 0 and t > arrivals_ns[0]:
                stops.append((t, decision.reason))
    return stops


def _arrivals(fps: float, frames: int, jitter_ms: float, seed: int = 1) -> list[int]:
    rng = random.Random(seed)
    period = 1e9 / fps
    return [int(k * period + rng.uniform(0, jitter_ms) * MS) for k in range(frames)]


@pytest.mark.parametrize("fps", [5.0, 6.0, 30.0])
@pytest.mark.parametrize("paced_by", ["config", "source"])
def test_no_stale_stop_between_frames_with_jitter(fps: float, paced_by: str) -> None:
    """With the old fixed 167 ms, 6 fps frames with 0-3 ms of jitter got stale stops in many gaps, 5 fps in all."""
    core = SerialCore(keepalive_ns=100 * MS, stale=_rule(fps if paced_by == "config" else 0.0), armed=True)
    arrivals = _arrivals(fps, int(fps * 20), jitter_ms=3.0)
    stops = _drive(core, arrivals, arrivals[-1] + 1)
    assert stops == [], stops[:5]


@pytest.mark.parametrize("fps", [5.0, 6.0, 30.0])
def test_jitter_of_a_fifth_of_a_period_still_sends_no_stale_stop(fps: float) -> None:
    core = SerialCore(keepalive_ns=100 * MS, stale=_rule(fps), armed=True)
    arrivals = _arrivals(fps, int(fps * 20), jitter_ms=200.0 / fps, seed=7)
    assert _drive(core, arrivals, arrivals[-1] + 1) == []


@pytest.mark.parametrize(("fps", "bound_ms"), [(5.0, 600), (6.0, 500), (30.0, 150)])
def test_a_stall_stops_at_three_periods_with_a_floor(fps: float, bound_ms: int) -> None:
    core = SerialCore(keepalive_ns=100 * MS, stale=_rule(fps), armed=True)
    arrivals = _arrivals(fps, int(fps * 5), jitter_ms=0.0)
    last = arrivals[-1]
    stops = _drive(core, arrivals, last + 2000 * MS)
    assert stops, "a stall must end in a stop"
    first_ms = (stops[0][0] - last) / MS
    assert stops[0][1] == "stale"
    assert bound_ms - 1 <= first_ms <= bound_ms + 3, first_ms  # ticks on a 1 ms grid


def test_a_slower_pipeline_than_configured_is_measured() -> None:
    """Configured 30 fps, but frames arrive at 10 fps (a loaded Pi): the measured period rules."""
    rule = _rule(30.0)
    core = SerialCore(keepalive_ns=100 * MS, stale=rule, armed=True)
    arrivals = _arrivals(10.0, 100, jitter_ms=5.0)
    assert _drive(core, arrivals, arrivals[-1] + 1) == []
    assert 300 * MS <= rule.timeout_ns() <= 320 * MS


def test_one_long_stall_does_not_stretch_the_timeout_that_must_end_the_next() -> None:
    rule = _rule(0.0)
    for t_ms in [*range(0, 1000, 33), 3000, *range(3033, 3400, 33)]:
        rule.observe(t_ms * MS)
    assert rule.timeout_ns() == 150 * MS


def test_an_unknown_rate_waits_the_ceiling_until_three_gaps_are_measured() -> None:
    rule = _rule(0.0)
    rule.observe(0)
    rule.observe(200 * MS)
    assert rule.timeout_ns() == 1000 * MS
    rule.observe(400 * MS)
    rule.observe(600 * MS)
    assert rule.timeout_ns() == 600 * MS


def test_floor_above_ceiling_is_a_config_error_naming_the_key() -> None:
    with pytest.raises(ConfigError, match=r"\[serial\].*stale_min_ms"):
        load_config(overrides={"serial": {"stale_min_ms": 2000, "stale_max_ms": 1000}})
