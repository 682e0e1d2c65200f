"""One figure of a suite run: throughput, latency, CPU per frame and memory, per configuration.

matplotlib is imported here only, when the figure is drawn, so ``lanepilot`` starts without it.
"""

from __future__ import annotations

from pathlib import Path

from lanepilot.perf.configs import CONFIGURATIONS, MAX, PACED_30, PACED_90
from lanepilot.perf.metrics import RunMetrics, counted
from lanepilot.perf.suite import SuiteResult

WIDTH = 0.38


def _stacked(ax, names: list[str], parts: list[dict[str, float]], unit: str, title: str) -> None:  # type: ignore[no-untyped-def]
    processes = sorted({p for part in parts for p in part})
    bottoms = [0.0] * len(names)
    for process in processes:
        values = [part.get(process, 0.0) for part in parts]
        ax.bar(names, values, bottom=bottoms, label=process)
        bottoms = [b + v for b, v in zip(bottoms, values, strict=True)]
    ax.set_ylabel(unit)
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))


def _pipeline(config: str, metrics: RunMetrics | None, what: str) -> dict[str, float]:
    """The processes a metric counts (the launcher only in-process, where it is the pipeline)."""
    if metrics is None:
        return {}
    values = metrics.cpu_ms_per_frame_by_process if what == "cpu" else metrics.pss_mb
    in_process = CONFIGURATIONS[config].in_process
    return {k: v for k, v in values.items() if counted(k, in_process)}


def draw(result: SuiteResult, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pinnings = [p for p in result.runs if any(result.runs[p].values())]
    main = pinnings[0]
    by_config = {n: r for n, r in result.runs[main].items() if r}
    names = list(by_config)
    fig, axes = plt.subplots(2, 2, figsize=(13, 8))

    ax = axes[0][0]
    for i, pinning in enumerate(pinnings):
        runs = result.runs[pinning]
        xs = [j + (i - (len(pinnings) - 1) / 2) * WIDTH for j in range(len(names))]
        ax.bar(xs, [runs[n][MAX].fps_out if MAX in runs.get(n, {}) else 0.0 for n in names], WIDTH,
               label=f"taskset -c {pinning}")
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("frames/s")
    ax.set_title("throughput, unpaced")
    ax.legend(fontsize=8)

    ax = axes[0][1]
    for i, pacing in enumerate((PACED_30, PACED_90)):
        xs = [j + (i - 0.5) * WIDTH for j in range(len(names))]
        p50 = [by_config[n][pacing].latency.p50_ms if pacing in by_config[n] else 0.0 for n in names]
        p99 = [by_config[n][pacing].latency.p99_ms if pacing in by_config[n] else 0.0 for n in names]
        ax.bar(xs, p50, WIDTH, label=f"p50 at {pacing.name}")
        ax.scatter(xs, p99, marker="_", s=200, color="black")
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("ms, capture -> serial write")
    ax.set_title(f"latency (bars p50, dashes p99), taskset -c {main}")
    ax.legend(fontsize=8)

    paced = {n: by_config[n].get(PACED_30) for n in names}
    _stacked(axes[1][0], names, [_pipeline(n, m, "cpu") for n, m in paced.items()], "ms per frame",
             f"CPU per frame at 30 fps, taskset -c {main}")
    _stacked(axes[1][1], names, [_pipeline(n, m, "pss") for n, m in paced.items()], "MB", "PSS per process")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
