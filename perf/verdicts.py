"""Judging a suite's figures: each target pass or fail, and each metric against the committed baseline.

The baseline holds the target metrics of every configuration and pinning from a reference run of the
suite; ``--update-baseline`` rewrites it from the current run. A metric regresses only when it moved
the wrong way by more than the tolerance in ``budgets.toml``; a configuration this run could not
measure (two-board without root) is reported as not compared, never as a regression.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from lanepilot.perf.budgets import Budgets

BASELINE_FILE = Path(__file__).resolve().parent / "baseline.json"


@dataclass(frozen=True)
class TargetVerdict:
    metric: str
    configuration: str
    pinning: str
    value: float
    bound: str
    passed: bool
    why: str


@dataclass(frozen=True)
class BaselineVerdict:
    metric: str
    configuration: str
    pinning: str
    value: float
    baseline: float
    tolerance: float
    regressed: bool


def judge_targets(derived: dict[str, dict[str, dict[str, Any]]], budgets: Budgets) -> list[TargetVerdict]:
    verdicts = []
    for config, metrics in derived.get(budgets.pinning, {}).items():
        for target in budgets.targets:
            value = float(metrics.get(target.metric, math.nan))
            verdicts.append(TargetVerdict(target.metric, config, budgets.pinning, value, target.bound,
                                          target.passes(value), target.why))
    return verdicts


def baseline_metrics(derived: dict[str, dict[str, dict[str, Any]]], budgets: Budgets) -> dict[str, Any]:
    """What a baseline keeps: the target metrics, by pinning and configuration."""
    names = [t.metric for t in budgets.targets]
    return {pin: {cfg: {n: metrics[n] for n in names if n in metrics} for cfg, metrics in by_cfg.items()}
            for pin, by_cfg in derived.items()}


def load_baseline(path: Path = BASELINE_FILE) -> dict[str, Any] | None:
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    return data if isinstance(data, dict) else None


def write_baseline(derived: dict[str, dict[str, dict[str, Any]]], budgets: Budgets, machine: dict[str, Any],
                   path: Path = BASELINE_FILE) -> None:
    data = {"recorded": time.strftime("%Y-%m-%d"), "machine": machine,
            "metrics": baseline_metrics(derived, budgets)}
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def compare_baseline(derived: dict[str, dict[str, dict[str, Any]]], baseline: dict[str, Any],
                     budgets: Budgets) -> list[BaselineVerdict]:
    verdicts = []
    reference = baseline.get("metrics", {})
    for target in budgets.targets:
        for pinning, by_cfg in derived.items():
            for config, metrics in by_cfg.items():
                ref = reference.get(pinning, {}).get(config, {}).get(target.metric)
                value = metrics.get(target.metric)
                if ref is None or value is None or math.isnan(ref) or math.isnan(value):
                    continue
                tolerance = budgets.tolerance(target.metric, ref)
                regressed = target.worse_by(value, ref) > tolerance
                verdicts.append(BaselineVerdict(target.metric, config, pinning, value, ref, tolerance, regressed))
    return verdicts


def not_compared(derived: dict[str, dict[str, dict[str, Any]]], baseline: dict[str, Any]) -> list[str]:
    """Baseline configurations this run has no figures for."""
    missing = []
    for pinning, by_cfg in baseline.get("metrics", {}).items():
        for config in by_cfg:
            if config not in derived.get(pinning, {}):
                missing.append(f"{config} (taskset -c {pinning})")
    return missing


def to_json(verdicts: list[TargetVerdict] | list[BaselineVerdict]) -> list[dict[str, Any]]:
    return [asdict(v) for v in verdicts]
