"""One line per frame: where the car was, what the pipeline saw and decided, what the motors did.

Built from the world's state at the frame's time and the pipeline's messages for that frame id;
written as JSON lines (``frames.jsonl``) and read back by the report and the tests.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lanepilot.base.messages import DECISION_REASONS, SIDE_STATUSES, Lanes, SerialDecision, Steering

from .world import World


def _line(slope: float | None, intercept: float | None) -> list[float] | None:
    return None if slope is None or intercept is None else [slope, intercept]


@dataclass
class FrameRecord:
    frame: int
    t_s: float
    x: float
    y: float
    psi_deg: float
    speed_mps: float
    s_m: float
    lateral_m: float
    heading_error_deg: float
    wheel_excess_m: float
    departed: bool
    pwm_left: int
    pwm_right: int
    motors_on: bool
    truth_px: float | None
    watchdog_trips: int
    decision: bool = False
    value: int | None = None
    sent: bool | None = None
    reason: str | None = None
    latency_ms: float | None = None
    detected_left: list[float] | None = None
    detected_right: list[float] | None = None
    n_left: int = 0
    n_right: int = 0
    tracked_left: list[float] | None = None
    tracked_right: list[float] | None = None
    left_status: str | None = None
    right_status: str | None = None
    detected_centre: list[float] | None = None
    tracked_centre: list[float] | None = None
    centre_status: str | None = None
    """The centre line of a centre-line lane model (issue 17): found, tracked, its status."""
    position_raw: float | None = None
    position_paa: float | None = None
    position_kalman: float | None = None
    position: float | None = None
    stop: bool | None = None

    @classmethod
    def of_world(cls, frame: int, world: World, truth_px: float | None) -> FrameRecord:
        st = world.vehicle.state
        pr = world.progress
        left, right, on = world.firmware.motors
        return cls(frame=frame, t_s=world.t_ms / 1000.0, x=st.x, y=st.y, psi_deg=math.degrees(st.psi),
                   speed_mps=st.speed, s_m=pr.s_total, lateral_m=pr.lateral,
                   heading_error_deg=math.degrees(pr.heading_error), wheel_excess_m=pr.wheel_excess,
                   departed=pr.departed, pwm_left=left, pwm_right=right, motors_on=on, truth_px=truth_px,
                   watchdog_trips=world.firmware.counters()["watchdog_trips"])

    def add_pipeline(self, lanes: Lanes | None, steering: Steering | None, decision: SerialDecision | None,
                     latency_ms: float | None) -> None:
        if lanes is not None:
            self.detected_left = _line(lanes.left_slope, lanes.left_intercept)
            self.detected_right = _line(lanes.right_slope, lanes.right_intercept)
            self.n_left, self.n_right = lanes.n_left, lanes.n_right
            self.detected_centre = _line(lanes.centre_slope, lanes.centre_intercept)
        if steering is not None:
            self.tracked_left = _line(steering.left_slope, steering.left_intercept)
            self.tracked_right = _line(steering.right_slope, steering.right_intercept)
            self.left_status = SIDE_STATUSES[steering.left_status]
            self.right_status = SIDE_STATUSES[steering.right_status]
            self.tracked_centre = _line(steering.centre_slope, steering.centre_intercept)
            self.centre_status = SIDE_STATUSES[steering.centre_status]
            self.position_raw = steering.position_raw
            self.position_paa = steering.position_paa
            self.position_kalman = steering.position_kalman
            self.position = steering.position
            self.stop = steering.stop
        if decision is not None:
            self.decision = True
            self.value = decision.value
            self.sent = decision.sent
            self.reason = DECISION_REASONS[decision.reason]
            self.latency_ms = latency_ms

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), separators=(",", ":"))


def write_records(path: Path, records: Iterable[FrameRecord]) -> None:
    with path.open("w") as f:
        for record in records:
            f.write(record.to_json() + "\n")


def read_records(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
