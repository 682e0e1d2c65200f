"""``lanepilot top``: a refreshing table of every stage of a running car, from the bus.

fps is the measured rate of the stage's output topic, latency its share of each frame's time (from the
publish stamps), drops the inputs it never processed (overwritten in its keep-latest inbox, or
malformed), alive its liveliness token. CPU% and RSS are read from /proc for stages on this machine
(the pid comes with their stats); a stage on the other board shows ``-``. ``--once`` and
``--iterations`` run without a terminal (tests, scripts, ssh); ``--json`` prints one JSON line per
refresh. ``--once`` exits 1 when anything is dead, slow or not alive.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lanepilot.tools.health import HealthMonitor, pipeline_rates
from lanepilot.tools.toolbus import add_remote_flags, open_tool_session

CLEAR = "\x1b[H\x1b[2J"
_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


@dataclass
class _CpuSample:
    at: float
    ticks: int


class ProcessProbe:
    """CPU% and RSS of local stage processes, from /proc, checked to really be that lanepilot stage."""

    def __init__(self) -> None:
        self._last: dict[int, _CpuSample] = {}

    def read(self, pid: int | None, stage: str) -> tuple[float | None, float | None]:
        if not pid:
            return None, None
        proc = Path(f"/proc/{pid}")
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            rss_pages = int((proc / "statm").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            return None, None
        if "lanepilot" not in cmdline or stage not in cmdline:
            return None, None
        ticks = int(fields[11]) + int(fields[12])
        now = time.monotonic()
        last = self._last.get(pid)
        self._last[pid] = _CpuSample(now, ticks)
        cpu = None if last is None or now <= last.at else 100.0 * (ticks - last.ticks) / _TICKS / (now - last.at)
        return cpu, rss_pages * _PAGE / 2**20


def _fmt(value: Any, spec: str = ".1f") -> str:
    return "-" if value is None else format(value, spec)


def render(snap: dict[str, Any]) -> str:
    """The table as text: one row per stage, then the topics."""
    lines = [f"lanepilot top  {snap['vehicle']}  {time.strftime('%H:%M:%S')}   end to end p50 "
             f"{_fmt(snap['total_p50_ms'])} ms  p99 {_fmt(snap['total_p99_ms'])} ms",
             f"{'stage':<11}{'state':<7}{'fps':>6}{'p50 ms':>8}{'p99 ms':>8}{'drops':>7}{'CPU%':>7}{'RSS MB':>8}"
             "  output"]
    for name, s in snap["stages"].items():
        output = f"{s['output']} {s['output_status']}" if s["output"] else ""
        lines.append(f"{name:<11}{'alive' if s['alive'] else 'DEAD':<7}{_fmt(s['fps']):>6}{_fmt(s['p50_ms'], '.2f'):>8}"
                     f"{_fmt(s['p99_ms'], '.2f'):>8}{_fmt(s['drops'], 'd'):>7}{_fmt(s.get('cpu')):>7}"
                     f"{_fmt(s.get('rss_mb')):>8}  {output}")
    topics = ", ".join(f"{n} {t['status']} {t['rate_hz']:g}/{t['nominal_hz']:g} Hz" for n, t in snap["topics"].items()
                       if t["status"] != "absent")
    lines.append(f"topics: {topics}")
    return "\n".join(lines) + "\n"


def cmd_top(args: argparse.Namespace) -> int:
    from lanepilot.base.options import config_from_args

    config = config_from_args(args)
    rates = pipeline_rates(args.rate or config.capture.fps)
    probe = ProcessProbe()
    iterations = 1 if args.once else args.iterations
    interactive = sys.stdout.isatty() and not args.json and not args.once
    problems: list[str] = []
    with open_tool_session(args, config) as session:
        monitor = HealthMonitor(session, config.vehicle, rates)
        try:
            time.sleep(args.settle if args.once else 0)
            done = 0
            for name, stage in monitor.snapshot()["stages"].items():
                probe.read(stage["pid"], name)
            while not iterations or done < iterations:
                time.sleep(args.interval)
                snap = monitor.snapshot()
                for name, stage in snap["stages"].items():
                    stage["cpu"], stage["rss_mb"] = probe.read(stage["pid"], name)
                problems = monitor.problems()
                snap["problems"] = problems
                if args.json:
                    sys.stdout.write(json.dumps(snap) + "\n")
                else:
                    sys.stdout.write((CLEAR if interactive else "") + render(snap)
                                     + (f"problems: {'; '.join(problems)}\n" if problems else ""))
                sys.stdout.flush()
                done += 1
        except KeyboardInterrupt:
            return 0
        finally:
            monitor.close()
    return 1 if args.once and problems else 0


def register(sub: argparse._SubParsersAction) -> None:
    from lanepilot.base.options import add_config_flags

    top = sub.add_parser("top", help="per-stage fps, latency, drops, CPU, memory and liveliness of a running car")
    add_config_flags(top)
    add_remote_flags(top)
    top.add_argument("--interval", type=float, default=1.0, help="seconds between refreshes")
    top.add_argument("--once", action="store_true", help="one table after --settle seconds; exit 1 on problems")
    top.add_argument("--iterations", type=int, default=0, help="stop after this many refreshes (0: until Ctrl-C)")
    top.add_argument("--settle", type=float, default=2.0, help="--once: seconds of measuring before the table")
    top.add_argument("--json", action="store_true", help="one JSON object per refresh instead of the table")
    top.add_argument("--rate", type=float, help="nominal rate of the pipeline topics, Hz (default: --fps, else the "
                     "topic table's)")
    top.set_defaults(func=cmd_top)
