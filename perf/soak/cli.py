"""``lanepilot soak``: the real pipeline for minutes, sampled, optionally with chaos; exit 1 on a broken budget.

Importing this module is cheap: the soak loads when the command runs.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

log = logging.getLogger("soak")

DEFAULT_OUT = Path("lanepilot-soak")


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "soak", help="run the real pipeline for minutes with resources sampled, optionally with faults injected",
        description="Run lanepilot (default detector, stage processes over Zenoh) on a virtual Arduino running "
        "the firmware's own core, sample memory, files, threads and latency, inject a seeded schedule of "
        "faults with --chaos, and judge the budgets and safety invariants on the bytes the board received.")
    parser.add_argument("--minutes", type=float, default=30.0, help="how long to drive (default 30)")
    parser.add_argument("--chaos", action="store_true", help="inject faults: kills, freezes, hub, port, garbage, "
                        "CPU hog, emergency stop, disarm")
    parser.add_argument("--seed", type=int, default=1, help="the fault schedule's seed (default 1)")
    parser.add_argument("--boards", type=int, choices=(1, 2), default=1,
                        help="1: every stage on one board (default); 2: two emulated boards in network namespaces "
                        "over TLS, with link faults under --chaos (root)")
    parser.add_argument("--fps", type=float, default=30.0, help="camera rate (default 30)")
    parser.add_argument("--sample-s", type=float, default=3.0, help="seconds between resource samples (default 3)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="folder for soak.json, soak.md, soak.png")
    parser.add_argument("--no-plot", dest="plot", action="store_false", help="skip the matplotlib figure")
    parser.add_argument("run_args", nargs=argparse.REMAINDER,
                        help="after --: more `lanepilot run` flags (e.g. -- --preset paper)")
    parser.set_defaults(func=cmd_soak)


def cmd_soak(args: argparse.Namespace) -> int:
    from lanepilot.base.config import ConfigError
    from lanepilot.perf.soak.report import write, write_samples
    from lanepilot.perf.soak.run import SoakOptions, soak
    from lanepilot.perf.soak.verdict import judge

    if args.minutes <= 0.5:
        raise ConfigError("--minutes must be above 0.5")
    extra = tuple(a for a in args.run_args if a != "--")
    options = SoakOptions(args.minutes, args.chaos, args.seed, args.fps, args.sample_s, extra, args.boards)
    run = soak(options, args.out)
    write_samples(run, args.out)
    verdict = judge(run)
    for path in write(run, verdict, args.out, plot=args.plot):
        log.info("wrote %s", path)
    for check in verdict.checks:
        log.log(logging.INFO if check.ok else logging.ERROR, "%s %s: %s (target %s)",
                "ok  " if check.ok else "FAIL", check.name, check.measured, check.target)
    failed = [f for f in verdict.faults if not f.ok]
    for fault in failed:
        log.error("FAIL fault %d %s at %.1f s: %s", fault.index, fault.name, fault.at_s, "; ".join(fault.failures))
    log.info("soak %s: %d checks, %d faults (%d failed)", "passed" if verdict.ok else "FAILED",
             len(verdict.checks), len(verdict.faults), len(failed))
    return 0 if verdict.ok else 1
