"""The annotated video: the camera view with what the pipeline made of it, and a top-down inset.

Drawn on each 640x480 camera frame (the pipeline's 320x240 coordinates scaled by 2): the detected
lanes in red (the paper's colour), the tracked lanes in green, the position the car drove on (yellow)
against the setpoint (white) and the true lane centre (cyan) at the ROI's top row, a line of numbers,
and a top-down inset of the floor around the car, heading up, with its recent path.
``annotate`` is pure; ``VideoWriter`` is the thin shell that encodes (mp4v).
"""

from __future__ import annotations

import collections
import math
from pathlib import Path

import cv2
import numpy as np

from .record import FrameRecord
from .world import World

RED = (0, 0, 255)
GREEN = (60, 220, 60)
YELLOW = (0, 230, 255)
CYAN = (255, 220, 0)
WHITE = (255, 255, 255)
ORANGE = (0, 140, 255)
INSET = 180
INSET_M_PER_PX = 0.015
TRAIL = 600


def _draw_line(image: np.ndarray, line: list[float] | None, top: int, bottom: int, scale: float,
               colour: tuple[int, int, int], thickness: int) -> None:
    if line is None or line[0] == 0:
        return
    slope, intercept = line
    pts = [((y - intercept) / slope, y) for y in (top, bottom)]
    p = [(int(round(x * scale)), int(round(y * scale))) for x, y in pts]
    if all(abs(v) < 10000 for xy in p for v in xy):
        cv2.line(image, p[0], p[1], colour, thickness, cv2.LINE_AA)


def annotate(image: np.ndarray, record: FrameRecord, *, roi_top: int, work_width: int, setpoint: float,
             track_label: str) -> np.ndarray:
    """A copy of the camera frame with the pipeline's view of it drawn on."""
    out = image.copy()
    scale = out.shape[1] / work_width
    bottom = int(out.shape[0] / scale) - 1
    y = int(round(roi_top * scale))
    cv2.line(out, (0, y), (out.shape[1] - 1, y), (90, 90, 90), 1)
    for line in (record.detected_left, record.detected_right):
        _draw_line(out, line, roi_top, bottom, scale, RED, 2)
    for line in (record.tracked_left, record.tracked_right):
        _draw_line(out, line, roi_top - 10, bottom, scale, GREEN, 1)
    sx = int(round(setpoint * scale))
    cv2.line(out, (sx, y - 14), (sx, y + 14), WHITE, 2)
    if record.truth_px is not None:
        cv2.drawMarker(out, (int(round(record.truth_px * scale)), y), CYAN, cv2.MARKER_TRIANGLE_UP, 12, 2)
    if record.position_raw is not None:
        cv2.circle(out, (int(round(record.position_raw * scale)), y), 4, ORANGE, -1, cv2.LINE_AA)
    if record.position is not None:
        cv2.circle(out, (int(round(record.position * scale)), y), 7, YELLOW, 2, cv2.LINE_AA)
    state = "DEPARTED" if record.departed else ("STOP" if not record.motors_on else "drive")
    value = "--" if record.value is None else f"{record.value:02d}"
    lines = [
        f"{track_label}  t {record.t_s:6.1f} s  s {record.s_m:6.1f} m  frame {record.frame}",
        f"offset {100 * record.lateral_m:+5.1f} cm  heading {record.heading_error_deg:+5.1f} deg  "
        f"v {record.speed_mps:4.2f} m/s",
        f"cmd {value} ({record.reason or 'no decision'})  PWM L {record.pwm_left:3d} R {record.pwm_right:3d}  {state}",
    ]
    for i, text in enumerate(lines):
        org = (8, 18 + 17 * i)
        cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, WHITE, 1, cv2.LINE_AA)
    return out


def inset_transform(x: float, y: float, psi: float) -> np.ndarray:
    """2x3 affine world (x, y) -> inset pixels: car at (INSET/2, 0.7 INSET), heading up."""
    k = 1.0 / INSET_M_PER_PX
    c, s = math.cos(psi - math.pi / 2), math.sin(psi - math.pi / 2)
    rot = np.array([[c, s], [s, -c]]) * k
    centre = np.array([INSET / 2, 0.7 * INSET])
    return np.column_stack([rot, centre - rot @ np.array([x, y])])


class VideoWriter:
    """Annotates and encodes frames as the run goes; the inset reads the world's floor texture."""

    def __init__(self, path: Path, fps: float, world: World) -> None:
        self.path = path
        self.world = world
        self.trail: collections.deque[tuple[float, float]] = collections.deque(maxlen=TRAIL)
        self._writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                       (world.camera.width, world.camera.height))
        if not self._writer.isOpened():
            raise RuntimeError(f"cannot write video {path} (OpenCV without an mp4v encoder?)")
        self.frames = 0

    def add(self, image: np.ndarray, record: FrameRecord) -> None:
        world = self.world
        out = annotate(image, record, roi_top=world.params.roi_top, work_width=world.working.width,
                       setpoint=world.working.width / 2, track_label=world.track.name)
        self.trail.append((record.x, record.y))
        self._inset(out, record)
        self._writer.write(out)
        self.frames += 1

    def _inset(self, out: np.ndarray, record: FrameRecord) -> None:
        psi = math.radians(record.psi_deg)
        reach = INSET * INSET_M_PER_PX
        crop, to_world = self.world.texture.region(record.x - reach, record.y - reach, record.x + reach,
                                                   record.y + reach)
        m = inset_transform(record.x, record.y, psi)
        full = np.vstack([m, [0, 0, 1]]) @ to_world
        view = cv2.warpAffine(crop, full[:2], (INSET, INSET), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        view = cv2.cvtColor(view, cv2.COLOR_GRAY2BGR)
        if len(self.trail) > 1:
            pts = np.array(self.trail) @ m[:, :2].T + m[:, 2]
            cv2.polylines(view, [np.round(pts).astype(np.int32)], False, YELLOW, 1, cv2.LINE_AA)
        body = self.world.params.vehicle
        hw, hl = 0.5 * body.body_width_m, 0.5 * body.body_length_m
        corners = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
        c, s = math.cos(psi), math.sin(psi)
        world_pts = corners @ np.array([[c, s], [-s, c]]) + [record.x, record.y]
        pts = world_pts @ m[:, :2].T + m[:, 2]
        colour = RED if record.departed else GREEN
        cv2.polylines(view, [np.round(pts).astype(np.int32)], True, colour, 2, cv2.LINE_AA)
        x0 = out.shape[1] - INSET - 6
        out[6:6 + INSET, x0:x0 + INSET] = view
        cv2.rectangle(out, (x0 - 1, 5), (x0 + INSET, 6 + INSET), WHITE, 1)

    def close(self) -> None:
        self._writer.release()
