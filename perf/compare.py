"""Each multi-process configuration against the in-process pipeline of the same pinning and run.

These derived figures are what the targets and the baseline judge: ratios and differences within one
run of the suite, never absolute times. A per-hop bus latency is the median publish-to-publish gap of
a hop minus the same gap in-process, where it is the downstream stage's work alone.
"""

from __future__ import annotations

import math
import statistics
from typing import Any

from lanepilot.perf.configs import MAX, PACED_30, PACED_90, Configuration
from lanepilot.perf.launch import Pacing
from lanepilot.perf.metrics import RunMetrics

Runs = dict[Pacing, RunMetrics]


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else math.nan


def slowest_start(runs: Runs) -> tuple[str, float] | None:
    """The process that came up last most often over the launches, and the median time it took."""
    slowest = [max(m.startup_s.items(), key=lambda item: item[1]) for m in runs.values() if m.startup_s]
    if not slowest:
        return None
    names = [name for name, _ in slowest]
    return max(set(names), key=names.count), statistics.median(at for _, at in slowest)


def startup(runs: Runs) -> dict[str, Any]:
    """Median over a configuration's launches (one per pacing)."""
    firsts = [m.first_command_s for m in runs.values()]
    lives = [m.live_s for m in runs.values() if m.live_s is not None]
    wires = [m.first_wire_s for m in runs.values() if m.first_wire_s is not None]
    return {
        "slowest_start": slowest_start(runs),
        "first_command_s": statistics.median(firsts),
        "live_s": statistics.median(lives) if lives else None,
        "first_wire_s": statistics.median(wires) if wires else None,
    }


def hop_bus_ms(runs: Runs, reference: Runs, pacing: Pacing) -> dict[str, float]:
    ours, ref = runs[pacing].stage_gap_ms, reference[pacing].stage_gap_ms
    return {hop: ours[hop] - ref[hop] for hop in ours if hop in ref}


def derive(config: Configuration, runs: Runs, reference: Runs) -> dict[str, Any]:
    """The target metrics (and a few more for the report) of one configuration."""
    paced, ref = runs[PACED_30], reference[PACED_30]
    return {
        "throughput_ratio": _ratio(runs[MAX].fps_out, reference[MAX].fps_out),
        "latency_p50_excess_ms_per_hop": (paced.latency.p50_ms - ref.latency.p50_ms) / config.hops,
        "latency_p99_excess_ms": paced.latency.p99_ms - ref.latency.p99_ms,
        "cpu_ratio": _ratio(paced.cpu_ms_per_frame, ref.cpu_ms_per_frame),
        "pss_total_mb": paced.pss_total_mb,
        "footprint_mb": paced.footprint_mb,
        "first_command_s": startup(runs)["first_command_s"],
        "drops_30fps": paced.drops,
        "drops_90fps_fraction": runs[PACED_90].drop_fraction,
        "hop_bus_ms_30fps": hop_bus_ms(runs, reference, PACED_30),
        "hop_bus_ms_90fps": hop_bus_ms(runs, reference, PACED_90),
    }
