"""Benches 3 and 4, the closed loop: the whole pipeline driving the simulated car (``run_track``).

The lockstep grid, per world: every track at 6 fps in full, again with 2 frames of extra latency, and
at 30 fps one lap of each loop. The real-time cases: each world's hardest track at 6 and 30 fps on the
wall clock, where the serial stage runs with the car's own keepalive and staleness rule (the runner
keeps the config's ``serial`` timing in real time; only lockstep shortens the keepalive). Stale
stops are read from the run's frame records (``stops``).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .settings import Settings
from .stops import SIM_STALL_PERIODS, Stops, classify_stops, sim_stalls
from .verdict import BenchResult, Check, Row, at_least, equal
from .worlds import DEFAULT_WORLD, hardest_track, world_names, world_params

__all__ = [
    "GRID_COLUMNS",
    "REALTIME_COLUMNS",
    "Case",
    "grid_cases",
    "grid_row",
    "grid_totals",
    "realtime_cases",
    "realtime_row",
    "run_case",
    "Stops",
    "classify_stops",
    "sim_stalls",
]

log = logging.getLogger(__name__)

BOTH_LANES_PCT = 90.0
GRID_COLUMNS = ("world", "track", "case", "completed", "departures", "both lanes measured",
                "both in view, ideal lap", "max offset cm", "frames", "wall s")
REALTIME_COLUMNS = ("world", "track", "case", "completed", "departures", "stale stops", "stops after a sim stall",
                    "sim stalls", "watchdog trips", "frames dropped", "both lanes measured", "max offset cm", "wall s")
STAGE_LOG_LEVEL = "WARNING"


@dataclass(frozen=True)
class Case:
    """One closed-loop run: which world and track, the clock, the frame rate, latency and laps."""

    world: str
    track: str
    """A built-in track's name or a track file."""
    fps: float
    clock: str = "lockstep"
    latency_frames: int = 0
    laps: int | None = None
    """None: the track's own laps (in full); an open track is always driven start to end."""

    @property
    def label(self) -> str:
        laps = "full" if self.laps is None else f"{self.laps} lap{'s' if self.laps != 1 else ''}"
        latency = f" +{self.latency_frames} frames" if self.latency_frames else ""
        clock = " realtime" if self.clock == "realtime" else ""
        return f"{self.fps:g} fps {laps}{latency}{clock}"

    @property
    def slug(self) -> str:
        return self.label.replace(" ", "-").replace("+", "lat")

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _closed(track: str) -> bool:
    from lanepilot.sim.trackfile import load_track

    return load_track(track).closed


def grid_cases(worlds: Sequence[str], tracks: Sequence[str], quick: bool,
               is_loop: Callable[[str], bool] = _closed) -> list[Case]:
    """The lockstep grid: 6 fps in full, 6 fps with 2 frames' latency, 30 fps one lap of each loop.

    Quick: one lap of the first track at 6 fps in every world, and with the latency in the first."""
    if quick:
        first = [Case(worlds[0], tracks[0], 6.0, laps=1), Case(worlds[0], tracks[0], 6.0, latency_frames=2, laps=1)]
        return first + [Case(w, tracks[0], 6.0, laps=1) for w in worlds[1:]]
    cases = []
    for world in worlds:
        for track in tracks:
            cases += [Case(world, track, 6.0), Case(world, track, 6.0, latency_frames=2)]
        cases += [Case(world, track, 30.0, laps=1) for track in tracks if is_loop(track)]
    return cases


def realtime_cases(worlds: Sequence[str], tracks: Sequence[str], quick: bool) -> list[Case]:
    """Each world's hardest track at 6 and 30 fps on the wall clock.

    Quick: one lap of the first track at 6 fps in the first world (a real-time run lasts as long as it drives)."""
    if quick:
        return [Case(worlds[0], tracks[0], 6.0, clock="realtime", laps=1)]
    return [Case(world, hardest_track(world, tracks), fps, clock="realtime") for world in worlds
            for fps in (6.0, 30.0)]


