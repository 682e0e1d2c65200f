"""The process table: every process lanepilot runs, listed once, with its module and board.

The launcher starts, supervises, restarts and stops exactly these. Board ``A`` runs capture and
preprocess, board ``B`` runs hough, tracking and serial (the paper's two-Pi idea); ``single`` runs all.
Each board runs its own Zenoh hub first.
"""

from __future__ import annotations

from dataclasses import dataclass

BOARDS = ("single", "A", "B")


@dataclass(frozen=True)
class ProcessSpec:
    name: str
    module: str
    boards: tuple[str, ...]

    def runs_on(self, board: str) -> bool:
        return board == "single" or board in self.boards


HUB = ProcessSpec("hub", "lanepilot.bus.hub", ("A", "B"))
STAGE_PROCESSES: tuple[ProcessSpec, ...] = (
    ProcessSpec("capture", "lanepilot.stages.capture.node", ("A",)),
    ProcessSpec("preprocess", "lanepilot.stages.preprocess.node", ("A",)),
    ProcessSpec("hough", "lanepilot.stages.hough.node", ("B",)),
    ProcessSpec("tracking", "lanepilot.stages.tracking.node", ("B",)),
    ProcessSpec("serial", "lanepilot.stages.serial.node", ("B",)),
)
SOURCE = "capture"
"""The stage whose clean exit (end of input) ends the run."""


def stages_for(board: str) -> list[ProcessSpec]:
    if board not in BOARDS:
        raise ValueError(f"board {board!r}; expected one of {BOARDS}")
    return [p for p in STAGE_PROCESSES if p.runs_on(board)]
