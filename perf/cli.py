"""``lanepilot perf`` (and ``python -m lanepilot.perf``): run the suite, report, judge, write results.

Exit status: 0 when nothing regressed against the baseline (and, with ``--strict``, every target
passed); 1 on a regression, a failed run or, with ``--strict``, a failed target; 2 on a usage error.
Importing this module is cheap: the suite and its dependencies load when the command runs.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path
from typing import Any

log = logging.getLogger("perf")

DEFAULT_OUT = Path("lanepilot-perf")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from lanepilot.perf.configs import CONFIGURATIONS, PINNINGS

    parser.add_argument("--configs", default=",".join(CONFIGURATIONS), metavar="LIST",
                        help=f"comma-separated, from {', '.join(CONFIGURATIONS)} (in-process is always run: it is "
                        "the reference); two-board needs root")
    parser.add_argument("--cpus", action="append", metavar="LIST",
                        help=f"a taskset -c core list, repeatable (default: {' and '.join(PINNINGS)})")
    parser.add_argument("--quick", action="store_true", help="short runs: checks that everything runs, no figures")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="folder for results.json, table.md, perf.png")
    parser.add_argument("--baseline", type=Path, help="baseline file (default: the committed perf/baseline.json)")
    parser.add_argument("--update-baseline", action="store_true", help="rewrite the baseline from this run")
    parser.add_argument("--strict", action="store_true", help="also exit 1 when a target fails")
    parser.add_argument("--no-plot", dest="plot", action="store_false", help="skip the matplotlib figure")
    parser.set_defaults(func=cmd_perf)


def register(subparsers: Any) -> None:
    """Add ``perf`` to the ``lanepilot`` command's subparsers."""
    parser = subparsers.add_parser(
        "perf", help="perf suite: throughput, latency, CPU and memory against the in-process pipeline",
        description="Run the pipeline in-process, as stage processes (router and peer topologies) and on two "
        "emulated boards, pinned to two cores and to one; report, compare with the baseline, check budgets.")
    add_arguments(parser)


def _configurations(text: str) -> list[Any]:
    from lanepilot.base.config import ConfigError
    from lanepilot.perf.configs import CONFIGURATIONS

    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in CONFIGURATIONS]
    if unknown:
        raise ConfigError(f"--configs: unknown {', '.join(unknown)}; known: {', '.join(CONFIGURATIONS)}")
    return [CONFIGURATIONS[n] for n in names]


def _emit(lines: list[str]) -> None:
    for line in lines:
        log.info("%s", line)


def cmd_perf(args: argparse.Namespace) -> int:
    from lanepilot.base.config import ConfigError
    from lanepilot.perf import report, verdicts
    from lanepilot.perf.budgets import load_budgets
    from lanepilot.perf.configs import FULL, PINNINGS, QUICK
    from lanepilot.perf.suite import run_suite

    budgets = load_budgets()
    configs = _configurations(args.configs)
    if args.quick and args.update_baseline:
        raise ConfigError("--update-baseline needs a full run, not --quick")
    pinnings = args.cpus or list(PINNINGS)
    result = run_suite(configs, pinnings, QUICK if args.quick else FULL)

    lines: list[str] = []
    for pinning in pinnings:
        for table in (report.summary_table, report.hop_table, report.process_table, report.floor_lines,
                      report.breakdown_table):
            if rows := table(result, pinning):
                lines += ["", *rows]
    targets = verdicts.judge_targets(result.derived, budgets)
    if targets:
        lines += ["", f"targets (taskset -c {budgets.pinning}, from {Path(budgets.source).name}):",
                  *report.target_table(targets)]
    baseline_path = args.baseline or verdicts.BASELINE_FILE
    baseline = None if args.quick else verdicts.load_baseline(baseline_path)
    compared: list[verdicts.BaselineVerdict] = []
    if args.quick:
        lines += ["", "quick run: its figures are not compared with the baseline"]
    elif baseline is None:
        lines += ["", f"no baseline at {baseline_path}; --update-baseline writes one"]
    else:
        compared = verdicts.compare_baseline(result.derived, baseline, budgets)
        regressed = [v for v in compared if v.regressed]
        lines += ["", f"baseline {baseline_path.name} ({baseline.get('recorded', '?')}): {len(compared)} metrics "
                  f"compared, {len(regressed)} regressed", *report.baseline_table(compared)]
        missing = verdicts.not_compared(result.derived, baseline)
        if missing:
            lines.append(f"not measured in this run, not compared: {', '.join(missing)}")
    _emit(lines)

    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text("\n".join(lines).lstrip() + "\n")
    data = {**result.to_json(), "targets": verdicts.to_json(targets), "baseline": verdicts.to_json(compared)}
    (args.out / "results.json").write_text(json.dumps(data, indent=2) + "\n")
    written = [args.out / "results.json", args.out / "table.md"]
    if args.plot and result.runs:
        from lanepilot.perf.plot import draw

        written.append(draw(result, args.out / "perf.png"))
    log.info("wrote %s", ", ".join(str(p) for p in written))
    if args.update_baseline:
        if result.failures:
            log.error("not updating the baseline: %d runs failed", len(result.failures))
            return 1
        verdicts.write_baseline(result.derived, budgets, result.machine, baseline_path)
        log.info("baseline written to %s", baseline_path)
        return 0
    return _exit_code(result.failures, compared, targets, args.strict)


def _exit_code(failures: list[str], compared: list[Any], targets: list[Any], strict: bool) -> int:
    if failures:
        log.error("%d runs failed", len(failures))
        return 1
    if any(v.regressed for v in compared):
        log.error("regression against the baseline")
        return 1
    if strict and not all(v.passed for v in targets):
        log.error("targets failed (--strict)")
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m lanepilot.perf``: the same command without the ``lanepilot`` front end."""
    from lanepilot.base.config import ConfigError
    from lanepilot.base.lifecycle import setup_logging

    parser = argparse.ArgumentParser(prog="python -m lanepilot.perf", description="lanepilot perf suite")
    parser.add_argument("--log-level", default=None)
    add_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging("perf", args.log_level)
    try:
        return cmd_perf(args)
    except ConfigError as error:
        log.error("%s", error)
        return 2