def both_lanes_pct(summary: dict[str, Any]) -> float | None:
    frames = summary.get("frames") or 0
    return 100.0 * summary["both_lanes_measured_frames"] / frames if frames else None


def _completed(summary: dict[str, Any]) -> Check:
    return Check("completed", 1.0 if summary.get("completed") else 0.0, "==", 1.0, shown="completed")


def grid_row(case: Case, summary: dict[str, Any]) -> Row:
    """A lockstep run's row: completed, 0 departures, both lanes measured in >= 90% of frames."""
    both = both_lanes_pct(summary)
    return Row(
        cells=(case.world, summary.get("track", case.track), case.label, _done(summary),
               str(summary.get("departures", "-")), "-" if both is None else f"{both:.0f}%",
               _pct(summary.get("both_in_view_ideal_pct")), _cm(summary), str(summary.get("frames", 0)),
               f"{summary.get('wall_s', 0):.0f}"),
        checks=(_completed(summary), equal("departures", summary.get("departures"), 0),
                at_least("both lanes", both, BOTH_LANES_PCT, "%")),
        data={"case": case.as_dict(), "summary": summary},
    )


def realtime_row(case: Case, summary: dict[str, Any]) -> Row:
    """A real-time run's row: completed, 0 departures, 0 stale stops (those after the world itself was
    late, the watchdog's and tracking's own stops are shown beside them, not judged)."""
    both = both_lanes_pct(summary)
    stale = summary.get("stale_stops_from_records")
    stops = summary.get("stops_from_records") or {}
    return Row(
        cells=(case.world, summary.get("track", case.track), case.label, _done(summary),
               str(summary.get("departures", "-")), "-" if stale is None else str(stale),
               str(stops.get("after_sim_stall", "-")), str(summary.get("sim_stalls", "-")),
               str(stops.get("watchdog", "-")), str(summary.get("lost_decisions", "-")),
               "-" if both is None else f"{both:.0f}%", _cm(summary), f"{summary.get('wall_s', 0):.0f}"),
        checks=(_completed(summary), equal("departures", summary.get("departures"), 0),
                equal("stale stops", stale, 0)),
        data={"case": case.as_dict(), "summary": summary},
    )


