"""Bench 1, the real dev frames of every source, scored by eval's own code (``run_sources``).

Each source runs at its own camera profile, as ``lanepilot eval`` does (a TuSimple frame read with the
car's camera means nothing). When eval has its tuning/reporting split, each source is also shown per
half, by eval's own rule, so a detector fitted to the tuning half shows it on the other.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from lanepilot.base.config import AppConfig
from lanepilot.tools.evaluation.labelled import image_size
from lanepilot.tools.evaluation.labels import FrameLabel, discover, group_by_source
from lanepilot.tools.evaluation.runner import FrameResult, camera_for, run_sources
from lanepilot.tools.evaluation.scoring import SourceSummary, summarize

from .settings import Settings
from .verdict import BenchResult, Check, Row, at_least, rate_text

__all__ = ["COLUMNS", "QUICK_PER_SOURCE", "TARGETS", "real_rows", "run_real", "split_of"]

log = logging.getLogger(__name__)

TARGETS: dict[str, tuple[str, float]] = {"tusimple": ("both", 95.0), "culane": ("both", 70.0),
                                         "tape": ("all_found", 95.0)}
"""Per source: which rate is judged (both lanes, or every labelled lane) and its floor in %."""
RATE_NAMES = {"both": "both lanes", "all_found": "every lane"}
QUICK_PER_SOURCE = 6
COLUMNS = ("source", "half", "camera", "frames", "both lanes [95% CI]", "every labelled lane [95% CI]",
           "err p90 %", "ms/frame")


Split = Callable[[Sequence[FrameLabel], str], list[FrameLabel]]


def split_of() -> Split | None:
    """Eval's tuning/reporting split (``split_frames``), or None while eval has none."""
    try:
        from lanepilot.tools.evaluation.runner import split_frames
    except ImportError:
        return None
    return split_frames


def quick_subset(frames: Sequence[FrameLabel], per_source: int = QUICK_PER_SOURCE) -> list[FrameLabel]:
    """A few frames of each source, spread over it (the same ones every time)."""
    out: list[FrameLabel] = []
    for labels in group_by_source(frames).values():
        step = max(1, len(labels) // per_source)
        out.extend(labels[::step][:per_source])
    return out


def check_for(source: str, summary: SourceSummary) -> tuple[Check, ...]:
    """The source's target as a check, or none for a source without one (held-out frames)."""
    if source not in TARGETS:
        return ()
    which, floor = TARGETS[source]
    rate = getattr(summary, which)
    value = None if rate.rate is None else 100.0 * rate.rate
    return (at_least(RATE_NAMES[which], value, floor, "%"),)


def real_rows(source: str, half: str, camera: str, summary: SourceSummary, judged: bool = True) -> Row:
    """A source's row; ``judged`` False shows the figures without the target (the halves)."""
    s = summary
    return Row(
        cells=(source, half, camera, str(s.frames), rate_text(s.both.k, s.both.n, s.both.low, s.both.high),
               rate_text(s.all_found.k, s.all_found.n, s.all_found.low, s.all_found.high),
               "-" if s.error_p90 is None else f"{s.error_p90:.2f}",
               "-" if s.ms_per_frame is None else f"{s.ms_per_frame:.1f}"),
        checks=check_for(source, s) if judged else (),
        data={"summary": s.as_dict()},
    )


def _halves(frames: Sequence[FrameLabel]) -> list[tuple[str, set[str]]]:
    split = split_of()
    if split is None:
        return []
    return [(half, {f.key for f in split(frames, half)}) for half in ("tune", "report")]


def run_real(settings: Settings) -> BenchResult:
    result = BenchResult("real", "Real dev frames, every source (eval's scoring, each source at its own camera)",
                         COLUMNS)
    root = settings.data
    if not root.is_dir():
        result.skipped = f"no data folder {root} (set LANEPILOT_DATA or put the shared data at ../shared/data/lanes)"
        return result
    frames = discover(root, image_size)
    if settings.quick:
        frames = quick_subset(frames)
    if not frames:
        result.skipped = f"no labelled frames below {root}"
        return result
    halves = _halves(frames)
    cameras: dict[str, str] = {}

    def configure(source: str) -> tuple[str, AppConfig]:
        camera = camera_for(source, None)
        cameras[source] = camera
        return camera, settings.config(camera)

    runs = run_sources(frames, configure, track=False)
    for run in runs:
        result.add(real_rows(run.source, "all", run.camera, run.summary))
        for half, keys in halves:
            chosen = [r for r in run.frames if r.label.key in keys]
            result.add(real_rows(run.source, half, run.camera, _summary(run.source, chosen), judged=False))
    profiles = ", ".join(f"{source}: {camera}" for source, camera in cameras.items())
    result.notes.append(
        f"Preset {settings.preset_name}; each source at its own camera profile ({profiles}); "
        "a lane is found within 3% of the width at both scoring rows. Judged: both lanes (TuSimple, CULane), "
        "every labelled tape (tape); the rate itself, not its interval's bound.")
    if halves:
        result.notes.append("Halves: eval's split (`lanepilot eval --split tune|report`), each source's frames "
                            "in path order, first half tuning, second reporting; shown, not judged (the target "
                            "is on every dev frame, as before).")
    else:
        result.notes.append("Eval has no tuning/reporting split yet: every frame in one row per source.")
    if settings.quick:
        result.notes.append(f"Quick: {QUICK_PER_SOURCE} frames of each source only.")
    return result


def _summary(source: str, results: Sequence[FrameResult]) -> SourceSummary:
    return summarize(source, [r.score for r in results], [r.ms for r in results])
