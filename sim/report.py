"""A run's outputs: the per-frame records, the summary (JSON and text), and the plots.

``summarize`` is pure (records and counters in, a dict out); ``write_outputs`` writes the folder:

- ``frames.jsonl``: one record a frame (``record.py``);
- ``summary.json`` / ``summary.txt``: completed, departures, offsets, distance, frames, the link's health;
- ``path.png``: the track from above with the car's path, coloured by its offset, departures marked;
- ``positions.png``: the position traces, raw midpoint against PAA and Kalman, as the paper's
  figures 5-7;
- ``offset.png``: the offset from the lane centre along the whole run, with the departure limit.

The video is written during the run (``video.py``).
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from lanepilot.base.config import AppConfig

from .loop import Outcome
from .options import SimOptions
from .pieces import tape_state
from .record import FrameRecord, write_records
from .track import Track
from .world import World

log = logging.getLogger("sim")

PLOT_WINDOW_S = 40.0


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def summarize(track: Track, options: SimOptions, config: AppConfig, outcome: Outcome, world: World,
              counters: dict[str, int]) -> dict[str, Any]:
    recs = outcome.records
    pr = world.progress
    latencies = [r.latency_ms for r in recs if r.latency_ms is not None]
    mount = world.mount
    return {
        "track": track.name,
        "title": track.title,
        "conditions": track.conditions(),
        "length_m": round(track.length_m, 2),
        "laps": track.laps,
        "fps": options.fps,
        "clock": options.clock,
        "latency_frames": options.latency_frames,
        "smoothing": config.tracking.smoothing,
        "protocol": config.serial.protocol,
        "no_steer": options.no_steer,
        "pid": list(options.pid) if options.pid else "firmware defaults",
        "world": world.scenery.name,
        "camera_model": world.camera_model.name,
        "camera": {"height_m": mount.height_m, "pitch_deg": mount.pitch_deg},
        "preset": config.preset,
        "camera_profile": config.camera,
        "completed": outcome.completed,
        "end": outcome.end,
        "error": outcome.error,
        "departures": pr.departures,
        "max_offset_cm": round(100 * pr.max_abs_lateral, 2),
        "mean_offset_cm": round(100 * pr.abs_lateral_time / pr.driven_time, 2) if pr.driven_time else None,
        "distance_m": round(min(max(pr.s_total, 0.0), track.length_m), 2),
        "frames": len(recs),
        "sim_time_s": round(world.t_ms / 1000.0, 2),
        "wall_s": round(outcome.wall_s, 1),
        "departure_limit_cm": round(100 * world.departure_limit, 2),
        "lane_model": track.lane_model,
        "pipeline_lane_model": config.lanes.model,
        "lost_decisions": outcome.lost_decisions,
        "stale_stops": outcome.stale_stops,
        "keepalive_waits": outcome.keepalive_waits,
        "keepalive_timeouts": outcome.keepalive_timeouts,
        "firmware": counters,
        "tracking_stop_frames": sum(1 for r in recs if r.stop),
        "both_lanes_measured_frames": sum(1 for r in recs if r.left_status == "measured"
                                         and r.right_status == "measured"),
        "latency_ms_p50": _percentile(latencies, 50),
        "latency_ms_p95": _percentile(latencies, 95),
        "texture_tiles": world.texture.tiles_rendered,
    }


def summary_text(s: dict[str, Any]) -> str:
    lines = [
        f"track {s['track']} ({s['title']}): {', '.join(s['conditions']) or 'plain'}",
        f"  {s['length_m']:.0f} m, {s['laps']} lap(s); {s['fps']:g} fps {s['clock']}, latency +{s['latency_frames']} "
        f"frames, smoothing {s['smoothing']}, {s['protocol']} protocol, gains {s['pid']}"
        + (", NO STEERING" if s["no_steer"] else ""),
        f"  {'COMPLETED' if s['completed'] else 'NOT COMPLETED'} ({s['end']}); departures {s['departures']}; "
        f"offset max {s['max_offset_cm']} cm, mean {s['mean_offset_cm']} cm (departure at "
        f"{s['departure_limit_cm']} cm)",
        f"  distance {s['distance_m']} m, {s['frames']} frames, {s['sim_time_s']} s simulated in {s['wall_s']} s",
        f"  link: {'lost decisions' if s['clock'] == 'lockstep' else 'frames dropped'} {s['lost_decisions']}, "
        f"stale stops {s['stale_stops']}, keepalive waits "
        f"{s['keepalive_waits']} ({s['keepalive_timeouts']} timed out), firmware {s['firmware']}",
        f"  tracking stopped on {s['tracking_stop_frames']} frames; both lanes measured on "
        f"{s['both_lanes_measured_frames']}; latency p50 {_fmt(s['latency_ms_p50'])} ms, "
        f"p95 {_fmt(s['latency_ms_p95'])} ms",
    ]
    if s.get("error"):
        lines.append(f"  error: {s['error']}")
    return "\n".join(lines) + "\n"


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def write_outputs(out_dir: Path | None, track: Track, options: SimOptions, config: AppConfig, outcome: Outcome,
                  world: World, counters: dict[str, int]) -> dict[str, Any]:
    summary = summarize(track, options, config, outcome, world, counters)
    if out_dir is None:
        return summary
    out_dir.mkdir(parents=True, exist_ok=True)
    write_records(out_dir / "frames.jsonl", outcome.records)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out_dir / "summary.txt").write_text(summary_text(summary))
    plot_path(out_dir / "path.png", world, outcome.records)
    plot_positions(out_dir / "positions.png", outcome.records, config.capture.width / 2, track.name)
    plot_offset(out_dir / "offset.png", outcome.records, world.departure_limit, track.name)
    return summary


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _drawn_lines(world: World) -> list[tuple[np.ndarray, float]]:
    """(present per sample, offset) of each line on the floor: the pair's tapes or the markings."""
    track, line = world.track, world.line
    if track.markings:
        from .markings import marking_state

        return [(marking_state(track, line, m)[:, 0] > 0, m.offset_m) for m in track.markings]
    return [(tape_state(track, line, side)[:, 0] > 0, sign * track.line_offset_m)
            for side, sign in (("left", 1.0), ("right", -1.0))]


