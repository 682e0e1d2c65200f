"""The simulator benchmark: ``lanepilot sim --all`` at 6 and 30 fps, each smoothing, and with extra latency.

``python -m lanepilot.tools.simbench --out runs/bench`` runs every configuration over every built-in
track (lockstep, so the numbers are the same on any machine; nothing here is timed) and writes
``benchmark.md``: a block per configuration with a row per track, then one summary row each.
Each configuration's runs are also kept, as ``lanepilot sim --all`` writes them.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
from pathlib import Path
from typing import Any

from lanepilot.base.config import DEFAULT_PRESET
from lanepilot.base.lifecycle import setup_logging
from lanepilot.sim.options import SimOptions
from lanepilot.sim.trackfile import builtin_tracks
from lanepilot.tools.simbatch import run_all, table
from lanepilot.tools.simtune import Condition, config_for, overrides_by_rate

log = logging.getLogger("sim")

CONFIGURATIONS = ("6:none", "6:paa", "6:kalman", "30:none", "30:paa", "30:kalman", "30:kalman:2", "6:kalman:2")


def summary_row(cond: str, runs: list[dict[str, Any]]) -> str:
    done = sum(1 for r in runs if r["completed"])
    means = [r["mean_offset_cm"] for r in runs if r["mean_offset_cm"] is not None]
    return (f"| {cond} | {done}/{len(runs)} | {sum(r['departures'] for r in runs)} | "
            f"{max(r['max_offset_cm'] for r in runs):.1f} | {sum(means) / len(means) if means else 0:.1f} | "
            f"{sum(r['distance_m'] for r in runs):.0f} | {sum(r['frames'] for r in runs)} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lanepilot.tools.simbench", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs") / "bench")
    parser.add_argument("--configurations", nargs="+", default=list(CONFIGURATIONS),
                        help="FPS:SMOOTHING[:LATENCY] each")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="pipeline config override for every run (repeatable)")
    parser.add_argument("--set-at", action="append", default=[], nargs=2, metavar=("FPS", "SECTION.KEY=VALUE"),
                        help="override for the runs at one frame rate (repeatable)")
    parser.add_argument("--laps", type=int, help="override the loops' laps (quick checks)")
    parser.add_argument("--preset", help="algorithm values (default lanepilot; paper is the paper's)")
    parser.add_argument("--camera", help="camera profile (default: the preset's)")
    args = parser.parse_args(argv)
    setup_logging("bench")
    os.environ["LANEPILOT_LOG"] = "WARNING"
    layers = overrides_by_rate(args.set, args.set_at)
    tracks = builtin_tracks()
    results: dict[str, list[dict[str, Any]]] = {}
    blocks = []
    for text in args.configurations:
        cond = Condition.parse(text)
        base = config_for(layers, cond, args.preset, args.camera)
        options = SimOptions(fps=cond.fps, latency_frames=cond.latency, laps=args.laps, video=False)
        label = f"{cond.fps:g}fps-{cond.smoothing}" + (f"-lat{cond.latency}" if cond.latency else "")
        runs = run_all(tracks, options, base, args.out / label)
        results[str(cond)] = runs
        blocks.append(table(runs, f"{cond}"))
        (args.out / "benchmark.json").write_text(
            json.dumps({"preset": args.preset, "camera": args.camera, "set": args.set, "set_at": args.set_at,
                        "results": results}, indent=1) + "\n")
        if any(r["end"] == "interrupted" for r in runs):
            return 130
    lines = ["| configuration | completed | departures | max offset cm | mean offset cm | distance m | frames |",
             "|---|---|---|---|---|---|---|"]
    lines += [summary_row(c, runs) for c, runs in results.items()]
    at = [f"at {fps} fps {kv}" for fps, kv in args.set_at]
    text = (f"preset {args.preset or DEFAULT_PRESET}, camera {args.camera or 'as the preset names'}; overrides: "
            + (", ".join([*args.set, *at]) or "none") + "\n\n" + "\n".join(lines) + "\n\n"
            + "\n".join(f"```\n{b}```" for b in blocks))
    (args.out / "benchmark.md").write_text(text)
    log.info("benchmark table in %s", args.out / "benchmark.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
