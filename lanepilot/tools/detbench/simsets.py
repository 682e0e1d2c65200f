"""Bench 2, the simulator's labelled frames: every world, the tuning half and the reporting half apart.

The data set is ``lanepilot simlabels``' (``lanepilot.tools.simlabels``): folders of frames whose labels
are the world's geometry, ``OUT/1-tune/...`` and ``OUT/2-report/...``, each folder a source of its own
with the camera profile to read it with (``source.toml``). The bench writes one (or takes ``--labels
DIR``) and scores each half with eval's code, one row per source (a world and camera model) and half.
"""

from __future__ import annotations

import importlib.util
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lanepilot.base.config import AppConfig
from lanepilot.tools.evaluation.labels import FrameLabel
from lanepilot.tools.evaluation.runner import run_sources

from .settings import Settings
from .verdict import BenchResult, Row, at_least, at_most, rate_text

__all__ = ["COLUMNS", "FRAMES", "QUICK_FRAMES", "run_simsets", "sim_row"]

log = logging.getLogger(__name__)

GENERATOR = "lanepilot.tools.simlabels"
FRAMES = 2400
QUICK_FRAMES = 48
QUICK_SEEDS = (0, 1)
EVERY_LANE_PCT = 95.0
ERROR_P90_PCT = 2.0
FALLBACK_CAMERA = "smallcar"
COLUMNS = ("source", "half", "camera", "frames", "every lane [95% CI]", "both lanes [95% CI]", "err p90 %")


def sim_row(source: str, half: str, camera: str, summary: Any) -> Row:
    """A source's row for one half: every labelled tape found in >= 95% of frames, error p90 <= 2%."""
    s = summary
    every = None if s.all_found.rate is None else 100.0 * s.all_found.rate
    return Row(
        cells=(source, half, camera, str(s.frames), rate_text(s.all_found.k, s.all_found.n, s.all_found.low,
                                                                s.all_found.high),
               rate_text(s.both.k, s.both.n, s.both.low, s.both.high),
               "-" if s.error_p90 is None else f"{s.error_p90:.2f}"),
        checks=(at_least("every lane", every, EVERY_LANE_PCT, "%"),
                at_most("err p90", s.error_p90, ERROR_P90_PCT, "%")),
        data={"summary": s.as_dict()},
    )


def _missing() -> str | None:
    if importlib.util.find_spec(GENERATOR) is None:
        return f"{GENERATOR} (the labelled-frame generator) is not in this tree yet"
    try:
        from lanepilot.tools.evaluation.labels import load_source_folder, source_folders  # noqa: F401
    except ImportError:
        return "eval cannot read the simulator's source folders (labels.source_folders) yet"
    return None


def generate(out: Path, quick: bool) -> dict[str, Any]:
    """Write the data set below ``out`` with the generator's own plan (every world, camera, track)."""
    from lanepilot.sim.trackfile import builtin_tracks
    from lanepilot.tools import simlabels

    seeds = list(QUICK_SEEDS if quick else simlabels.DEFAULT_SEEDS)
    specs = simlabels.plan(QUICK_FRAMES if quick else FRAMES, simlabels.world_names(), simlabels.camera_names(), seeds)
    log.info("sim-labels: writing %d sets, %d frames each, to %s", len(specs), specs[0].frames, out)
    return dict(simlabels.generate(out, specs, builtin_tracks()))


def _halves(root: Path) -> list[tuple[str, list[FrameLabel]]]:
    from lanepilot.tools import simlabels
    from lanepilot.tools.evaluation.labels import load_source_folder, source_folders

    out = []
    for half, folder in simlabels.SPLIT_DIRS.items():
        frames: list[FrameLabel] = []
        for source in source_folders(root / folder) if (root / folder).is_dir() else []:
            frames.extend(load_source_folder(source))
        out.append((half, frames))
    return out


def run_simsets(settings: Settings) -> BenchResult:
    result = BenchResult("sim-labels", "Sim-labelled frames, every world: tuning half and reporting half", COLUMNS)
    missing = _missing()
    if missing is not None:
        result.skipped = missing
        return result
    root = settings.labels
    if root is None:
        root = settings.out / "simlabels"
        result.details["dataset"] = generate(root, settings.quick)
    halves = _halves(root)
    if not any(frames for _, frames in halves):
        result.skipped = f"no labelled frames in {root} (expected 1-tune/ and 2-report/ source folders)"
        return result
    for half, frames in halves:
        cameras = _cameras(frames)

        def configure(source: str, cameras: dict[str, str] = cameras) -> tuple[str, AppConfig]:
            camera = cameras.get(source) or FALLBACK_CAMERA
            return camera, settings.config(camera)

        for run in run_sources(frames, configure, track=False):
            result.add(sim_row(run.source, half, run.camera, run.summary))
    result.notes.append(
        f"Preset {settings.preset_name}; data set {root}; each source (world and camera model) at the camera "
        "profile its source.toml names. The halves are the generator's: even seeds tune, odd seeds report.")
    if settings.quick:
        result.notes.append(f"Quick: at least {QUICK_FRAMES} frames, seeds {QUICK_SEEDS} only.")
    return result


def _cameras(frames: Sequence[FrameLabel]) -> dict[str, str]:
    cameras: dict[str, str] = {}
    for frame in frames:
        camera = getattr(frame, "camera", "")
        if camera:
            cameras.setdefault(frame.source, camera)
    return cameras
