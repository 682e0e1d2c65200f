"""The wiring table: every process lanepilot runs, listed once, with what it reads, writes and tunes.

Each entry names its module (what ``python -m`` runs), the boards it runs on, its input and output
topics, its step factory (a one-in, one-out stage: ``module:Class``, built from its own config
section) and the config section it serves live. The launcher, in-process mode, health and ``top``,
replay and compare, the param server and the simulator's bus all read this table; none restates it.

Board ``A`` runs capture and preprocess, board ``B`` hough, tracking and serial (the paper's two-Pi
idea); ``single`` runs all. Each board runs its own Zenoh hub first. Step factories are named, not
imported, so reading the table costs no stage's imports.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from lanepilot.base.codec import STAGES
from lanepilot.bus.topics import CONTROL, DECISIONS, EDGES, FRAMES, LANES, STEERING, TELEMETRY, Topic

BOARDS = ("single", "A", "B")


@dataclass(frozen=True)
class ProcessSpec:
    name: str
    module: str
    boards: tuple[str, ...]
    inputs: tuple[Topic, ...] = ()
    outputs: tuple[Topic, ...] = ()
    step: str | None = None
    """``module:Class`` of a one-in, one-out step, called with its ``params`` section (and ``step_options``)."""
    params: str | None = None
    """The config section it takes, and serves live (``lanepilot param``)."""
    step_options: tuple[tuple[str, str], ...] = ()
    """Further keyword arguments of the step, each ``(argument, "section.key")`` of the config."""

    def runs_on(self, board: str) -> bool:
        return board == "single" or board in self.boards

    @property
    def output(self) -> Topic | None:
        """The per-frame topic it publishes (its first output)."""
        return self.outputs[0] if self.outputs else None

    def step_factory(self) -> Callable[..., Any]:
        if self.step is None:
            raise ValueError(f"{self.name} has no step: it runs its own loop ({self.module})")
        module, _, name = self.step.partition(":")
        return getattr(importlib.import_module(module), name)

    def build_step(self, config: Any) -> Any:
        """The step, from its own config section (never the whole config) and its declared options."""
        options = {arg: getattr(getattr(config, section), key)
                   for arg, (section, _, key) in ((a, k.partition(".")) for a, k in self.step_options)}
        return self.step_factory()(getattr(config, str(self.params)), **options)


HUB = ProcessSpec("hub", "lanepilot.bus.hub", ("A", "B"))
PIPELINE: tuple[ProcessSpec, ...] = (
    ProcessSpec("capture", "lanepilot.stages.capture.node", ("A",), outputs=(FRAMES,)),
    ProcessSpec("preprocess", "lanepilot.stages.preprocess", ("A",), (FRAMES,), (EDGES,),
                "lanepilot.stages.preprocess.step:PreprocessStep", "preprocess",
                (("pack_edges", "bus.pack_edges"),)),
    ProcessSpec("hough", "lanepilot.stages.hough", ("B",), (EDGES,), (LANES,),
                "lanepilot.stages.hough.step:HoughStep", "hough",
                (("lane_model", "lanes.model"), ("centre_offset", "lanes.centre_offset"))),
    ProcessSpec("tracking", "lanepilot.stages.tracking", ("B",), (LANES,), (STEERING,),
                "lanepilot.stages.tracking.step:TrackingStep", "tracking",
                (("centre_offset", "lanes.centre_offset"), ("frame_rate", "capture.fps"))),
    ProcessSpec("serial", "lanepilot.stages.serial.node", ("B",), (STEERING, CONTROL), (DECISIONS, TELEMETRY),
                params="pid"),
)
"""In pipeline order, which is also the order of the stamp slots in every message's header."""
BY_NAME: dict[str, ProcessSpec] = {p.name: p for p in PIPELINE}
SOURCE = "capture"
"""The stage whose clean exit (end of input) ends the run."""
TRANSFORMS: tuple[ProcessSpec, ...] = tuple(p for p in PIPELINE if p.step is not None)
"""The one-in, one-out stages, run by the generic shell (``lanepilot.stages.transform``)."""
SECTION_OF_STAGE: dict[str, str] = {p.name: p.params for p in PIPELINE if p.params is not None}
STAGE_OF_SECTION: dict[str, str] = {section: stage for stage, section in SECTION_OF_STAGE.items()}

if tuple(p.name for p in PIPELINE) != STAGES:
    raise ImportError(f"the wiring table {[p.name for p in PIPELINE]} disagrees with the header's stamp slots {STAGES}")


def stages_for(board: str) -> list[ProcessSpec]:
    if board not in BOARDS:
        raise ValueError(f"board {board!r}; expected one of {BOARDS}")
    return [p for p in PIPELINE if p.runs_on(board)]


def process_of_module(module: str) -> str | None:
    """Which process a ``python -m`` module runs (for tools that find processes by command line)."""
    return next((p.name for p in (HUB, *PIPELINE) if p.module == module), None)


STAGE_IO: dict[str, tuple[str, str]] = {p.name: (p.inputs[0].name, p.outputs[0].name) for p in PIPELINE if p.inputs}
"""Each comparable stage's input and output topic, from the wiring table (capture's input is the world)."""