def plot_path(path: Path, world: World, records: list[FrameRecord]) -> None:
    """The track from above (tape lines, gaps left out) and the car's path coloured by its offset."""
    plt = _pyplot()
    track, line = world.track, world.line
    fig, ax = plt.subplots(figsize=(9, 7))
    for present, offset in _drawn_lines(world):
        xy = line.offset_xy(offset)
        xs = np.where(present, xy[:, 0], np.nan)
        ys = np.where(present, xy[:, 1], np.nan)
        if line.closed:
            xs, ys = np.append(xs, xs[0]), np.append(ys, ys[0])
        ax.plot(xs, ys, color="0.35", lw=1.2)
    if records:
        x = np.array([r.x for r in records])
        y = np.array([r.y for r in records])
        off = np.array([100 * abs(r.lateral_m) for r in records])
        sc = ax.scatter(x, y, c=off, s=2, cmap="viridis", vmin=0, vmax=max(5.0, float(off.max())))
        fig.colorbar(sc, ax=ax, label="offset from lane centre (cm)")
        dep = [r for r in records if r.departed]
        if dep:
            ax.plot([r.x for r in dep], [r.y for r in dep], "rx", ms=5, label="wheel over a line")
            ax.legend(loc="upper right")
        ax.plot([x[0]], [y[0]], "g^", ms=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{track.title}: path ({len(records)} frames)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _window(records: list[FrameRecord]) -> list[FrameRecord]:
    """Up to PLOT_WINDOW_S of driving from the first frame the tracker gave a position."""
    start = next((r.t_s for r in records if r.position_raw is not None), None)
    if start is None:
        return []
    return [r for r in records if start <= r.t_s <= start + PLOT_WINDOW_S]


def plot_positions(path: Path, records: list[FrameRecord], setpoint: float, name: str) -> None:
    """The paper's figures 5-7: raw midpoint against PAA and Kalman, and each against the raw one."""
    plt = _pyplot()
    win = _window(records)
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    t = [r.t_s for r in win]

    def series(attr: str) -> list[float]:
        return [math.nan if getattr(r, attr) is None else getattr(r, attr) for r in win]

    raw, paa, kal = series("position_raw"), series("position_paa"), series("position_kalman")
    panels = ((axes[0], "Fig. 5: PAA and Kalman", (("PAA (n = 8)", paa, "tab:orange"), ("Kalman", kal, "tab:green"))),
              (axes[1], "Fig. 6: PAA against the raw midpoint", (("raw midpoint", raw, "0.5"),
                                                                  ("PAA (n = 8)", paa, "tab:orange"))),
              (axes[2], "Fig. 7: Kalman against the raw midpoint", (("raw midpoint", raw, "0.5"),
                                                                     ("Kalman", kal, "tab:green"))))
    for ax, title, lines in panels:
        for label, values, colour in lines:
            ax.plot(t, values, label=label, color=colour, lw=1.1)
        ax.axhline(setpoint, color="k", lw=0.6, ls="--", label="setpoint")
        ax.set_ylabel("position (px)")
        ax.set_title(title, fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{name}: current position at the ROI's top row")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_offset(path: Path, records: list[FrameRecord], limit_m: float, name: str) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.plot([r.s_m for r in records], [100 * r.lateral_m for r in records], lw=0.8)
    for sign in (1, -1):
        ax.axhline(sign * 100 * limit_m, color="r", lw=0.8, ls="--")
    ax.set_xlabel("distance (m)")
    ax.set_ylabel("offset, left + (cm)")
    ax.set_title(f"{name}: offset from the lane centre (dashed: a wheel reaches a line)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
