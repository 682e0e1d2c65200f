"""Run the chosen benches in turn and write ``tables.md`` and ``results.json`` after each one.

Writing after every bench means a run cut short (Ctrl-C, a session's end) still leaves the tables of
what it finished. The exit code says whether every target was met: 0 yes, 3 a target was missed
(the list is logged and closes ``tables.md``), 1 a bench could not run at all.
"""

from __future__ import annotations

import json
import logging
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .settings import Settings
from .verdict import BenchResult, format_markdown, missed_checks

__all__ = ["EXIT_ERROR", "EXIT_MISSED", "estimate", "run_benches", "write_outputs"]

log = logging.getLogger("lanepilot.bench")

EXIT_MISSED = 3
EXIT_ERROR = 1
EXIT_INTERRUPTED = 130
SCORE_LABELS_S = 40.0
"""Scoring a sim-labelled data set of 2,400 frames that is already written (``--labels``)."""
TITLES = {
    "real": "real dev frames",
    "sim-labels": "sim-labelled frames",
    "closed-loop": "closed loop, lockstep grid",
    "realtime": "closed loop, real-time cases",
    "sequence": "real tape sequence",
    "cost": "cost",
}


def _cases(name: str, settings: Settings) -> list[Any]:
    from .closedloop import bench_tracks, grid_cases, realtime_cases
    from .worlds import world_names

    make = grid_cases if name == "closed-loop" else realtime_cases
    return make(world_names(settings.worlds), bench_tracks(settings), settings.quick)


def estimate(name: str, settings: Settings) -> float:
    """Expected wall seconds of one bench."""
    from .plan import case_seconds, data_seconds

    if name in ("closed-loop", "realtime"):
        return sum(case_seconds(c) for c in _cases(name, settings))
    if name == "sim-labels" and settings.labels is not None:
        return SCORE_LABELS_S  # a data set already written: scoring only
    return data_seconds(name, settings.quick)


def _runner(name: str, checkpoint: Callable[[BenchResult], None]) -> Callable[[Settings], BenchResult]:
    """The bench's function; the closed-loop ones call ``checkpoint`` with their table after every run."""
    from .plan import case_seconds

    if name == "real":
        from .real import run_real

        return run_real
    if name == "sim-labels":
        from .simsets import run_simsets

        return run_simsets
    if name == "closed-loop":
        from .closedloop import run_grid

        return lambda s: run_grid(s, case_seconds, checkpoint)
    if name == "realtime":
        from .closedloop import run_realtime

        return lambda s: run_realtime(s, case_seconds, checkpoint)
    if name == "sequence":
        from .sequence import run_sequence

        return run_sequence
    if name == "cost":
        from .cost import run_cost

        return run_cost
    raise ValueError(f"unknown bench {name!r}")


def _commit() -> str:
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True, timeout=10,
                             check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def _header(settings: Settings, meta: dict[str, Any], results: list[BenchResult]) -> list[str]:
    lines = [f"# Detector benchmark: preset `{meta['preset']}`, camera `{meta['camera']}`", "",
             f"`lanepilot bench-detector` at {meta['started']} (code {meta['commit']})"
             + (", **quick** (a small version of each bench, not the issue's figures)" if settings.quick else "")
             + ".", "", "| bench | result | took | estimated |", "|---|---|---|---|"]
    for r in results:
        verdict = ("skipped" if r.skipped and not r.details.get("error") else "error" if r.details.get("error")
                   else "no target" if r.passed is None else "pass" if r.passed else "**FAIL**")
        lines.append(f"| {TITLES.get(r.name, r.name)} | {verdict} | {r.seconds:.0f} s | "
                     f"{'-' if r.estimate_s is None else f'{r.estimate_s:.0f} s'} |")
    return [*lines, ""]


def write_outputs(out: Path, settings: Settings, meta: dict[str, Any], results: list[BenchResult]) -> list[str]:
    """``tables.md`` and ``results.json`` for the benches run so far; returns the missed targets."""
    missed = missed_checks(results)
    parts = _header(settings, meta, results) + [format_markdown(r) for r in results]
    parts += ["## Missed targets", ""] + ([f"- {m}" for m in missed] or ["None."]) + [""]
    out.mkdir(parents=True, exist_ok=True)
    (out / "tables.md").write_text("\n".join(parts), encoding="utf-8")
    data = {**meta, "benches": {r.name: r.as_dict() for r in results}, "missed": missed}
    (out / "results.json").write_text(json.dumps(data, indent=1, default=str) + "\n", encoding="utf-8")
    return missed


def run_benches(settings: Settings) -> int:
    """Every chosen bench in turn; the exit code (0 all met, 3 a target missed, 1 a bench failed)."""
    meta = {"preset": settings.preset_name, "camera": settings.camera_name, "quick": settings.quick,
            "only": list(settings.only), "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "commit": _commit(),
            "data": str(settings.data), "jobs": settings.jobs, "set": settings.overrides}
    estimates = {name: estimate(name, settings) for name in settings.only}
    for name, seconds in estimates.items():
        log.info("bench %-12s expected to take about %s", name, _duration(seconds))
    log.info("all %d benches: about %s; outputs in %s", len(estimates), _duration(sum(estimates.values())),
             settings.out)
    results: list[BenchResult] = []
    failed = False
    for i, name in enumerate(settings.only, 1):
        log.info("=== [%d/%d] %s (about %s)", i, len(settings.only), TITLES[name], _duration(estimates[name]))
        start = time.monotonic()

        def checkpoint(partial: BenchResult, start: float = start, name: str = name) -> None:
            partial.seconds, partial.estimate_s = time.monotonic() - start, estimates[name]
            write_outputs(settings.out, settings, meta, [*results, partial])

        try:
            result = _runner(name, checkpoint)(settings)
        except KeyboardInterrupt:
            log.warning("interrupted during %s; the tables hold the benches finished before it", name)
            write_outputs(settings.out, settings, meta, results)
            return EXIT_INTERRUPTED
        except Exception as error:  # noqa: BLE001 - one broken bench must not lose the others' tables
            log.exception("bench %s failed", name)
            result = BenchResult(name, TITLES[name], skipped=f"the bench failed: {type(error).__name__}: {error}",
                                 details={"error": repr(error)})
            failed = True
        result.seconds = time.monotonic() - start
        result.estimate_s = estimates[name]
        results.append(result)
        if result.skipped:
            log.warning("bench %s skipped: %s", name, result.skipped)
        else:
            log.info("bench %s: %s in %.0f s (estimated %.0f s)", name,
                     {True: "every target met", False: "a target MISSED", None: "no target"}[result.passed],
                     result.seconds, result.estimate_s)
        write_outputs(settings.out, settings, meta, results)
    missed = write_outputs(settings.out, settings, meta, results)
    for line in missed:
        log.error("missed: %s", line)
    log.info("wrote %s and %s", settings.out / "tables.md", settings.out / "results.json")
    if failed:
        return EXIT_ERROR
    return EXIT_MISSED if missed else 0


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"
