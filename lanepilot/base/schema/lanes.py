"""The ``[lanes]`` section: which lane model the car steers by (issue 17), apart from any stage's core.

``model`` says what the painted road looks like, so it is one setting that hough (what to look for)
and tracking (what to steer by) both read, rather than a key of either:

- ``pair`` (the paper's, and the default): a line each side; the car keeps to the middle between them.
- ``centre``: one line, solid or dashed, of any colour, near the image centre (robot races,
  line followers). The car keeps that line ``centre_offset`` of the width right of the image centre
  (0: straight under the camera's centre; -0.25: a quarter of the width to the left).
- ``centre+edge``: a Duckietown road, a (dashed) centre line and the solid edge line to its right;
  the car keeps to the middle of the lane between them.

Whatever the model, the command on the wire is the same 1..99 position against the image centre, so
the firmware never learns which one is in use.
"""

from __future__ import annotations

from dataclasses import dataclass

LANE_MODELS = ("pair", "centre", "centre+edge")
"""Also the index the Lanes and Steering messages carry (``model``): append only, never reorder."""
MAX_CENTRE_OFFSET = 0.5
"""Beyond half the width from the image centre the line would be out of the frame."""


@dataclass(frozen=True)
class LanesConfig:
    model: str = "pair"  # the paper's: a line each side
    centre_offset: float = 0.0  # ours ("centre"): where the line is kept, of the width right of the image centre

    def __post_init__(self) -> None:
        if self.model not in LANE_MODELS:
            raise ValueError(f"model must be one of {', '.join(LANE_MODELS)}, got {self.model!r}")
        if not -MAX_CENTRE_OFFSET <= self.centre_offset <= MAX_CENTRE_OFFSET:
            raise ValueError(
                f"centre_offset must be within -{MAX_CENTRE_OFFSET:g}..{MAX_CENTRE_OFFSET:g} of the width, "
                f"got {self.centre_offset}")
