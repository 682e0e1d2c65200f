"""The suite's tables, as Markdown (readable in a terminal, pasteable into the README)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lanepilot.perf.breakdown import DEFAULT_MESSAGES, floor_ratios, messages_cost_ms
from lanepilot.perf.compare import Runs, startup
from lanepilot.perf.configs import CONFIGURATIONS, MAX, PACED_30, PACED_90
from lanepilot.perf.metrics import RunMetrics
from lanepilot.perf.pair import Floor
from lanepilot.perf.suite import SuiteResult
from lanepilot.perf.verdicts import BaselineVerdict, TargetVerdict

Cell = Callable[[Runs, dict[str, Any], dict[str, Any]], str]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _lat(m: RunMetrics | None) -> str:
    return "-" if m is None else f"{m.latency.p50_ms:.2f} / {m.latency.p99_ms:.2f} / {m.latency.max_ms:.1f}"


def _num(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


ROWS: list[tuple[str, Cell]] = [
    ("throughput, unpaced (frames/s)", lambda r, d, s: _num(r[MAX].fps_out if MAX in r else None, ".0f")),
    ("  x in-process", lambda r, d, s: _num(d.get("throughput_ratio"), ".2f")),
    ("latency 30 fps p50 / p99 / max (ms)", lambda r, d, s: _lat(r.get(PACED_30))),
    ("latency 90 fps p50 / p99 / max (ms)", lambda r, d, s: _lat(r.get(PACED_90))),
    ("  p50 excess per hop, 30 fps (ms)", lambda r, d, s: _num(d.get("latency_p50_excess_ms_per_hop"), ".2f")),
    ("CPU per frame, 30 fps (ms)", lambda r, d, s: _num(r[PACED_30].cpu_ms_per_frame if PACED_30 in r else None,
                                                        ".2f")),
    ("  x in-process", lambda r, d, s: _num(d.get("cpu_ratio"), ".2f")),
    ("PSS total (MB)", lambda r, d, s: _num(r[PACED_30].pss_total_mb if PACED_30 in r else None, ".0f")),
    ("RSS total (MB)", lambda r, d, s: _num(r[PACED_30].rss_total_mb if PACED_30 in r else None, ".0f")),
    ("footprint, pages counted once (MB)", lambda r, d, s: _num(r[PACED_30].footprint_mb if PACED_30 in r else None,
                                                                ".0f")),
    ("first command (s)", lambda r, d, s: _num(s.get("first_command_s"), ".2f")),
    ("all stages live (s)", lambda r, d, s: _num(s.get("live_s"), ".2f")),
    ("  slowest to start (s)", lambda r, d, s: "-" if not s.get("slowest_start")
     else f"{s['slowest_start'][0]} {s['slowest_start'][1]:.2f}"),
    ("drops 30 fps / 90 fps", lambda r, d, s: "-" if PACED_30 not in r or PACED_90 not in r
     else f"{r[PACED_30].drops} / {r[PACED_90].drops} of {r[PACED_90].frames_in}"),
]


def summary_table(result: SuiteResult, pinning: str) -> list[str]:
    by_config = result.runs.get(pinning, {})
    names = [n for n, runs in by_config.items() if runs]
    derived = result.derived.get(pinning, {})
    rows = []
    for label, cell in ROWS:
        rows.append([label] + [cell(by_config[n], derived.get(n, {}), startup(by_config[n])) for n in names])
    return _table([f"taskset -c {pinning}", *(_label(n) for n in names)], rows)


def _label(name: str) -> str:
    return CONFIGURATIONS[name].label if name in CONFIGURATIONS else name


def hop_table(result: SuiteResult, pinning: str) -> list[str]:
    """Per-hop bus latency (ms, 30 fps) and bytes per message, per multi-process configuration."""
    derived = result.derived.get(pinning, {})
    by_config = result.runs.get(pinning, {})
    names = list(derived)
    if not names:
        return []
    hops = list(next(iter(derived.values()))["hop_bus_ms_30fps"])
    rows = [[f"hop {hop} (ms, 30 / 90 fps)"] + [
        f"{derived[n]['hop_bus_ms_30fps'].get(hop, float('nan')):.2f} / "
        f"{derived[n]['hop_bus_ms_90fps'].get(hop, float('nan')):.2f}" for n in names] for hop in hops]
    topics = sorted({t for n in names for t in by_config[n][PACED_30].bytes_per_msg})
    rows += [[f"{topic} (bytes/frame)"] + [str(by_config[n][PACED_30].bytes_per_msg.get(topic, "-")) for n in names]
             for topic in topics]
    return _table([f"bus, taskset -c {pinning}", *(_label(n) for n in names)], rows)


def process_table(result: SuiteResult, pinning: str) -> list[str]:
    """CPU per frame and PSS / RSS of every process, 30 fps."""
    by_config = result.runs.get(pinning, {})
    rows = []
    for name, runs in by_config.items():
        m = runs.get(PACED_30)
        if m is None:
            continue
        for process in sorted(set(m.pss_mb) | set(m.cpu_ms_per_frame_by_process)):
            cpu = m.cpu_ms_per_frame_by_process.get(process)
            rows.append([name, process, _num(cpu, ".3f"), _num(m.pss_mb.get(process), ".1f"),
                         _num(m.rss_mb.get(process), ".1f")])
    return _table([f"taskset -c {pinning}", "process", "CPU ms/frame", "PSS MB", "RSS MB"], rows)


def floor_lines(result: SuiteResult, pinning: str) -> list[str]:
    """Both floors side by side, Zenoh's as a ratio to the plain socket's, and what the design's five
    messages a frame cost at each."""
    zenoh = result.floor.get(pinning, [])
    if not zenoh:
        return []
    sockets = {f.size_bytes: f for f in result.socket_floor.get(pinning, [])}
    ratios = {r["size_bytes"]: r for r in floor_ratios(zenoh, list(sockets.values()))}
    rows = []
    for z in zenoh:
        s, r = sockets.get(z.size_bytes), ratios.get(z.size_bytes, {})

        def both(key: str, fmt: str, z: Floor = z, s: Floor | None = s) -> str:
            return f"{format(getattr(z, key), fmt)} / {'-' if s is None else format(getattr(s, key), fmt)}"

        rows.append([f"{z.size_bytes} B", both("publish_us", ".0f"), both("receive_us", ".0f"),
                     both("both_us", ".0f"), _num(r.get("both"), ".2f"), both("latency_p50_ms", ".2f"),
                     _num(r.get("latency_p50"), ".2f"), both("received", "d")])
    lines = _table([f"floors at 30 Hz, taskset -c {pinning}: Zenoh / socket", "publish CPU us/msg",
                    "receive CPU us/msg", "both sides us/msg", "x socket", "one way p50 ms", "x socket",
                    "received"], rows)
    per_frame = messages_cost_ms(zenoh, DEFAULT_MESSAGES)
    socket_frame = messages_cost_ms(list(sockets.values()), DEFAULT_MESSAGES) if sockets else None
    return [*lines, f"five messages a frame (3 of 200 B, 2 of 77 KB): {per_frame:.2f} ms of CPU at the Zenoh "
            f"floor, {_num(socket_frame, '.2f')} ms at the socket floor"]


def breakdown_table(result: SuiteResult, pinning: str) -> list[str]:
    """Each configuration's CPU per frame as in-process + N messages x floor + remainder (30 fps, ms)."""
    parts = result.breakdown.get(pinning, {})
    if not parts:
        return []
    names = list(parts)
    fields = [("CPU per frame, 30 fps", "pipeline_ms"), ("  in-process (the stages' work)", "in_process_ms"),
              ("  + messages x Zenoh floor", "zenoh_floor_ms"), ("  + remainder", "remainder_ms"),
              ("same messages at the socket floor", "socket_floor_ms")]
    rows = [["messages per frame"] + [str(parts[n]["messages"]) for n in names]]
    rows += [[label] + [_num(parts[n][key], ".2f") for n in names] for label, key in fields]
    return _table([f"CPU breakdown (ms), taskset -c {pinning}", *(_label(n) for n in names)], rows)


def target_table(verdicts: list[TargetVerdict]) -> list[str]:
    rows = [[v.configuration, v.metric, f"{v.value:.3g}", v.bound, "pass" if v.passed else "FAIL", v.why]
            for v in verdicts]
    return _table(["configuration", "target", "value", "bound", "", "why"], rows)


def baseline_table(verdicts: list[BaselineVerdict]) -> list[str]:
    rows = [[v.configuration, v.pinning, v.metric, f"{v.value:.3g}", f"{v.baseline:.3g}", f"{v.tolerance:.3g}",
             "REGRESSED" if v.regressed else "ok"] for v in verdicts if v.regressed]
    if not rows:
        return []
    return _table(["configuration", "taskset -c", "metric", "now", "baseline", "tolerance", ""], rows)