def grid_totals(rows: Sequence[Row]) -> list[str]:
    """A markdown table of the grid per world and case kind: runs completed, departures, the worst
    and median both-lanes rate (what a closing note quotes)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        case = Case(**row.data["case"])
        groups.setdefault((case.world, case.label), []).append(row.data["summary"])
    lines = ["| world | case | runs completed | departures | both lanes measured, worst / median |",
             "|---|---|---|---|---|"]
    for (world, kind), summaries in groups.items():
        both = sorted(b for b in (both_lanes_pct(s) for s in summaries) if b is not None)
        done = sum(1 for s in summaries if s.get("completed"))
        departures = sum(int(s.get("departures") or 0) for s in summaries)
        spread = f"{both[0]:.0f}% / {statistics.median(both):.0f}%" if both else "-"
        lines.append(f"| {world} | {kind} | {done}/{len(summaries)} | {departures} | {spread} |")
    return lines


def _done(summary: dict[str, Any]) -> str:
    return "yes" if summary.get("completed") else f"no ({summary.get('end', '?')})"


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}%"


def _cm(summary: dict[str, Any]) -> str:
    value = summary.get("max_offset_cm")
    return "-" if value is None else f"{value:.1f}"


def run_case(case: Case, preset: str | None, camera: str | None, overrides: dict[str, dict[str, Any]],
             out_dir: Path) -> dict[str, Any]:
    """Drive one case with the whole pipeline; the run's summary, with stale stops counted from its records.

    Top level and plain arguments, so a process pool can run it (``--jobs``)."""
    from lanepilot.base.config import DEFAULT_PRESET, load_config
    from lanepilot.launch.simrun import run_track
    from lanepilot.sim.options import SimOptions
    from lanepilot.sim.trackfile import load_track

    from .inview import both_in_view_pct

    os.environ.setdefault("LANEPILOT_LOG", STAGE_LOG_LEVEL)
    world = world_params(case.world)
    if camera is None and (preset or DEFAULT_PRESET) != "paper":
        camera = world.camera_model().profile or None  # as `lanepilot sim` reads its camera model's frames
    base = load_config(None, preset=preset, camera=camera, overrides=overrides)
    options = SimOptions(fps=case.fps, clock=case.clock, latency_frames=case.latency_frames, laps=case.laps,
                         world=world, video=False)
    load = os.getloadavg()[0]
    track = load_track(case.track)
    result = run_track(track, options, base, out_dir)
    summary = dict(result.summary)
    records = [dataclasses.asdict(r) for r in result.outcome.records]
    stops = classify_stops(records, 1.0 / case.fps)
    summary["stops_from_records"] = stops.as_dict()
    summary["stale_stops_from_records"] = stops.stale
    summary["sim_stalls"] = sim_stalls(records, 1.0 / case.fps)
    summary["launcher_exit"] = result.launcher_exit
    summary["load_1min"] = round(load, 2)
    summary["both_in_view_ideal_pct"] = both_in_view_pct(track, world, base)
    summary["serial_timing"] = {k: getattr(base.serial, k) for k in ("keepalive_ms", "stale_periods", "stale_min_ms",
                                                                     "stale_max_ms")}
    return summary


def run_cases(cases: Sequence[Case], settings: Settings, folder: str, estimate: Callable[[Case], float],
              on_done: Callable[[Case, dict[str, Any]], None]) -> None:
    """Run the cases one at a time (``--jobs 1``, in this process) or in a pool of processes."""
    out = settings.out / folder
    total = sum(estimate(c) for c in cases)
    log.info("%s: %d runs, about %.0f s", folder, len(cases), total)

    def target(case: Case) -> Path:
        return out / case.world / f"{Path(case.track).stem}-{case.slug}"

    if settings.jobs <= 1:
        for i, case in enumerate(cases, 1):
            log.info("%s [%d/%d] %s %s %s (about %.0f s)", folder, i, len(cases), case.world, case.track,
                     case.label, estimate(case))
            summary = _safe_run(case, settings, target(case))
            on_done(case, summary)
            if summary.get("end") == "interrupted":
                raise KeyboardInterrupt  # Ctrl-C ends the run in progress; the rest must not start
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(settings.jobs, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_worker_logging) as pool:
        futures = {pool.submit(run_case, c, settings.preset, settings.camera, settings.overrides, target(c)): c
                   for c in cases}
        for i, future in enumerate(futures, 1):
            case = futures[future]
            try:
                summary = future.result()
            except Exception as error:  # noqa: BLE001 - one failed run is a failed row, not a failed bench
                summary = _failed(case, error)
            log.info("%s [%d/%d] %s %s %s done", folder, i, len(cases), case.world, case.track, case.label)
            on_done(case, summary)


def _worker_logging() -> None:
    """A pool process logs its runs' progress like this one (it starts with no handlers)."""
    from lanepilot.base.lifecycle import setup_logging

    setup_logging("lanepilot")


def _safe_run(case: Case, settings: Settings, out_dir: Path) -> dict[str, Any]:
    try:
        return run_case(case, settings.preset, settings.camera, settings.overrides, out_dir)
    except Exception as error:  # noqa: BLE001 - one failed run is a failed row, not a failed bench
        log.exception("%s %s %s failed", case.world, case.track, case.label)
        return _failed(case, error)


def _failed(case: Case, error: BaseException) -> dict[str, Any]:
    return {"track": Path(case.track).stem, "completed": False, "end": f"error: {type(error).__name__}: {error}",
            "frames": 0}


