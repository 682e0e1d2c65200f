"""One soak: the real ``lanepilot run`` for N minutes on the soak's Arduino, sampled, with or without chaos.

The car runs as a user runs it: the default detector and camera, every stage its own process over
Zenoh, the serial stage on a real tty (the soak's pty, with the firmware's own core behind it), which
starts disarmed until the soak sends ``arm``. At the end the launcher is stopped like any service, and
the soak checks that nothing of it is left. The invariants and budgets are judged on what was recorded;
``report`` writes them down.
"""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from lanepilot.base.lifecycle import StopFlag
from lanepilot.perf.soak.agent import RemoteProbe
from lanepilot.perf.soak.arduino import VirtualArduino, WireLog
from lanepilot.perf.soak.chaos import Chaos, ChaosError, FaultRecord
from lanepilot.perf.soak.faults import Schedule
from lanepilot.perf.soak.leftovers import leaked_segments, orphans, zenoh_segments
from lanepilot.perf.soak.pipeline import Pipeline, start_single, start_two_boards
from lanepilot.perf.soak.probe import counts_by_stage
from lanepilot.perf.soak.resources import ResourceLog, ResourceSampler
from lanepilot.sim.firmware import host_library

log = logging.getLogger("soak")

FIRST_COMMAND_TIMEOUT_S = 30.0
PROGRESS_S = 30.0
STOP_TIMEOUT_S = 30.0
SETTLE_S = 2.0


class SoakError(RuntimeError):
    """The soak could not run; the message is one line."""


@dataclass(frozen=True)
class SoakOptions:
    minutes: float
    chaos: bool
    seed: int
    fps: float
    sample_s: float
    extra: tuple[str, ...] = ()
    boards: int = 1
    """More ``lanepilot run`` flags (a preset, a topology)."""


@dataclass
class SoakRun:
    options: SoakOptions
    started_s: float
    armed_s: float
    ended_s: float
    exit_code: int | None
    wire: WireLog
    resources: ResourceLog
    faults: list[FaultRecord]
    trace: Path
    orphans: list[str]
    leaked: list[str]
    malformed_dropped: dict[str, int]
    garbage_sent: int
    log_tail: str
    interrupted: bool = False
    """Stopped early by SIGINT or SIGTERM: the report covers what ran, and the soak fails."""
    notes: list[str] = field(default_factory=list)


def soak(options: SoakOptions, out: Path) -> SoakRun:
    out.mkdir(parents=True, exist_ok=True)
    run_dir = Path(tempfile.mkdtemp(prefix="lanepilot-soak-"))
    lib = host_library()
    arduino = VirtualArduino(run_dir / "ttyACM-soak", lib)
    trace = out / "trace.jsonl"
    segments_before = zenoh_segments()
    stop = StopFlag()
    start = start_two_boards if options.boards == 2 else start_single
    log.info("soak: %d board(s), %g min at %g fps%s, seed %d", options.boards, options.minutes, options.fps,
             " with chaos" if options.chaos else "", options.seed)
    try:
        pipeline = start(run_dir, arduino.path, trace, options.fps, options.extra)
    except BaseException:
        arduino.close()
        raise
    sampler = ResourceSampler(pipeline.launchers, options.sample_s, footprint=os.geteuid() == 0)
    records: list[FaultRecord] = []
    armed_s = started = 0.0
    try:
        with _probe(pipeline) as probe:
            chaos = Chaos(pipeline.launchers, probe, arduino, sampler, options.seed, stop.event, pipeline.link_host)
            try:
                armed_s = probe.control("arm")
                if chaos.wait_resumed(armed_s, FIRST_COMMAND_TIMEOUT_S) is None:
                    raise SoakError(f"no command reached the board after arm:\n{pipeline.log_tail()}")
                started = time.monotonic()
                log.info("driving %.2f s after arm", started - armed_s)
                _drive(options, pipeline, chaos, sampler, started, stop)
                records = chaos.records
            finally:
                garbage_sent = probe.garbage_sent
                malformed = counts_by_stage(probe.decode_errors)
        ended = time.monotonic()
        code = pipeline.stop(STOP_TIMEOUT_S)
    except BaseException:
        pipeline.kill()
        pipeline.close()
        raise
    finally:
        resources = sampler.stop()
        time.sleep(0.5)
        arduino.close()
    time.sleep(SETTLE_S)
    left = orphans(resources.pids_seen)
    leaked = leaked_segments(segments_before, resources.segments_mapped)
    pipeline.close()
    return SoakRun(options, started, armed_s, ended, code, arduino.log, resources, records, trace, left,
                   leaked, malformed, garbage_sent, pipeline.log_tail(), stop.is_set())


@contextlib.contextmanager
def _probe(pipeline: Pipeline) -> Iterator[RemoteProbe]:
    """The soak's client on the car's bus: an agent process (inside board B on two boards).

    Never this process: Zenoh keeps the segments a process has mapped from others until it exits, so a
    probe here would still map a killed stage's segment when the launcher's janitor makes its last
    sweep, and let go of it only after, leaving it in /dev/shm as if the run had leaked it. The agent
    exits before the pipeline stops.
    """
    remote = RemoteProbe(pipeline.agent_argv())
    try:
        yield remote
    finally:
        remote.close()


def _drive(options: SoakOptions, pipeline: Pipeline, chaos: Chaos, sampler: ResourceSampler, started: float,
           stop: StopFlag) -> None:
    deadline = started + options.minutes * 60
    schedule = Schedule(options.seed, two_boards=options.boards == 2)
    next_progress = started + PROGRESS_S
    next_fault = started + schedule.gap_s() if options.chaos else float("inf")
    while (now := time.monotonic()) < deadline:
        if stop.is_set():
            log.warning("soak interrupted after %.0f s; stopping lanepilot and writing the report", now - started)
            break
        if (exited := pipeline.exited()) is not None:
            raise SoakError(exited)
        if now >= next_progress:
            next_progress = now + PROGRESS_S
            _progress(now - started, options.minutes * 60, chaos, sampler)
        if now >= next_fault and deadline - now > 15:
            fault = schedule.next_fault()
            try:
                record = chaos.apply(fault)
            except ChaosError as error:
                log.warning("fault %s not applied: %s", fault.name, error)
                next_fault = time.monotonic() + 1.0
                continue
            chaos.wait_resumed(record.recovered_s or record.ended_s)
            next_fault = time.monotonic() + schedule.gap_s()
        stop.wait(0.1)


def _progress(elapsed: float, total: float, chaos: Chaos, sampler: ResourceSampler) -> None:
    readings = sampler.log.readings
    memory = ""
    if readings:
        last = readings[-1]
        kb = last.footprint_kb if last.footprint_kb is not None else sum(p.rss_kb for p in last.processes.values())
        memory = f", {'footprint' if last.footprint_kb is not None else 'RSS'} {kb / 1024:.0f} MB"
    log.info("soak %3.0f%% (%.0f of %.0f s): %d faults%s", 100 * elapsed / total, elapsed, total,
             len(chaos.records), memory)


