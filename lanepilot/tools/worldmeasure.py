"""The worldshots' measurements: the same numbers on real and simulated frames, and their table.

Apart from ``worldshots`` (which shoots the frames and writes the pictures) so each stays one job: the
floor's colour (median HSV between the tapes at the bottom of the frame), its fine texture (the spread
of grey levels around a 1.5 px blur there), the tape's colour and width at given tape centres, and the
share of saturated pixels below the horizon (specular highlights).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

SATURATED = 250


@dataclass
class Stats:
    """What was measured on one set of frames (medians over the frames)."""

    frames: int = 0
    floor_hsv: list[tuple[float, float, float]] = field(default_factory=list)
    floor_bgr: list[tuple[float, float, float]] = field(default_factory=list)
    texture: list[float] = field(default_factory=list)
    tape_hsv: list[tuple[float, float, float]] = field(default_factory=list)
    tape_px: list[float] = field(default_factory=list)
    saturated: list[float] = field(default_factory=list)

    def row(self) -> list[str]:
        def med(values: list[Any], digits: int = 0) -> str:
            if not values:
                return "-"
            m = np.median(np.asarray(values, dtype=float), axis=0)
            return ", ".join(f"{v:.{digits}f}" for v in np.atleast_1d(m))

        hsv = [(2 * h, 100 * s / 255, 100 * v / 255) for h, s, v in self.floor_hsv]
        tape = [(2 * h, 100 * s / 255, 100 * v / 255) for h, s, v in self.tape_hsv]
        return [str(self.frames), med(self.floor_bgr), med(hsv), med(self.texture, 1), med(tape), med(self.tape_px),
                f"{100 * float(np.median(self.saturated)):.1f}" if self.saturated else "-"]


def measure(image: np.ndarray, stats: Stats, tapes: list[tuple[int, float | None]]) -> None:
    """Add one 320x240 frame's measurements; ``tapes``: (row, x) of the tape centres (x None: not seen)."""
    h, w = image.shape[:2]
    patch = image[int(0.80 * h):int(0.95 * h), int(0.42 * w):int(0.58 * w)]
    hsv = cv2.cvtColor(patch, cv2.COLOR_BGR2HSV).reshape(-1, 3)
    stats.frames += 1
    stats.floor_hsv.append(tuple(np.median(hsv, axis=0)))
    stats.floor_bgr.append(tuple(np.median(patch.reshape(-1, 3), axis=0)))
    grey = cv2.cvtColor(patch, cv2.COLOR_BGR2GRAY).astype(np.float32)
    stats.texture.append(float((grey - cv2.GaussianBlur(grey, (0, 0), 1.5)).std()))
    stats.saturated.append(float((image[int(0.45 * h):].max(axis=2) >= SATURATED).mean()))
    for y, x in tapes:
        if x is None or not 4 <= x < w - 4:
            continue
        u = int(round(x))
        pixel = image[y - 1:y + 2, u - 1:u + 2].reshape(-1, 3)
        stats.tape_hsv.append(tuple(np.median(cv2.cvtColor(pixel[None], cv2.COLOR_BGR2HSV)[0], axis=0)))
        stats.tape_px.append(_tape_width(image[y], u))


def _tape_width(row: np.ndarray, u: int) -> float:
    """Pixels of the tape across one row around ``u``: those nearer the tape's colour than the floor's."""
    seg = row[max(0, u - 30):u + 30].astype(np.float32)
    centre = row[u].astype(np.float32)
    floor = np.median(np.concatenate([seg[:8], seg[-8:]]), axis=0)
    d_tape = np.linalg.norm(seg - centre, axis=1)
    d_floor = np.linalg.norm(seg - floor, axis=1)
    near = d_tape < d_floor
    i = min(u, 30)
    left = i
    while left > 0 and near[left - 1]:
        left -= 1
    right = i
    while right < len(near) - 1 and near[right + 1]:
        right += 1
    return float(right - left + 1)


def table(rows: list[tuple[str, str, Stats]]) -> str:
    head = ["world", "frames", "n", "floor BGR", "floor HSV (deg, %, %)", "texture (grey)", "tape HSV (deg, %, %)",
            "tape px (rows 0.9, 0.75 H)", "saturated below horizon (%)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for world, what, stats in rows:
        lines.append("| " + " | ".join([world, what, *stats.row()]) + " |")
    return "\n".join(lines)