def _log_row(what: str, case: Case, s: dict[str, Any]) -> None:
    both = both_lanes_pct(s)
    log.info("%s: %s %s %s: %s, departures %s, both lanes %s, stale stops %s, %s frames in %s s", what, case.world,
             s.get("track"), case.label, "completed" if s.get("completed") else f"NOT completed ({s.get('end')})",
             s.get("departures", "-"), "-" if both is None else f"{both:.0f}%", s.get("stale_stops_from_records", "-"),
             s.get("frames", 0), s.get("wall_s", "-"))


def bench_tracks(settings: Settings) -> list[str]:
    if settings.tracks:
        return list(settings.tracks)
    from lanepilot.sim.trackfile import builtin_tracks

    return [t.name for t in builtin_tracks()]


def run_grid(settings: Settings, estimate: Callable[[Case], float],
             checkpoint: Callable[[BenchResult], None] | None = None) -> BenchResult:
    worlds = world_names(settings.worlds)
    result = BenchResult("closed-loop", "Closed loop, lockstep grid (every world)", GRID_COLUMNS, label_cells=3)
    cases = grid_cases(worlds, bench_tracks(settings), settings.quick)

    def done(case: Case, summary: dict[str, Any]) -> None:
        _log_row("closed-loop", case, summary)
        result.add(grid_row(case, summary))
        if checkpoint is not None:
            checkpoint(result)

    run_cases(cases, settings, "closed-loop", estimate, done)
    result.notes += ["Totals:", "", *grid_totals(result.rows), ""]
    result.notes.append(_world_note(worlds) + " Lockstep: deterministic, as fast as the pipeline goes; "
                        "'+2 frames': commands reach the firmware two frames late. Both lanes measured: frames "
                        "whose tracking had both sides `measured` (summary.json `both_lanes_measured_frames`). "
                        "Both in view, ideal lap: the share of a lap driven on the centre line in which both "
                        "tapes' centres lie in the frame on some row of the ROI, from the world's geometry: the "
                        "most the camera can measure (shown, not judged).")
    if settings.quick:
        result.notes.append("Quick: one lap of the first track at 6 fps in every world, and with the latency in the "
                            "first world.")
    return result


def run_realtime(settings: Settings, estimate: Callable[[Case], float],
             checkpoint: Callable[[BenchResult], None] | None = None) -> BenchResult:
    worlds = world_names(settings.worlds)
    result = BenchResult("realtime", "Closed loop, real-time cases (each world's hardest track)", REALTIME_COLUMNS,
                         label_cells=3)
    cases = realtime_cases(worlds, bench_tracks(settings), settings.quick)

    def done(case: Case, summary: dict[str, Any]) -> None:
        _log_row("realtime", case, summary)
        result.add(realtime_row(case, summary))
        if checkpoint is not None:
            checkpoint(result)

    run_cases(cases, settings, "realtime", estimate, done)
    timing = next((r.data["summary"].get("serial_timing") for r in result.rows if "serial_timing" in
                   r.data["summary"]), None)
    result.notes.append(
        _world_note(worlds) + " Wall clock: the serial stage keeps the car's own timing"
        + (f" (keepalive {timing['keepalive_ms']} ms, stale after {timing['stale_periods']:g} input periods, "
           f"{timing['stale_min_ms']:g}-{timing['stale_max_ms']:g} ms)" if timing else "")
        + ". Stale stops: motors-off stretches in the frame records that no tracking stop or watchdog trip "
          "explains, while the simulated camera delivered; those right after the world was itself late with a "
          f"frame (over {SIM_STALL_PERIODS:g} periods between frames: a sim stall, a loaded machine) are shown "
          "apart and not judged. Frames dropped: frames whose decision never came. Machine load (1 min) at the "
          "start of each run: " + ", ".join(f"{r.data['summary'].get('load_1min', '-')}" for r in result.rows) + ".")
    if settings.quick:
        result.notes.append("Quick: one lap of the first track at 6 fps, in the first world only.")
    return result


def _world_note(worlds: Sequence[str]) -> str:
    if worlds == [DEFAULT_WORLD]:
        return f"One world (`{DEFAULT_WORLD}`, the simulator's own floor): no world files yet."
    return f"Worlds: {', '.join(worlds)}."
