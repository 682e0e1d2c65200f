"""Single-line labels of a centre-line track: where its centre (and edge) line lies in a frame.

The format ``lanepilot eval`` scores a single line in (issue 17): a JSON file mapping each image to its
points along the line, nearest first, ``{"frames/00012.png": [[x, y], [x, y], ...]}``. A point is the
middle of the marking, from the world's geometry (the track's centre line offset by the marking's
``offset_m``, projected through the camera at the frame's pose and mount, lens distortion included),
read at fixed rows of the working size; never a detector's output.

Dashes: a row whose point falls in a gap between dashes (or in a faint or worn stretch) is labelled
all the same. The line is there, a driver sees it through the gaps, and the issue asks the detector to
bridge them from the frames' history; a label that skipped gaps would score a detector for not seeing
paint that is not there rather than for losing the line. (``tests/sim/test_linelabels.py`` checks the
points against an independent projection.)

Pure: a placed world in, points out; nothing here renders or writes.
"""

from __future__ import annotations

from .camera import View
from .world import World, first_crossing

ROW_FRACTIONS = tuple(round(0.95 - 0.05 * i, 2) for i in range(9))
"""Rows labelled, as fractions of the height, nearest (lowest) first: 0.95 .. 0.55, inside the ROI
of every camera profile (its top is at most half way down) and below every camera model's horizon."""
FILES = {"centre": "centre_line.json", "edge": "edge_line.json"}
"""The label file of each labelled marking role."""
AHEAD_M = 4.0
BEHIND_M = 0.5


def label_rows(height: int, fractions: tuple[float, ...] = ROW_FRACTIONS) -> tuple[int, ...]:
    """The rows of a frame this tall that are labelled, nearest first."""
    return tuple(int(f * height) for f in fractions)


def line_points(world: World, offset_m: float, rows: tuple[int, ...]) -> list[list[float]]:
    """The line ``offset_m`` left of the centre line at ``rows`` (nearest first), at the working size.

    Each row gets the first crossing along the line from the car (the nearest), kept when its centre
    is inside the frame. The points follow the line away from the car: once a row's crossing is no
    farther along the line than the row before's (the far side of a hairpin showing above the near
    side's end), or the line has left the frame, the rest are not this stretch of line and are left out.
    """
    mount, _ = world.mount_now()
    view = View.of(world.pose(), mount, world.working)
    idx = world.line.ahead(world.progress.index, AHEAD_M, behind_m=BEHIND_M)
    uv, depth = view.project_floor(world.line.offset_xy(offset_m, idx))
    width = world.working.width
    points: list[list[float]] = []
    last = -1.0
    for row in rows:
        hit = first_crossing(uv, depth, row)
        if hit is None or hit[1] <= last or not 0.0 <= hit[0] < width:
            if points:
                break
            continue
        points.append([round(hit[0], 2), float(row)])
        last = hit[1]
    return points


def frame_labels(world: World, rows: tuple[int, ...] | None = None) -> dict[str, list[list[float]]]:
    """Each labelled marking role of the world's track (``centre``, and ``edge`` for centre+edge) and
    its points in the frame seen now; empty for a pair track."""
    rows = rows if rows is not None else label_rows(world.working.height)
    out: dict[str, list[list[float]]] = {}
    for role in FILES:
        marking = world.track.marking(role)
        if marking is not None:
            out[role] = line_points(world, marking.offset_m, rows)
    return out
