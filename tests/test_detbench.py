"""``lanepilot bench-detector``: the verdict rules on passing and failing figures, and quick runs end to end.

The table and verdict logic is pure and tested alone; the quick runs drive the real command (eval's
code on the shared frames, the tracker over the DeepPiCar sequence, and one short closed loop).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from lanepilot.tools.detbench.closedloop import (
    Case,
    Stops,
    classify_stops,
    grid_cases,
    grid_row,
    grid_totals,
    realtime_cases,
    realtime_row,
    sim_stalls,
)
from lanepilot.tools.detbench.real import check_for
from lanepilot.tools.detbench.simsets import sim_row
from lanepilot.tools.detbench.verdict import (
    FAIL,
    NO_TARGET,
    PASS,
    BenchResult,
    Check,
    Row,
    at_least,
    at_most,
    equal,
    format_markdown,
    missed_checks,
    rate_text,
)
from lanepilot.tools.detbench.worlds import world_names
from lanepilot.tools.evaluation.scoring import FrameScore, summarize

REPO = Path(__file__).resolve().parents[1]
CI_TRACK = REPO / "tests" / "sim" / "tracks" / "ci-short.toml"


# ---- checks and tables -------------------------------------------------------------------------------


def test_a_check_passes_on_its_side_of_the_limit_and_fails_unmeasured() -> None:
    assert at_least("both lanes", 95.0, 95.0, "%").passed
    assert not at_least("both lanes", 94.9, 95.0, "%").passed
    assert at_most("err p90", 2.0, 2.0, "%").passed
    assert not at_most("err p90", 2.01, 2.0, "%").passed
    assert equal("departures", 0, 0).passed and not equal("departures", 1, 0).passed
    unmeasured = at_least("both lanes", None, 90.0, "%")
    assert not unmeasured.passed and "not measured" in unmeasured.describe()
    with pytest.raises(ValueError):
        Check("x", 1.0, "<", 2.0)


def test_a_row_is_marked_by_all_its_checks_and_a_row_without_one_has_no_target() -> None:
    good = Row(("a",), (at_least("x", 3, 2), equal("y", 0, 0)))
    bad = Row(("b",), (at_least("x", 3, 2), equal("y", 1, 0)))
    info = Row(("c",))
    assert (good.mark, bad.mark, info.mark) == (PASS, FAIL, NO_TARGET)
    assert good.target == "x >= 2; y == 0" and info.target == NO_TARGET


def _bench(rows: list[Row]) -> BenchResult:
    return BenchResult("demo", "Demo bench", ("name",), rows, label_cells=1)


def test_a_bench_fails_when_one_row_misses_and_the_misses_name_row_target_and_figure() -> None:
    passing = _bench([Row(("one",), (at_least("rate", 97.0, 95.0, "%"),)), Row(("info",))])
    failing = _bench([Row(("one",), (at_least("rate", 97.0, 95.0, "%"),)),
                      Row(("two",), (at_least("rate", 80.0, 95.0, "%"), at_most("err", 1.0, 2.0, "%")))])
    assert passing.passed is True and missed_checks([passing]) == []
    assert failing.passed is False
    assert missed_checks([passing, failing]) == ["demo: two: rate >= 95%: 80%"]
    assert _bench([Row(("info",))]).passed is None, "no target: neither passed nor failed"


def test_the_markdown_table_has_a_target_and_pass_column_and_a_skipped_bench_says_why() -> None:
    failing = _bench([Row(("one|two",), (equal("departures", 2, 0),))])
    text = format_markdown(failing)
    assert "| name | target | pass |" in text
    assert "| one\\|two | departures == 0 | **FAIL** |" in text, "a | in a cell is escaped"
    skipped = BenchResult("sim-labels", "Sim", ("name",), skipped="the generator is missing")
    assert skipped.passed is None and missed_checks([skipped]) == []
    assert "Skipped: the generator is missing" in format_markdown(skipped)
    with pytest.raises(ValueError):
        _bench([Row(("too", "many"))])


def test_rate_text_gives_the_rate_its_interval_and_counts() -> None:
    assert rate_text(30, 31, 0.84, 0.99) == "97% [84-99] 30/31"
    assert rate_text(0, 0, None, None) == "-"


# ---- the benches' rows -------------------------------------------------------------------------------


def _summary(found: list[bool], both: list[bool | None], errors: list[float]) -> Any:
    scores = [FrameScore(f, f, b, f, e) for f, b, e in zip(found, both, errors, strict=True)]
    return summarize("src", scores)


def test_real_targets_judge_both_lanes_on_roads_and_every_tape_on_tape() -> None:
    roads = _summary([True] * 9 + [False], [True] * 9 + [False], [0.5] * 10)
    (check,) = check_for("tusimple", roads)
    assert check.name == "both lanes" and check.value == 90.0 and not check.passed, "9/10 < 95%"
    (check,) = check_for("culane", roads)
    assert check.passed, "9/10 >= 70%"
    tape = _summary([True] * 20, [None] * 20, [0.5] * 20)
    (check,) = check_for("tape", tape)
    assert check.name == "every lane" and check.passed
    assert check_for("held-out-dashcam", roads) == (), "held-out frames are shown, not judged"


def test_sim_rows_need_both_the_rate_and_the_lateral_error() -> None:
    accurate = _summary([True] * 20, [True] * 20, [0.5] * 20)
    loose = _summary([True] * 20, [True] * 20, [3.0] * 20)
    missing = _summary([True] * 18 + [False] * 2, [True] * 20, [0.5] * 20)
    assert sim_row("sim-wood", "report", "smallcar", accurate).mark == PASS
    assert sim_row("sim-wood", "report", "smallcar", loose).mark == FAIL, "p90 3% > 2%"
    assert sim_row("sim-wood", "tune", "smallcar", missing).mark == FAIL, "90% < 95%"


def _run(**changes: Any) -> dict[str, Any]:
    summary = {"track": "oval", "completed": True, "end": "finished", "departures": 0, "frames": 100,
               "both_lanes_measured_frames": 95, "max_offset_cm": 4.0, "wall_s": 12.0, "lost_decisions": 0,
               "stale_stops_from_records": 0}
    return {**summary, **changes}


def test_grid_rows_need_completion_no_departure_and_both_lanes_in_90_percent() -> None:
    case = Case("default", "oval", 6.0)
    assert grid_row(case, _run()).mark == PASS
    assert grid_row(case, _run(departures=1)).mark == FAIL
    assert grid_row(case, _run(both_lanes_measured_frames=89)).mark == FAIL
    assert grid_row(case, _run(completed=False, end="stopped")).mark == FAIL
    assert grid_row(case, {"track": "oval", "completed": False, "end": "error: boom", "frames": 0}).mark == FAIL


def test_realtime_rows_need_no_stale_stop() -> None:
    case = Case("default", "grand-tour", 30.0, clock="realtime")
    assert realtime_row(case, _run(both_lanes_measured_frames=10)).mark == PASS, "both lanes is not judged here"
    assert realtime_row(case, _run(stale_stops_from_records=1)).mark == FAIL
    after_stall = _run(stops_from_records={"after_sim_stall": 2, "watchdog": 1}, sim_stalls=3)
    assert realtime_row(case, after_stall).mark == PASS, "a late world's stops are shown, not judged"


def _record(t: float, on: bool, value: int | None = 60, stop: bool = False, trips: int = 0) -> dict[str, Any]:
    return {"t_s": t, "motors_on": on, "value": value, "stop": stop, "watchdog_trips": trips}


def _records(*spans: tuple[int, dict[str, Any]], period: float = 0.1) -> list[dict[str, Any]]:
    """Frames one period apart, from (count, fields) spans."""
    fields = [f for count, f in spans for _ in range(count)]
    return [_record(period * (i + 1), **f) for i, f in enumerate(fields)]


def test_stops_are_told_apart_by_tracking_the_watchdog_a_late_world_and_staleness() -> None:
    drive, off = {"on": True}, {"on": False}
    assert classify_stops(_records((3, {"on": False, "value": None}), (10, drive)), 0.1) == Stops()
    stale = _records((10, drive), (2, off), (10, drive))
    assert classify_stops(stale, 0.1) == Stops(stale=1)
    tracking = _records((10, drive), (1, {"on": True, "value": 0, "stop": True}), (3, {"on": False, "value": 0}),
                        (10, drive))
    assert classify_stops(tracking, 0.1) == Stops(tracking=1)
    watchdog = _records((10, drive), (2, {"on": False, "trips": 1}), (10, {"on": True, "trips": 1}))
    assert classify_stops(watchdog, 0.1) == Stops(watchdog=1)
    late = _records((10, drive), (2, off), (10, drive))
    for r in late[10:]:
        r["t_s"] += 0.5  # the world rendered frame 11 half a second late
    assert classify_stops(late, 0.1) == Stops(after_sim_stall=1) and sim_stalls(late, 0.1) == 1
    assert classify_stops(stale + stale[10:], 0.1).stale == 2


def test_the_grid_has_6_fps_full_with_and_without_latency_and_30_fps_laps_of_loops_only() -> None:
    loops = {"oval": True, "hairpins": False}
    cases = grid_cases(["a", "b"], ["oval", "hairpins"], quick=False, is_loop=loops.__getitem__)
    assert len(cases) == 2 * (2 * 2 + 1)
    assert Case("a", "hairpins", 6.0, latency_frames=2) in cases
    assert Case("b", "oval", 30.0, laps=1) in cases and Case("b", "hairpins", 30.0, laps=1) not in cases
    assert all(c.clock == "lockstep" for c in cases)
    quick = grid_cases(["a", "b"], ["oval", "hairpins"], quick=True, is_loop=loops.__getitem__)
    assert quick == [Case("a", "oval", 6.0, laps=1), Case("a", "oval", 6.0, latency_frames=2, laps=1),
                     Case("b", "oval", 6.0, laps=1)]


def test_realtime_cases_take_the_grand_tour_at_6_and_30_fps() -> None:
    cases = realtime_cases(["default"], ["oval", "grand-tour"], quick=False)
    assert [(c.track, c.fps, c.clock) for c in cases] == [("grand-tour", 6.0, "realtime"),
                                                          ("grand-tour", 30.0, "realtime")]
    assert realtime_cases(["a", "b"], ["ci-short", "grand-tour"], quick=True) == [
        Case("a", "ci-short", 6.0, clock="realtime", laps=1)]


# ---- the command -------------------------------------------------------------------------------------


def bench(tmp: Path, *args: str, timeout: float = 600) -> tuple[int, dict[str, Any], str, str]:
    out = tmp / "bench"
    cmd = [sys.executable, "-m", "lanepilot.cli", "bench-detector", "--out", str(out), *args]
    env = {**os.environ, "XDG_RUNTIME_DIR": str(tmp)}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, check=False, cwd=REPO)
    results = out / "results.json"
    assert results.exists(), proc.stderr[-4000:]
    return proc.returncode, json.loads(results.read_text()), (out / "tables.md").read_text(), proc.stderr


def test_an_unknown_bench_is_refused(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "lanepilot.cli", "bench-detector", "--only", "real,nope", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=120, check=False, cwd=REPO)
    assert proc.returncode == 2 and "nope" in proc.stderr


def test_the_paper_pipeline_against_itself_costs_1x_and_the_run_passes(tmp_path: Path) -> None:
    code, results, tables, err = bench(tmp_path, "--quick", "--only", "cost", "--preset", "paper")
    assert code == 0, err[-3000:]
    row = results["benches"]["cost"]["rows"][1]
    assert row["mark"] == PASS and row["checks"][0]["value"] < 3.0
    assert "## Cost at 320x240" in tables and results["missed"] == []


def test_quick_real_and_sequence_benches_write_tables_and_the_exit_code_follows_the_misses(
        tmp_path: Path, lane_data: Path) -> None:
    code, results, tables, err = bench(tmp_path, "--quick", "--only", "real,sequence", "--data", str(lane_data),
                                       "--preset", "paper")
    assert code in (0, 3), err[-3000:]
    assert (code == 3) == bool(results["missed"]), "exit 3 exactly when a target is missed"
    for line in results["missed"]:
        assert f"- {line}" in tables and line in err, "each miss is in tables.md and logged"
    real = results["benches"]["real"]
    sources = {row["cells"][0] for row in real["rows"]}
    assert {"tusimple", "culane", "tape"} <= sources
    assert {row["cells"][1] for row in real["rows"]} >= {"all", "tune", "report"}
    for row in real["rows"]:
        if row["cells"][0] == "tape":
            assert row["target"] == ("every lane >= 95%" if row["cells"][1] == "all" else "-"), row
    sequence = results["benches"]["sequence"]["rows"]
    assert [r["cells"][0].split()[0] for r in sequence] == ["tracked", "detected"]
    assert int(sequence[0]["cells"][1]) > int(sequence[0]["cells"][2]) > 0, "every frame run, a quarter scored"
    assert "| target | pass |" in tables


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_quick_closed_loop_on_the_ci_track_drives_without_departure(tmp_path: Path) -> None:
    world = world_names()[0]
    code, results, tables, err = bench(tmp_path, "--quick", "--only", "closed-loop", "--tracks", str(CI_TRACK),
                                       "--worlds", world)
    assert code in (0, 3), err[-3000:]
    rows = results["benches"]["closed-loop"]["rows"]
    assert [(r["case"]["world"], r["case"]["latency_frames"]) for r in rows] == [(world, 0), (world, 2)]
    for row in rows:
        summary = row["summary"]
        assert summary["completed"] and summary["departures"] == 0, summary
        checks = {c["name"]: c for c in row["checks"]}
        assert checks["departures"]["passed"] and checks["completed"]["passed"]
        both = 100 * summary["both_lanes_measured_frames"] / summary["frames"]
        assert checks["both lanes"]["value"] == pytest.approx(both)
        assert checks["both lanes"]["passed"] == (both >= 90.0)
    assert "## Closed loop, lockstep grid" in tables


def test_grid_totals_count_completed_runs_and_departures_and_give_the_worst_both_lanes_rate() -> None:
    rows = [grid_row(Case("w", "oval", 6.0), _run()),
            grid_row(Case("w", "radii", 6.0), _run(departures=2, both_lanes_measured_frames=50)),
            grid_row(Case("w", "oval", 30.0, laps=1), _run(completed=False, end="stopped"))]
    assert grid_totals(rows)[2:] == ["| w | 6 fps full | 2/2 | 2 | 50% / 72% |",
                                     "| w | 30 fps 1 lap | 0/1 | 0 | 95% / 95% |"]
