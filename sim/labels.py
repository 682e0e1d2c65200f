"""Ground-truth lane labels from the world's geometry: where each tape's centre crosses the scoring rows.

A labelled frame must not depend on any detector, so the label is the world's own answer: the middle
of each tape line (``track.line_offset_m`` left and right of the centre line) projected through the
camera at the frame's pose and mount, read at the rows ``lanepilot eval`` scores (``int(0.9 * H)`` and
``int(0.75 * H)`` of the working size, as ``../shared/data/lanes/README.md`` defines them). The record is
an ``ego_lanes.jsonl`` line in the tape frames' format:

- ``x_left`` / ``x_right``: the tape centre's x at the row; null when no part of the tape is in view
  there (beside the frame, or a gap in the tape); flagged ``*_extrapolated`` when the tape is in view
  but its centre lies past the frame's edge (the scorer does not score such points).
- ``lane_center_x``: the midpoint of the two tapes where both are given, as in the real labels (so
  the lateral error is scored where a real label would score it: a camera that sees neither tape at
  the bottom rows, as the Pi Camera 0.22 m up mostly does, gets none there; see ``--rows``).

Left and right are the car's: the tape ``+line_offset_m`` (left of the centre line, in the direction of
travel) is the left one, which a car heading along the lane sees left of its image centre.

A centre-line track's frames get null pair labels (it has no side tapes) and their own single-line
labels (``linelabels``).

Pure: a world placed at a pose in, a dict out; nothing here renders, writes or drives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .camera import Pose, View
from .pieces import tape_state
from .world import World

ROW_FRACTIONS = (0.9, 0.75)
"""Scoring rows as fractions of the height, lower first (the shared README's)."""
LABELLED_BY = "lanepilot-sim"
SIDES = ("left", "right")


def scoring_rows(height: int, fractions: Sequence[float] = ROW_FRACTIONS) -> tuple[int, ...]:
    """The rows a frame this tall is scored at, in the order given (lower first by default)."""
    return tuple(int(f * height) for f in fractions)


@dataclass(frozen=True)
class TapeAtRow:
    """One tape at one row: its centre's x (None: it does not cross the row), whether any of it is in
    view there, and whether the centre itself is inside the frame."""

    x: float | None
    visible: bool
    inside: bool

    @property
    def extrapolated(self) -> bool:
        """In view, but its centre is past the frame's edge: given, and flagged not to be scored."""
        return self.visible and not self.inside


class Labeller:
    """Labels frames of one world: keeps which samples of each tape exist (the track's gaps)."""

    def __init__(self, world: World, fractions: Sequence[float] = ROW_FRACTIONS) -> None:
        self.world = world
        k = world.working
        self.width, self.height = k.width, k.height
        self.rows = scoring_rows(k.height, fractions)
        track = world.track
        half = 0.5 * track.lane_width_m
        self.offsets = {"left": (track.line_offset_m, half, half + track.tape_width_m),
                        "right": (-track.line_offset_m, -half, -half - track.tape_width_m)}
        pair = track.lane_model == "pair"
        self._present = {side: tape_state(track, world.line, side)[:, 0] > 0 if pair else
                         np.zeros(world.line.n, dtype=bool) for side in SIDES}
        """Which samples of each tape are laid: none on a centre-line track, which has no side tapes
        (its line labels are ``linelabels``)."""

    def tapes_at(self, row: int) -> dict[str, TapeAtRow]:
        """Both tapes at one row of the working size, at the world's current pose and mount."""
        w = self.world
        out = {}
        for side in SIDES:
            centre, inner, outer = w.lines_at_row(row, self.offsets[side])
            visible = False
            if centre is not None and self._present_at(side, row):
                edges = [x for x in (centre, inner, outer) if x is not None]
                visible = max(edges) >= 0.0 and min(edges) <= self.width - 1
            inside = centre is not None and 0.0 <= centre < self.width
            out[side] = TapeAtRow(centre, visible, inside)
        return out

    def _present_at(self, side: str, row: int) -> bool:
        """Whether the tape is laid where its centre crosses ``row`` (False in a gap)."""
        index = self.crossing_sample(side, row)
        return index is not None and bool(self._present[side][index])

    def crossing_sample(self, side: str, row: int) -> int | None:
        """The centre-line sample where this tape's centre crosses ``row`` (as ``World.lines_at_row``)."""
        w = self.world
        mount, _ = w.mount_now()
        view = View.of(w.pose(), mount, w.working)
        idx = w.line.ahead(w.progress.index, 4.0, behind_m=0.5)
        uv, depth = view.project_floor(w.line.offset_xy(self.offsets[side][0], idx))
        v = uv[:, 1] - row
        ok = (depth[:-1] > 0.05) & (depth[1:] > 0.05) & (v[:-1] * v[1:] <= 0) & (v[:-1] != v[1:])
        hits = np.flatnonzero(ok)
        if not len(hits):
            return None
        i = int(hits[0])
        near = i if abs(v[i]) <= abs(v[i + 1]) else i + 1
        return int(idx[near])

    def record(self, image: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        """The ``ego_lanes.jsonl`` record of the frame seen now, its image at ``image`` (relative path)."""
        rows: dict[str, dict[str, Any]] = {}
        seen: set[str] = set()
        for y in self.rows:
            tapes = self.tapes_at(y)
            entry: dict[str, Any] = {}
            for side in SIDES:
                tape = tapes[side]
                entry[f"x_{side}"] = _round(tape.x) if tape.visible else None
                entry[f"{side}_extrapolated"] = tape.extrapolated
                if tape.visible:
                    seen.add(side)
            left, right = entry["x_left"], entry["x_right"]
            centre = None if left is None or right is None else 0.5 * (tapes["left"].x + tapes["right"].x)
            entry["lane_center_x"] = _round(centre)
            entry["offset_from_image_center_px"] = _round(None if centre is None else centre - self.width / 2)
            rows[str(y)] = entry
        both = all(r["x_left"] is not None and r["x_right"] is not None for r in rows.values())
        out: dict[str, Any] = {"image": image, "width": self.width, "height": self.height,
                               "both_ego_lanes_labeled": both, "rows": rows, "n_lanes": len(seen),
                               "labelled_by": LABELLED_BY}
        if extra:
            out.update(extra)
        return out


def _round(value: float | None) -> float | None:
    return None if value is None else round(float(value), 2)


def pose_on_track(world: World, s_m: float, lateral_m: float, heading_deg: float) -> Pose:
    """The car ``s_m`` along the lap, ``lateral_m`` left of the centre line, turned ``heading_deg`` left of it."""
    line = world.line
    i = line.index_of(s_m)
    x, y = line.offset_xy(lateral_m, np.array([i]))[0]
    return Pose(float(x), float(y), float(line.psi[i]) + math.radians(heading_deg))


def place(world: World, s_m: float, lateral_m: float, heading_deg: float) -> dict[str, float]:
    """Put the car at a pose along the track; returns the pose as the world sees it.

    The sensor starts afresh, so the next frame is exposed and balanced as if the car had stood there
    (the sensor's first frame settles its loops); a placed pose has no history to lag behind.
    """
    pose = pose_on_track(world, s_m, lateral_m, heading_deg)
    world.place(pose.x, pose.y, pose.psi)
    world.sensor_state = world.sensor.initial_state()
    pr = world.progress
    return {"s_m": round(pr.s_lap, 3), "lateral_m": round(pr.lateral, 4),
            "heading_deg": round(math.degrees(pr.heading_error), 2)}
