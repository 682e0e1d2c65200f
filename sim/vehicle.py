"""The prototype as a differential-drive car: PWM -> wheel speed with a first-order lag -> pose.

From the paper's hardware: 12 V, 300 RPM motors on 120 mm wheels, a three-cell LiPo (11.1 V), a
plywood body 32 cm wide and 35 cm long. Ours, where the paper is silent: the motors turn at 300 RPM
scaled by the battery's voltage and a load factor (0.9) at full PWM, and not at all below a deadband
of 25 PWM counts, linearly in between; so the base PWM of 100 drives at about 0.51 m/s. The wheels
sit inside the body's sides, so their centres are ``track_width_m`` = 0.30 m apart and each contact
patch is 2.5 cm wide. A motor's speed follows its command with time constant ``time_constant_s``
(VNH2SP30 driving); with the bridge off (firmware stopped) the car coasts down more slowly.

Motor mismatch (one motor a little stronger, as real ones are) and speed noise are configurable; the
noise is a seeded, slowly varying (Ornstein-Uhlenbeck) factor per wheel, so a run is repeatable.
Pure: explicit time steps, no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class VehicleParams:
    body_width_m: float = 0.32
    body_length_m: float = 0.35
    track_width_m: float = 0.30
    wheel_diameter_m: float = 0.12
    wheel_width_m: float = 0.025
    motor_rpm: float = 300.0
    """Rated no-load speed at ``motor_volts``."""
    motor_volts: float = 12.0
    battery_volts: float = 11.1
    load_factor: float = 0.9
    """Loaded speed over no-load speed at full PWM."""
    pwm_full: float = 255.0
    time_constant_s: float = 0.15
    coast_time_constant_s: float = 0.40
    deadband_pwm: float = 25.0
    """PWM at or below which a motor does not turn."""
    mismatch: float = 0.02
    """Right motor this fraction faster than the left (negative: slower), split evenly around 1."""
    noise: float = 0.01
    """Standard deviation of each wheel's relative speed noise."""
    noise_time_s: float = 0.3
    """Correlation time of that noise."""

    @property
    def top_speed_mps(self) -> float:
        """Wheel speed at full PWM."""
        rpm = self.motor_rpm * self.battery_volts / self.motor_volts * self.load_factor
        return rpm / 60.0 * math.pi * self.wheel_diameter_m

    def speed_at(self, pwm: float) -> float:
        """Steady wheel speed (m/s) for a PWM command, before mismatch and noise."""
        span = self.pwm_full - self.deadband_pwm
        if abs(pwm) <= self.deadband_pwm or span <= 0:
            return 0.0
        return math.copysign((abs(pwm) - self.deadband_pwm) / span, pwm) * self.top_speed_mps


@dataclass
class VehicleState:
    x: float
    y: float
    psi: float
    v_left: float = 0.0
    v_right: float = 0.0

    @property
    def speed(self) -> float:
        return 0.5 * (self.v_left + self.v_right)


class Vehicle:
    """Integrates the car one small time step at a time (the world steps it every millisecond)."""

    def __init__(self, params: VehicleParams, x: float, y: float, psi: float, seed: int = 0) -> None:
        self.p = params
        self.state = VehicleState(x, y, psi)
        self.distance_m = 0.0
        self._rng = np.random.default_rng(seed + 104729)
        self._noise = np.zeros(2)
        self._draws = np.empty((0, 2))
        self._draw_i = 0

    def _gain(self, side: int) -> float:
        half = 0.5 * self.p.mismatch
        return 1.0 - half if side == 0 else 1.0 + half

    def _target(self, pwm: float, side: int) -> float:
        return self.p.speed_at(pwm) * self._gain(side) * (1.0 + self._noise[side])

    def _step_noise(self, dt: float) -> None:
        if self.p.noise <= 0:
            return
        if self._draw_i >= len(self._draws):
            self._draws = self._rng.standard_normal((4096, 2))
            self._draw_i = 0
        a = math.exp(-dt / self.p.noise_time_s)
        self._noise = a * self._noise + math.sqrt(1 - a * a) * self.p.noise * self._draws[self._draw_i]
        self._draw_i += 1

    def step(self, dt: float, pwm_left: float, pwm_right: float, enabled: bool) -> None:
        """Advance ``dt`` seconds with these motor commands (``enabled`` False: bridges off, coasting)."""
        st = self.state
        self._step_noise(dt)
        if enabled:
            tau = self.p.time_constant_s
            targets = (self._target(pwm_left, 0), self._target(pwm_right, 1))
        else:
            tau = self.p.coast_time_constant_s
            targets = (0.0, 0.0)
        k = 1.0 - math.exp(-dt / tau)
        st.v_left += (targets[0] - st.v_left) * k
        st.v_right += (targets[1] - st.v_right) * k
        v = st.speed
        omega = (st.v_right - st.v_left) / self.p.track_width_m
        if abs(omega) < 1e-9:
            st.x += v * dt * math.cos(st.psi)
            st.y += v * dt * math.sin(st.psi)
        else:
            dpsi = omega * dt
            r = v / omega
            st.x += r * (math.sin(st.psi + dpsi) - math.sin(st.psi))
            st.y -= r * (math.cos(st.psi + dpsi) - math.cos(st.psi))
            st.psi += dpsi
        self.distance_m += abs(v) * dt

    def kick(self, d_psi: float) -> None:
        """A sudden change of heading (a bump under one wheel)."""
        self.state.psi += d_psi

    def wheel_points(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """World (x, y) of the left and right wheels' contact centres."""
        st = self.state
        h = 0.5 * self.p.track_width_m
        lx, ly = -math.sin(st.psi) * h, math.cos(st.psi) * h
        return (st.x + lx, st.y + ly), (st.x - lx, st.y - ly)
