"""Worlds as data: the floor, the tape, the gloss, the lights and the room around a track.

What a world is, apart from how it is written down and checked (``worldfile``): the texture, the
backdrop, the reflections and the renderer read these types, and only the loader builds them. A world
is independent of the track: any track can be driven in any world. Colours are BGR (0..255), as
OpenCV has them; lengths are metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Colour = tuple[float, float, float]

FLOOR_KINDS = ("plain", "wood", "carpet", "tiles", "concrete")
ITEM_KINDS = ("box", "window", "curtain", "door")
LIGHT_KINDS = ("lamp", "strip")


@dataclass(frozen=True)
class FloorSpec:
    """The floor from above. ``plain`` with no ``colour`` is the track's own grey look (``studio``).

    Knobs shared by every kind: ``colour``, ``grain`` (per-pixel noise, levels), ``blotch``
    (low-frequency mottling, levels), ``tone`` (per board or tile brightness spread, a fraction),
    ``hue`` (per board or tile colour spread, a fraction). The others belong to one kind each.
    """

    kind: str = "plain"
    colour: Colour | None = None
    grain: float | None = None
    blotch: float | None = None
    tone: float = 0.0
    hue: float = 0.0
    angle_deg: float = 0.0
    """Wood: the planks' direction; tiles, concrete: the grid's (0 = along world x)."""
    plank_width_m: float = 0.09
    plank_length_m: float = 1.2
    seam: float = 0.5
    """Wood: how much darker a seam between planks is (0..1); tiles: grout; concrete: joints."""
    seam_width_m: float = 0.002
    rings: float = 0.25
    """Wood: contrast of the grain's growth rings (0..1)."""
    ring_period_m: float = 0.012
    figure: float = 3.0
    """Wood: curvature of the "cathedral" arcs of the grain (1/m)."""
    tile_m: float = 0.2
    """Tiles: a tile's side; carpet: a carpet tile's side (0 = wall to wall); concrete: joint spacing."""
    offset_m: float = 0.0
    """Tiles, concrete: the grid's shift across its lines (m), to put a grout line near the tape."""
    seam_colour: Colour | None = None
    pile: float = 0.0
    """Carpet: contrast of the tufts (levels, 8 mm cells)."""
    fleck: float = 0.0
    """Carpet: per-pixel colour noise of mixed fibres (levels, per channel)."""
    stains: float = 0.0
    """Concrete: how much darker a stain is (0..1)."""
    stain_size_m: float = 0.6


@dataclass(frozen=True)
class TapeSpec:
    """The tape (or paint). No ``colour``: the track's own grey tape brightness (``studio``)."""

    colour: Colour | None = None
    left_colour: Colour | None = None
    right_colour: Colour | None = None
    wear: float = 0.0
    """Share of the tape rubbed off in patches everywhere (0..<1), on top of the track's faint stretches."""
    grain: float = 0.0
    """Per-pixel noise of the tape (levels)."""

    def side_colour(self, side: str) -> Colour | None:
        chosen = self.left_colour if side == "left" else self.right_colour
        return chosen if chosen is not None else self.colour


@dataclass(frozen=True)
class GlossSpec:
    """A glossy floor mirrors the room (``reflect``: the strength of the mirrored backdrop, times a
    Fresnel term that grows towards grazing angles) and the lights (see ``LightSpec``); a rougher
    finish blurs the mirror image (``blur_m``), spreads a light's image into a glow (``spread_deg``)
    and stretches both along the view (``streak``)."""

    reflect: float = 0.0
    blur_m: float = 0.05
    spread_deg: float = 0.4
    streak: float = 1.0
    halo: float = 0.0
    """Share of a light's peak in a soft halo four times wider (the haze round a highlight on varnish)."""


@dataclass(frozen=True)
class LightSpec:
    """Ceiling lights on a grid over the floor at ``height_m``: ``lamp`` (a cluster of ``bulbs``
    within ``size_m``) or ``strip`` (a tube ``length_m`` long, ``size_m`` wide, along ``angle_deg``).
    A grid cell holds a light with probability ``fill``, placed by the world's seed; the floor shows
    its mirror image, ``strength`` levels at the peak (saturating), tinted ``colour``."""

    kind: str = "lamp"
    height_m: float = 2.4
    spacing_m: float = 3.0
    across_m: float | None = None
    """Grid spacing across the lights' direction (default ``spacing_m``)."""
    fill: float = 1.0
    jitter_m: float = 0.0
    size_m: float = 0.06
    length_m: float = 1.2
    angle_deg: float = 0.0
    bulbs: int = 1
    strength: float = 300.0
    colour: Colour = (235.0, 245.0, 255.0)


@dataclass(frozen=True)
class ItemSpec:
    """Things along the room's wall, in the backdrop: ``count`` of them at random bearings, each
    ``width_deg`` wide (a range), from ``bottom_m`` to ``top_m`` above the floor (ranges)."""

    kind: str = "box"
    colour: Colour = (60.0, 60.0, 60.0)
    count: int = 1
    width_deg: tuple[float, float] = (10.0, 30.0)
    bottom_m: tuple[float, float] = (0.0, 0.0)
    top_m: tuple[float, float] = (0.5, 0.9)


@dataclass(frozen=True)
class BackdropSpec:
    """Above the floor's far line: ``flat`` (the studio's plain dim wall) or ``room``: a wall all
    round at the floor's far distance, ``wall_height_m`` high, with a baseboard, a ceiling and items."""

    kind: str = "flat"
    wall: Colour = (150.0, 150.0, 150.0)
    wall_top: Colour | None = None
    ceiling: Colour = (120.0, 120.0, 120.0)
    baseboard: Colour | None = None
    baseboard_m: float = 0.08
    wall_height_m: float = 2.6
    items: tuple[ItemSpec, ...] = ()


@dataclass(frozen=True)
class WorldSpec:
    name: str
    title: str = ""
    description: str = ""
    reference: tuple[str, ...] = ()
    """Real footage the world imitates: paths below the shared lane data (for the side-by-side pictures)."""
    seed: int = 0
    floor: FloorSpec = field(default_factory=FloorSpec)
    tape: TapeSpec = field(default_factory=TapeSpec)
    gloss: GlossSpec = field(default_factory=GlossSpec)
    lights: tuple[LightSpec, ...] = ()
    backdrop: BackdropSpec = field(default_factory=BackdropSpec)
    source: str = ""

    @property
    def grey(self) -> bool:
        """Nothing coloured, glossy or lit: the studio look, rendered exactly as before worlds."""
        return (self.floor.kind == "plain" and self.floor.colour is None and self.tape.colour is None
                and self.tape.left_colour is None and self.tape.right_colour is None and not self.lights
                and self.gloss.reflect == 0 and self.backdrop.kind == "flat")
