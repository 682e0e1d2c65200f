"""Tracks as data: a centre line of straights and arcs, the lane's size, the look, and hazards along it.

What a track is, apart from how it is written down and checked (``trackfile``) and how its centre line
is sampled (``centreline``): the renderer, the world and the reports read these types, and only the
loader builds them. Lengths are metres, angles degrees; ``s`` is the distance along the centre line of
one lap, from the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Segment:
    """A straight (``angle_deg`` 0) or an arc of ``radius_m`` turning ``angle_deg`` (> 0 left)."""

    length_m: float
    angle_deg: float = 0.0
    radius_m: float = 0.0

    @property
    def curvature(self) -> float:
        if not self.angle_deg:
            return 0.0
        return math.copysign(1.0 / self.radius_m, self.angle_deg)

    def advance(self, x: float, y: float, psi: float, d: float) -> tuple[float, float, float]:
        """Pose after ``d`` metres along this segment from (x, y, psi)."""
        k = self.curvature
        if k == 0:
            return x + d * math.cos(psi), y + d * math.sin(psi), psi
        dpsi = k * d
        return (x + (math.sin(psi + dpsi) - math.sin(psi)) / k, y - (math.cos(psi + dpsi) - math.cos(psi)) / k,
                psi + dpsi)


@dataclass(frozen=True)
class Gap:
    """No tape on one side or both between ``start_m`` and ``end_m`` (markers that vanish)."""

    side: str
    start_m: float
    end_m: float


@dataclass(frozen=True)
class Faint:
    """Barely visible tape: ``contrast`` of the normal tape/floor contrast, ``wear`` of it worn off in patches."""

    side: str
    start_m: float
    end_m: float
    contrast: float = 0.3
    wear: float = 0.0


@dataclass(frozen=True)
class Bump:
    """A bump across the floor at ``at_m``: a damped pitch (and roll) jolt of the camera, motion blur,
    and a kick of the car's heading (a bump under one wheel)."""

    at_m: float
    pitch_deg: float = 3.0
    roll_deg: float = 0.0
    yaw_kick_deg: float = 0.0
    height_m: float = 0.01


@dataclass(frozen=True)
class Light:
    """Uneven light on the floor: a patch ``gain`` times as bright (a pool of light > 1, a shadow < 1),
    ``width_m`` wide around ``offset_m`` from the centre line, edges soft over ``softness_m``; with
    ``stripe_m`` > 0 it is bands of that period along the track (window blinds)."""

    start_m: float
    end_m: float
    gain: float
    offset_m: float = 0.0
    width_m: float = 2.0
    softness_m: float = 0.25
    stripe_m: float = 0.0


@dataclass(frozen=True)
class Glare:
    """A ceiling light mirrored in a glossy floor: a bright blob where its reflection is seen."""

    at_m: float
    offset_m: float = 0.0
    height_m: float = 2.5
    strength: float = 160.0
    radius_px: float = 28.0


@dataclass(frozen=True)
class Exposure:
    """The scene's brightness times ``gain`` between ``start_m`` and ``end_m``; the camera's auto
    exposure catches up over about half a second, so entering and leaving over- or under-expose."""

    start_m: float
    end_m: float
    gain: float


Hazard = Gap | Faint | Bump | Light | Glare | Exposure

HAZARD_TYPES: dict[str, type] = {"gap": Gap, "faint": Faint, "bump": Bump, "light": Light, "glare": Glare,
                                 "exposure": Exposure}

LANE_MODELS = ("pair", "centre", "centre+edge")
"""What the detector must find: two side lines (today's), one centre line, or a centre and an edge line."""
MARKING_ROLES = ("centre", "edge", "line")
"""A marking's job: the line a ``centre`` car follows, the edge a ``centre+edge`` car keeps its lane by,
or just paint (the far lane's edge): labelled only for the first two."""


