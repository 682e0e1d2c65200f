"""``soak.png``: memory, latency, open files and threads over the run (with the other work beside it),
and each fault's stop and resume.

matplotlib is imported here only, when the figure is drawn.
"""

from __future__ import annotations

from pathlib import Path

from lanepilot.perf.soak.invariants import RESUME_BOUND_S, STOP_BOUND_S
from lanepilot.perf.soak.run import SoakRun
from lanepilot.perf.soak.verdict import Verdict


def plot_soak(run: SoakRun, verdict: Verdict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    start = run.started_s
    readings = run.resources.readings
    t = [(r.t_s - start) / 60 for r in readings]
    fig, axes = plt.subplots(4, 1, figsize=(11, 12), sharex=True)
    memory, latency, counts, faults = axes
    if any(r.footprint_kb is not None for r in readings):
        memory.plot(t, [r.footprint_kb / 1024 if r.footprint_kb is not None else float("nan") for r in readings],
                    label="footprint (distinct pages)")
    memory.plot(t, [sum(p.rss_kb for p in r.processes.values()) / 1024 for r in readings], label="RSS, summed")
    memory.plot(t, [r.shm_kb / 1024 for r in readings], label="/dev/shm (Zenoh)")
    memory.set_ylabel("MB")
    memory.legend(fontsize=8)
    memory.set_title(f"soak {run.options.minutes:g} min at {run.options.fps:g} fps"
                     f"{' with chaos' if run.options.chaos else ''}: {'PASS' if verdict.ok else 'FAIL'}")
    centres = [(b.start_s + 0.5 * (verdict.bins[1].start_s if len(verdict.bins) > 1 else 60)) / 60
               for b in verdict.bins]
    latency.plot(centres, [b.p50_ms for b in verdict.bins], marker=".", label="p50")
    latency.plot(centres, [b.p99_ms for b in verdict.bins], marker=".", label="p99")
    latency.set_ylabel("latency (ms)")
    latency.legend(fontsize=8, loc="upper left")
    cpu = latency.twinx()
    cpu.plot(centres, [b.cpu_ms_per_frame for b in verdict.bins], color="tab:green", marker=".",
             label="CPU per frame, all processes")
    cpu.set_ylabel("CPU (ms per frame)")
    cpu.legend(fontsize=8, loc="upper right")
    if any(b.other_cpu_pct is not None for b in verdict.bins):
        counts_other = counts.twinx()
        counts_other.plot(centres, [b.other_cpu_pct for b in verdict.bins], color="tab:red", marker=".",
                          label="other work on the machine")
        counts_other.set_ylabel("other work (% of a core)")
        counts_other.legend(fontsize=8, loc="lower right")
    counts.plot(t, [sum(p.fds for p in r.processes.values()) for r in readings], label="open files, all processes")
    counts.plot(t, [sum(p.threads for p in r.processes.values()) for r in readings], label="threads, all processes")
    counts.legend(fontsize=8)
    for f in verdict.faults:
        for ax in (latency, counts):
            ax.axvline(f.at_s / 60, color="grey", alpha=0.2, linewidth=0.8)
    if verdict.faults:
        at = [f.at_s / 60 for f in verdict.faults]
        faults.scatter([a for a, f in zip(at, verdict.faults, strict=True) if f.needs_stop and f.stop_ms is not None],
                       [f.stop_ms for f in verdict.faults if f.needs_stop and f.stop_ms is not None], marker="v",
                       label="stop (ms after the fault)")
        faults.scatter([a for a, f in zip(at, verdict.faults, strict=True) if f.resume_ms is not None],
                       [f.resume_ms for f in verdict.faults if f.resume_ms is not None], marker="^",
                       label="resume (ms after recovery)")
        faults.axhline(STOP_BOUND_S * 1000, color="tab:blue", linestyle="--", linewidth=0.8)
        faults.axhline(RESUME_BOUND_S * 1000, color="tab:orange", linestyle="--", linewidth=0.8)
        for a, f in zip(at, verdict.faults, strict=True):
            if not f.ok:
                faults.annotate(f.name, (a, RESUME_BOUND_S * 1000), fontsize=7, color="red", rotation=90)
        faults.set_yscale("log")
        faults.legend(fontsize=8)
    faults.set_ylabel("ms")
    faults.set_xlabel("minutes")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
