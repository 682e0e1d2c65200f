"""The soak's report: ``soak.json`` (everything), ``soak.md`` (the tables) and ``soak.png``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from lanepilot.perf.soak.invariants import RESUME_BOUND_S, STOP_BOUND_S
from lanepilot.perf.soak.run import SoakRun
from lanepilot.perf.soak.verdict import Verdict


def write(run: SoakRun, verdict: Verdict, out: Path, plot: bool = True) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    data = {
        "ok": verdict.ok, "summary": verdict.summary, "checks": [c.to_json() for c in verdict.checks],
        "faults": [f.to_json() for f in verdict.faults], "bins": [b.to_json() for b in verdict.bins],
        "resources": [_reading_json(r, run.started_s) for r in run.resources.readings],
        "log_tail": run.log_tail.splitlines(),
    }
    paths = [out / "soak.json", out / "soak.md"]
    paths[0].write_text(json.dumps(data, indent=1))
    paths[1].write_text("\n".join(markdown(verdict)) + "\n")
    if plot:
        from lanepilot.perf.soak.plots import plot_soak  # matplotlib only when drawing

        paths.append(plot_soak(run, verdict, out / "soak.png"))
    return paths


def write_samples(run: SoakRun, out: Path) -> Path:
    """The resource samples on their own, written before anything is judged, so a run is never lost."""
    path = out / "samples.json"
    path.write_text(json.dumps([_reading_json(r, run.started_s) for r in run.resources.readings]))
    return path


def _reading_json(reading: Any, start: float) -> dict[str, Any]:
    return {"t_s": round(reading.t_s - start, 2), "footprint_kb": reading.footprint_kb, "shm_files": reading.shm_files,
            "shm_kb": reading.shm_kb, "machine_busy_s": reading.machine_busy_s,
            "processes": {role: {"pid": p.pid, "rss_kb": p.rss_kb, "threads": p.threads, "fds": p.fds,
                                 "cpu_s": round(p.cpu_s, 3)} for role, p in reading.processes.items()}}


def markdown(verdict: Verdict) -> list[str]:
    s = verdict.summary
    boards = "two boards, " if s.get("boards") == 2 else ""
    lines = [f"# Soak: {boards}{s['minutes']:g} min at {s['fps']:g} fps{' with chaos' if s['chaos'] else ''} "
             f"(seed {s['seed']}): {'PASS' if verdict.ok else 'FAIL'}", "",
             "| check | target | measured | |", "|---|---|---|---|"]
    lines += [f"| {c.name} | {c.target} | {c.measured} | {'ok' if c.ok else 'FAIL'} |" for c in verdict.checks]
    lines += ["", f"Frames decided {s['frames_decided']}, dropped {s['frames_dropped']}; latency (p50, p99 ms) "
              f"first window {_pair(s['latency_first_window_ms'])}, last {_pair(s['latency_last_window_ms'])} "
              f"(other work on the machine {_work(s.get('other_work_pct'))}); "
              f"{s['wire_values']} commands on the wire, {s['unsafe_events']} unsafe events, "
              f"{s['board_resets']} board resets, {s['bytes_while_booting']} bytes sent while the board booted."]
    lines += ["", "## Over time", "",
              "| from (s) | frames | dropped | p50 (ms) | p99 (ms) | CPU per frame (ms) | other work (% of a core) |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {b.start_s:.0f} | {b.frames} | {b.dropped} | {_num(b.p50_ms)} | {_num(b.p99_ms)} | "
              f"{_num(b.cpu_ms_per_frame)} | {_num(b.other_cpu_pct, 0)} |" for b in verdict.bins]
    lines += ["", "Other work is the CPU every other process on the machine used: a latency that rises with it is "
              "the machine's load, not the run's."]
    if verdict.faults:
        lines += ["", f"## Faults ({s['faults']}, {s['faults_failed']} failed; "
                  f"stop bound {STOP_BOUND_S * 1000:.0f} ms, resume bound {RESUME_BOUND_S:.0f} s)", "",
                  "| # | at (s) | fault | with | lasts (s) | stop (ms) | first stop on wire (ms) | resume (ms) | |",
                  "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {f.index} | {f.at_s:.1f} | {f.name} | {f.companion or ''} | {f.duration_s:g} | "
                  f"{_ms(f.stop_ms) if f.needs_stop else '(' + _ms(f.stop_ms) + ')'} | {_ms(f.wire_stop_ms)} | "
                  f"{_ms(f.resume_ms)} | {'ok' if f.ok else '; '.join(f.failures)} |" for f in verdict.faults]
        lines += ["", "Stops in brackets are of faults that need none (the car may drive through them)."]
    return lines


def _num(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def _work(value: Any) -> str:
    """The other work in the first and last windows, in % of a core."""
    if not value or None in value:
        return "not measured"
    return f"{value[0]:.0f}% and {value[1]:.0f}% of a core"


def _pair(value: Any) -> str:
    return "-" if not value else f"{value[0]:.2f} / {value[1]:.2f}"
