"""``lanepilot sim --all``: every built-in track in turn, with progress, then one table.

``table`` is pure (summaries in, text out), so the benchmark report and the tests format runs the
same way.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lanepilot.base.config import AppConfig
from lanepilot.launch.simrun import run_track, with_laps
from lanepilot.sim.options import SimOptions
from lanepilot.sim.track import Track

log = logging.getLogger("sim")

COLUMNS = ("track", "completed", "departures", "max cm", "mean cm", "distance m", "frames")


def table(summaries: Sequence[dict[str, Any]], title: str = "") -> str:
    """A fixed-width table of runs, with a total line (the benchmark's format)."""
    rows = [COLUMNS]
    for s in summaries:
        rows.append((s["track"], "yes" if s["completed"] else f"no ({s['end']})", str(s["departures"]),
                     f"{s['max_offset_cm']:.1f}", "-" if s["mean_offset_cm"] is None else f"{s['mean_offset_cm']:.1f}",
                     f"{s['distance_m']:.1f}", str(s["frames"])))
    if summaries:
        done = sum(1 for s in summaries if s["completed"])
        means = [s["mean_offset_cm"] for s in summaries if s["mean_offset_cm"] is not None]
        rows.append(("total", f"{done}/{len(summaries)}", str(sum(s["departures"] for s in summaries)),
                     f"{max(s['max_offset_cm'] for s in summaries):.1f}",
                     f"{sum(means) / len(means):.1f}" if means else "-",
                     f"{sum(s['distance_m'] for s in summaries):.1f}", str(sum(s["frames"] for s in summaries))))
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS))]
    lines = [title] if title else []
    for i, row in enumerate(rows):
        lines.append("  ".join(cell.ljust(w) if j == 0 else cell.rjust(w) for j, (cell, w) in
                               enumerate(zip(row, widths, strict=True))).rstrip())
        if i == 0 or i == len(rows) - 2:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n"


def run_all(tracks: Sequence[Track], options: SimOptions, base: AppConfig, out_dir: Path,
            router: str | None = None) -> list[dict[str, Any]]:
    """Run each track (outputs in ``out_dir/<track>``), log progress, write ``table.txt`` and ``runs.json``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    summaries: list[dict[str, Any]] = []
    start = time.monotonic()
    tracks = [with_laps(t, options.laps) for t in tracks]
    total_m = sum(t.length_m for t in tracks)
    done_m = 0.0
    for i, track in enumerate(tracks, 1):
        log.info("[%d/%d] %s: %s (%.0f m; %.0f of %.0f m done, %.0f s so far)", i, len(tracks), track.name,
                 track.title, track.length_m, done_m, total_m, time.monotonic() - start)
        result = run_track(track, options, base, out_dir / track.name, router=router)
        summaries.append(result.summary)
        done_m += result.summary["distance_m"]
        s = result.summary
        log.info("[%d/%d] %s: %s, departures %d, max offset %.1f cm, %d frames in %.0f s", i, len(tracks),
                 track.name, "completed" if s["completed"] else f"NOT completed ({s['end']})", s["departures"],
                 s["max_offset_cm"], s["frames"], s["wall_s"])
        if s["end"] == "interrupted":
            break
    text = table(summaries, f"lanepilot sim --all: {options.fps:g} fps {options.clock}, "
                            f"latency +{options.latency_frames} frames, smoothing {base.tracking.smoothing}")
    (out_dir / "table.txt").write_text(text)
    (out_dir / "runs.json").write_text(json.dumps(summaries, indent=2) + "\n")
    return summaries
