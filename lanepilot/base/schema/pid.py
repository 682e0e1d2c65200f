"""The firmware's PID and drive settings, which the serial stage forwards as framed config frames.

Unset values (the default) leave the firmware's own build-time values alone; a set value is sent when
the port opens and again whenever it changes at run time (``lanepilot param set pid.kp=1.2``). The
ranges are the firmware's (firmware/PROTOCOL.md, "Config frames"), checked here so a bad value is
refused on the Pi with a reason rather than answered ``LP ERR range`` by the Arduino.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

CONFIG_LETTERS: dict[str, str] = {"kp": "P", "ki": "I", "kd": "D", "base_pwm": "B", "max_pwm": "M", "sample_ms": "T"}
"""Field -> the protocol's config key letter."""


@dataclass(frozen=True)
class PidParams:
    kp: float | None = None  # Kp, 0..1000; unset: the firmware's default
    ki: float | None = None  # Ki (1/s), 0..1000
    kd: float | None = None  # Kd (s), 0..1000
    base_pwm: int | None = None  # the paper: 100; integer 0..255
    max_pwm: int | None = None  # maximum PWM and PID output limit, integer 1..255
    sample_ms: int | None = None  # PID sample time, ms, 1..10000

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            value = getattr(self, name)
            if value is not None and not 0.0 <= value <= 1000.0:
                raise ValueError(f"{name} must be in 0..1000, got {value}")
        limits = {"base_pwm": (0, 255), "max_pwm": (1, 255), "sample_ms": (1, 10000)}
        for name, (low, high) in limits.items():
            value = getattr(self, name)
            if value is not None and not low <= value <= high:
                raise ValueError(f"{name} must be in {low}..{high}, got {value}")

    def frames(self) -> list[tuple[str, float | int]]:
        """(letter, value) of every set value, in the protocol's order."""
        values = [(f.name, getattr(self, f.name)) for f in fields(self)]
        return [(CONFIG_LETTERS[name], value) for name, value in values if value is not None]
