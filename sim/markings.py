"""A centre-line track's painted lines as texture polygons: solid, dashed or worn, each its own colour.

Apart from ``texture`` (which draws whatever pieces it is given) because this is the geometry of the
markings: where along the line each dash lies, and which hazards (gaps, faint stretches) reach which
line. A pair track has no markings and ``texture.tape_pieces`` draws its two tapes as before.
"""

from __future__ import annotations

import numpy as np

from .centreline import Centreline
from .pieces import Piece, band_polygon, bbox_of, chunks, runs_of, tape_state
from .track import Marking, Track


def dash_on(marking: Marking, s: np.ndarray) -> np.ndarray:
    """Per centre-line sample at ``s``: whether paint lies there (always, for a solid line).

    Dashes repeat every ``dash_m + gap_m`` from ``phase_m``; an open track's run-in (negative ``s``)
    continues the pattern backwards, so the camera sees dashes before the start too.
    """
    if marking.dash_m <= 0:
        return np.ones(len(s), dtype=bool)
    period = marking.dash_m + marking.gap_m
    return np.mod(s - marking.phase_m, period) < marking.dash_m


def marking_state(track: Track, line: Centreline, marking: Marking) -> np.ndarray:
    """Per centre-line sample: (present, alpha, wear) of one marking, from its dashes, its own wear and
    the track's gap and faint hazards that reach its side."""
    state = tape_state(track, line, marking.side).copy()
    state[:, 0] *= dash_on(marking, np.asarray(line.s))
    state[:, 2] = 1.0 - (1.0 - state[:, 2]) * (1.0 - marking.wear)
    return state


def marking_pieces(track: Track, line: Centreline) -> list[Piece]:
    """Every marking as polygons, split at dash ends and where hazards begin and end (a dash's polygon
    reaches one sample, 1 cm, into the gap after it: the overlap that keeps pieces seamless)."""
    pieces: list[Piece] = []
    for marking in track.markings:
        state = marking_state(track, line, marking)
        lo, hi = marking.offset_m - 0.5 * marking.width_m, marking.offset_m + 0.5 * marking.width_m
        for start, stop in runs_of(state):
            present, alpha, wear = state[start]
            if not present or alpha <= 0:
                continue
            for idx in chunks(start, stop, line.n, line.closed):
                poly = band_polygon(line, idx, lo, hi)
                pieces.append(Piece(poly, bbox_of(poly), alpha=float(alpha), wear=float(wear), side=marking.side,
                                    colour=marking.colour))
    return pieces
