"""Tune the firmware's PID gains against the tracks: ``python -m lanepilot.tools.simtune``.

Every candidate (Kp, Ki, Kd) drives every chosen track under every condition (frame rate, smoothing,
extra latency) with the whole pipeline; the gains reach the firmware as its own config frames at
reset (``--pid``). Candidates are ranked by failures (runs not completed plus lane departures), then
by the largest offset from the lane centre, then the mean. The table it writes (``tuning.md``) is
what justifies the defaults in ``firmware/src/lp_config.h`` (see sim/README.md).
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lanepilot.base.config import load_config, parse_override
from lanepilot.base.lifecycle import setup_logging
from lanepilot.launch.simrun import run_track, with_laps
from lanepilot.sim.options import SimOptions
from lanepilot.sim.trackfile import builtin_tracks, load_track

log = logging.getLogger("sim")


@dataclass(frozen=True)
class Condition:
    """A driving condition: camera rate, the smoothing that drives, extra frames of latency."""

    fps: float
    smoothing: str
    latency: int = 0

    @classmethod
    def parse(cls, text: str) -> Condition:
        """``FPS:SMOOTHING[:LATENCY]``, e.g. ``6:paa`` or ``30:kalman:2``."""
        parts = text.split(":")
        return cls(float(parts[0]), parts[1], int(parts[2]) if len(parts) > 2 else 0)

    def __str__(self) -> str:
        return f"{self.fps:g} fps {self.smoothing}" + (f" +{self.latency}" if self.latency else "")


def overrides_by_rate(sets: list[str], sets_at: list[list[str]]) -> dict[float | None, dict[str, dict[str, Any]]]:
    """``--set`` (every run, key None) and ``--set-at FPS S.K=V`` (runs at that frame rate) as config layers."""
    layers: dict[float | None, dict[str, dict[str, Any]]] = {None: {}}
    for fps, text in [(None, t) for t in sets] + [(float(f), t) for f, t in sets_at]:
        section, key, value = parse_override(text)
        layers.setdefault(fps, {}).setdefault(section, {})[key] = value
    return layers


def config_for(layers: dict[float | None, dict[str, dict[str, Any]]], cond: Condition,  # type: ignore[no-untyped-def]
               preset: str | None = None, camera: str | None = None):
    """The pipeline config of one condition: preset and camera, ``--set``, then ``--set-at`` for its rate."""
    merged: dict[str, dict[str, Any]] = {k: dict(v) for k, v in layers[None].items()}
    for section, values in layers.get(cond.fps, {}).items():
        merged.setdefault(section, {}).update(values)
    merged.setdefault("tracking", {})["smoothing"] = cond.smoothing
    return load_config(preset=preset, camera=camera, overrides=merged)


def score(runs: list[dict[str, Any]]) -> tuple[int, float, float]:
    """(failures, worst max offset, mean of mean offsets): lower is better."""
    failures = sum((not r["completed"]) + r["departures"] for r in runs)
    worst = max(r["max_offset_cm"] for r in runs)
    means = [r["mean_offset_cm"] for r in runs if r["mean_offset_cm"] is not None]
    return failures, worst, sum(means) / len(means) if means else float("inf")


def markdown(results: list[dict[str, Any]], conditions: list[Condition]) -> str:
    """One row per candidate, best first: failures and worst/mean offset per condition and overall."""
    head = ("| Kp | Ki | Kd | " + " | ".join(f"{c}: fail / max / mean cm" for c in conditions)
            + " | all: fail / max cm |")
    rule = "|" + "---|" * (4 + len(conditions))
    rows = [head, rule]
    for r in sorted(results, key=lambda r: tuple(r["score"])):
        cells = []
        for c in conditions:
            f, worst, mean = score(r["by_condition"][str(c)])
            cells.append(f"{f} / {worst:.1f} / {mean:.1f}")
        f, worst, _ = r["score"]
        rows.append(f"| {r['pid'][0]:g} | {r['pid'][1]:g} | {r['pid'][2]:g} | " + " | ".join(cells)
                    + f" | {f} / {worst:.1f} |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lanepilot.tools.simtune", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs") / "tune")
    parser.add_argument("--tracks", nargs="*", help="track names or files (default: all built-in)")
    parser.add_argument("--laps", type=int, default=1, help="laps of each loop (default 1)")
    parser.add_argument("--conditions", nargs="+", default=["6:kalman", "6:paa", "30:kalman"],
                        help="FPS:SMOOTHING[:LATENCY] each")
    parser.add_argument("--kp", type=float, nargs="+", default=[0.3, 0.4, 0.5])
    parser.add_argument("--ki", type=float, nargs="+", default=[0.0])
    parser.add_argument("--kd", type=float, nargs="+", default=[0.0])
    parser.add_argument("--candidates", nargs="*", default=[], metavar="KP,KI,KD",
                        help="explicit candidates (instead of the --kp/--ki/--kd grid)")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="pipeline config override for every run (repeatable)")
    parser.add_argument("--set-at", action="append", default=[], nargs=2, metavar=("FPS", "SECTION.KEY=VALUE"),
                        help="override for the runs at one frame rate (repeatable)")
    args = parser.parse_args(argv)
    setup_logging("tune")
    os.environ["LANEPILOT_LOG"] = "WARNING"
    tracks = [with_laps(load_track(t), args.laps) for t in args.tracks] if args.tracks else [
        with_laps(t, args.laps) for t in builtin_tracks()]
    conditions = [Condition.parse(c) for c in args.conditions]
    if args.candidates:
        grid = [tuple(float(v) for v in c.split(",")) for c in args.candidates]
    else:
        grid = list(itertools.product(args.kp, args.ki, args.kd))
    layers = overrides_by_rate(args.set, args.set_at)
    args.out.mkdir(parents=True, exist_ok=True)
    results: list[dict[str, Any]] = []
    start = time.monotonic()
    for n, pid in enumerate(grid, 1):
        by_condition: dict[str, list[dict[str, Any]]] = {}
        for cond in conditions:
            base = config_for(layers, cond)
            options = SimOptions(fps=cond.fps, latency_frames=cond.latency, pid=pid, video=False)  # type: ignore[arg-type]
            runs = []
            for track in tracks:
                summary = run_track(track, options, base, None).summary
                if summary["end"] == "interrupted":
                    log.warning("interrupted")
                    return 130
                runs.append(summary)
                log.info("gains %s, %s, %s: %s, departures %d, max %.1f cm", pid, cond, track.name,
                         "completed" if summary["completed"] else f"NOT completed ({summary['end']})",
                         summary["departures"], summary["max_offset_cm"])
            by_condition[str(cond)] = runs
        all_runs = [r for runs in by_condition.values() for r in runs]
        results.append({"pid": list(pid), "score": list(score(all_runs)), "by_condition": by_condition,
                        "set": args.set, "set_at": args.set_at})
        log.info("[%d/%d] gains %s: failures %d, worst %.1f cm, mean %.1f cm (%.0f s so far)", n, len(grid), pid,
                 *score(all_runs), time.monotonic() - start)
        (args.out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
        (args.out / "tuning.md").write_text(markdown(results, conditions))
    log.info("table in %s", args.out / "tuning.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