@dataclass(frozen=True)
class Marking:
    """One painted or taped line along the track, ``offset_m`` left of the path the car should drive.

    Only tracks with a lane model other than ``pair`` carry markings (a pair track's two tapes are its
    ``lane_width_m`` and ``tape_width_m``, drawn as they always were). ``dash_m`` 0 is a solid line;
    otherwise dashes ``dash_m`` long with ``gap_m`` between them, the first starting ``phase_m`` along
    the lap. ``colour`` BGR, or None for the world's tape colour; ``wear`` rubs off that share in patches.
    """

    role: str
    offset_m: float = 0.0
    width_m: float = 0.05
    colour: tuple[float, float, float] | None = None
    dash_m: float = 0.0
    gap_m: float = 0.0
    phase_m: float = 0.0
    wear: float = 0.0

    @property
    def side(self) -> str:
        """Which gap and faint hazards reach it: "left"/"right" of the path, "centre" (only "both")."""
        return "left" if self.offset_m > 0 else "right" if self.offset_m < 0 else "centre"


@dataclass(frozen=True)
class Look:
    """How the floor and tape look: brightness (0..255) and texture contrast (grey levels)."""

    floor_brightness: float = 105.0
    floor_grain: float = 5.0
    floor_blotch: float = 9.0
    tape_brightness: float = 225.0


@dataclass(frozen=True)
class Track:
    name: str
    title: str
    description: str
    closed: bool
    laps: int
    lane_width_m: float
    tape_width_m: float
    seed: int
    start_x: float
    start_y: float
    start_heading_deg: float
    segments: tuple[Segment, ...]
    hazards: tuple[Hazard, ...] = ()
    look: Look = field(default_factory=Look)
    source: str = ""
    world: str | None = None
    """The world this track is drawn in by default (``worldfile``), or None for the run's."""
    lane_model: str = "pair"
    """The lane model the detector needs for this track (``LANE_MODELS``); ``lanepilot sim`` sets the
    pipeline's ``lanes.model`` to it unless the user sets that key."""
    markings: tuple[Marking, ...] = ()
    """The lines painted on a non-pair track (none: the pair's two tapes)."""
    departure_m: float = 0.0
    """Non-pair tracks: a departure is the car's centre this far off the path it should drive."""

    @property
    def lap_length_m(self) -> float:
        return sum(s.length_m for s in self.segments)

    @property
    def length_m(self) -> float:
        """The distance a run drives: every lap of a loop, or start to end."""
        return self.lap_length_m * self.laps

    @property
    def line_offset_m(self) -> float:
        """Distance from the centre line to the middle of either tape line."""
        return 0.5 * self.lane_width_m + 0.5 * self.tape_width_m

    def marking(self, role: str) -> Marking | None:
        """The first marking with this role (the line labels and truths are taken from)."""
        return next((m for m in self.markings if m.role == role), None)

    @property
    def reach_m(self) -> float:
        """How far from the centre line paint lies (the texture's extent)."""
        if not self.markings:
            return self.line_offset_m + self.tape_width_m
        return max(abs(m.offset_m) + m.width_m for m in self.markings)

    def conditions(self) -> list[str]:
        """What the track exercises, for listings and the summary."""
        found: list[str] = []
        radii = sorted({round(s.radius_m, 2) for s in self.segments if s.angle_deg})
        if radii:
            found.append("radii " + "/".join(f"{r:g}" for r in radii) + " m")
        signs = [math.copysign(1, s.angle_deg) for s in self.segments if s.angle_deg]
        if any(a != b for a, b in zip(signs, signs[1:], strict=False)):
            found.append("S-bends")
        for kind, label in (("bump", "bumps"), ("faint", "faint/worn tape"), ("light", "uneven light"),
                            ("glare", "glare"), ("exposure", "exposure changes")):
            if any(isinstance(h, HAZARD_TYPES[kind]) for h in self.hazards):
                found.append(label)
        gap_sides = {h.side for h in self.hazards if isinstance(h, Gap)}
        if gap_sides - {"both"}:
            found.append("gaps one side")
        if "both" in gap_sides:
            found.append("gaps both sides")
        if self.lane_model != "pair":
            found.append(f"{self.lane_model} line")
        if any(m.dash_m > 0 for m in self.markings):
            found.append("dashed line")
        if any(m.wear > 0 for m in self.markings):
            found.append("worn line")
        return found

