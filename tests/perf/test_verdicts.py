"""Budgets and the baseline check, on made-up figures: the committed files load, and a regression fails."""

from __future__ import annotations

from pathlib import Path

import pytest

from lanepilot.perf.budgets import BudgetError, load_budgets
from lanepilot.perf.metrics import Latency, percentile
from lanepilot.perf.verdicts import BASELINE_FILE, compare_baseline, judge_targets, load_baseline, not_compared


def _derived(throughput: float, cpu: float) -> dict[str, dict[str, dict[str, float]]]:
    return {"0,1": {"peer": {"throughput_ratio": throughput, "cpu_ratio": cpu, "drops_30fps": 0}}}


def test_committed_budgets_and_baseline_load() -> None:
    budgets = load_budgets()
    metrics = {t.metric for t in budgets.targets}
    assert {"throughput_ratio", "cpu_ratio", "pss_total_mb", "first_command_s", "drops_90fps_fraction"} <= metrics
    baseline = load_baseline(BASELINE_FILE)
    assert baseline is not None and baseline["metrics"]
    for by_config in baseline["metrics"].values():
        assert by_config
        for figures in by_config.values():
            assert set(figures) == metrics


def test_targets_pass_and_fail_by_their_bound() -> None:
    verdicts = {v.metric: v.passed for v in judge_targets(_derived(1.4, 1.6), load_budgets())}
    assert verdicts["throughput_ratio"] and not verdicts["cpu_ratio"] and verdicts["drops_30fps"]
    assert not verdicts["pss_total_mb"], "a metric the run lacks is a failure, not a pass"


def test_a_regression_beyond_the_tolerance_is_flagged_and_noise_is_not() -> None:
    budgets = load_budgets()
    baseline = {"metrics": _derived(1.0, 2.0)}
    worse = {v.metric: v.regressed for v in compare_baseline(_derived(0.6, 2.8), baseline, budgets)}
    assert worse == {"throughput_ratio": True, "cpu_ratio": True, "drops_30fps": False}
    noise = {v.metric: v.regressed for v in compare_baseline(_derived(0.9, 2.3), baseline, budgets)}
    assert set(noise) == set(worse) and not any(noise.values())
    better = {v.metric: v.regressed for v in compare_baseline(_derived(2.0, 1.0), baseline, budgets)}
    assert set(better) == set(worse) and not any(better.values())


def test_configurations_missing_from_a_run_are_listed_not_judged() -> None:
    baseline = {"metrics": {"0,1": {"peer": {"cpu_ratio": 2.0}, "two-board": {"cpu_ratio": 3.0}}}}
    assert not_compared(_derived(1.0, 2.0), baseline) == ["two-board (taskset -c 0,1)"]


def test_a_malformed_budget_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "budgets.toml"
    bad.write_text('[[target]]\nmetric = "cpu_ratio"\nmin = 1\nmax = 2\n')
    with pytest.raises(BudgetError, match="budgets.toml.*cpu_ratio"):
        load_budgets(bad)


def test_percentiles_are_ordered() -> None:
    lat = Latency.of([5.0, 1.0, 3.0, 2.0, 100.0])
    assert lat.p50_ms == 3.0 and lat.p50_ms <= lat.p99_ms <= lat.max_ms == 100.0
    assert percentile([1.0], 0.99) == 1.0
