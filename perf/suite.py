"""The suite: every configuration at every pinning and pacing, then the comparisons and the targets.

Runs are interleaved (for one pinning and pacing, every configuration back to back) so that a change
in the machine's background load hits all of them alike rather than one configuration alone.
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lanepilot.perf import socketfloor
from lanepilot.perf.breakdown import breakdown, floor_ratios
from lanepilot.perf.compare import Runs, derive, startup
from lanepilot.perf.configs import FLOOR_SIZES, IN_PROCESS, PACED_30, PACINGS, Configuration, Lengths, RunSpec
from lanepilot.perf.floor import measure as measure_floor
from lanepilot.perf.machine import describe
from lanepilot.perf.metrics import RunMetrics, measure
from lanepilot.perf.netns import can_run
from lanepilot.perf.pair import Floor
from lanepilot.perf.pair import to_json as floor_json
from lanepilot.perf.runner import RunFailed, TwoBoardLab, free_port, run

log = logging.getLogger("perf")


@dataclass
class SuiteResult:
    runs: dict[str, dict[str, Runs]] = field(default_factory=dict)
    """pinning -> configuration -> pacing -> metrics"""
    derived: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    """pinning -> multi-process configuration -> target metrics"""
    floor: dict[str, list[Floor]] = field(default_factory=dict)
    """pinning -> bare-Zenoh figures per payload size"""
    socket_floor: dict[str, list[Floor]] = field(default_factory=dict)
    """pinning -> plain Unix-socket figures per payload size, measured beside the Zenoh floor"""
    breakdown: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    """pinning -> multi-process configuration -> its CPU per frame, part by part (``breakdown``)"""
    skipped: dict[str, str] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    machine: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "machine": self.machine,
            "runs": {pin: {cfg: {p.name: m.to_json() for p, m in runs.items()} for cfg, runs in by_cfg.items()}
                     for pin, by_cfg in self.runs.items()},
            "startup": {pin: {cfg: startup(runs) for cfg, runs in by_cfg.items() if runs}
                        for pin, by_cfg in self.runs.items()},
            "derived": self.derived,
            "floor": {pin: floor_json(floors) for pin, floors in self.floor.items()},
            "socket_floor": {pin: floor_json(floors) for pin, floors in self.socket_floor.items()},
            "floor_ratio": {pin: floor_ratios(floors, self.socket_floor.get(pin, []))
                            for pin, floors in self.floor.items()},
            "breakdown": self.breakdown,
            "skipped": self.skipped,
            "failures": self.failures,
        }


def usable(configs: list[Configuration], result: SuiteResult) -> list[Configuration]:
    """The configurations this machine can run; the others are recorded as skipped, with why."""
    kept = []
    for config in configs:
        reason = can_run() if config.two_board else None
        if reason is None:
            kept.append(config)
        else:
            result.skipped[config.name] = reason
            log.warning("skipping %s: %s", config.name, reason)
    if IN_PROCESS not in kept:
        kept.insert(0, IN_PROCESS)
    return kept


def run_suite(configs: list[Configuration], pinnings: list[str], lengths: Lengths) -> SuiteResult:
    result = SuiteResult(machine=describe())
    configs = usable(configs, result)
    total = len(configs) * len(pinnings) * len(PACINGS)
    done = 0
    with tempfile.TemporaryDirectory(prefix="lanepilot-perf-") as scratch:
        lab = TwoBoardLab.create(Path(scratch) / "certs") if any(c.two_board for c in configs) else None
        try:
            for pinning in pinnings:
                by_config: dict[str, Runs] = {c.name: {} for c in configs}
                for pacing in PACINGS:
                    for config in configs:
                        done += 1
                        spec = RunSpec(config, pinning, pacing, lengths.frames(pacing), lengths.footprint_s)
                        log.info("[%d/%d] %s: %d frames, %s, taskset -c %s", done, total, config.name, spec.frames,
                                 "unpaced" if pacing.fps is None else f"{pacing.fps:g} fps", pinning)
                        metrics = _one(spec, Path(scratch) / spec.label, lab, result)
                        if metrics is not None:
                            by_config[config.name][pacing] = metrics
                            log.info("    %s", _progress_line(metrics))
                result.runs[pinning] = by_config
                result.derived[pinning] = _derived(configs, by_config)
                result.floor[pinning], result.socket_floor[pinning] = _floors(pinning, lengths)
                result.breakdown[pinning] = _breakdown(configs, by_config, result.floor[pinning],
                                                       result.socket_floor[pinning])
        finally:
            if lab is not None:
                lab.close()
    return result


def _floors(pinning: str, lengths: Lengths) -> tuple[list[Floor], list[Floor]]:
    """The bare-Zenoh and the socket floor, one size after the other, each size's two back to back."""
    zenoh, sockets = [], []
    for size in FLOOR_SIZES:
        log.info("bus floor: bare Zenoh, %d-byte messages at 30 Hz, taskset -c %s", size, pinning)
        zenoh.append(_logged(measure_floor(pinning, f"tcp/127.0.0.1:{free_port()}", size, lengths.floor_s)))
        log.info("socket floor: Unix SOCK_SEQPACKET, %d-byte messages at 30 Hz, taskset -c %s", size, pinning)
        sockets.append(_logged(socketfloor.measure(pinning, size, lengths.floor_s)))
    return zenoh, sockets


def _logged(floor: Floor) -> Floor:
    log.info("    publish %.0f us, receive %.0f us of CPU a message, one way p50 %.2f ms", floor.publish_us,
             floor.receive_us, floor.latency_p50_ms)
    return floor


def _breakdown(configs: list[Configuration], by_config: dict[str, Runs], zenoh: list[Floor],
               sockets: list[Floor]) -> dict[str, dict[str, Any]]:
    reference = by_config.get(IN_PROCESS.name, {}).get(PACED_30)
    if reference is None or not zenoh:
        return {}
    found = {}
    for config in configs:
        paced = by_config.get(config.name, {}).get(PACED_30)
        if config.in_process or paced is None:
            continue
        found[config.name] = breakdown(paced.cpu_ms_per_frame, reference.cpu_ms_per_frame, paced.bytes_per_msg,
                                       zenoh, sockets)
    return found


def _one(spec: RunSpec, folder: Path, lab: TwoBoardLab | None, result: SuiteResult) -> RunMetrics | None:
    try:
        return measure(run(spec, folder, lab))
    except RunFailed as error:
        result.failures.append(str(error).splitlines()[0])
        log.error("%s", error)
        return None


def _derived(configs: list[Configuration], by_config: dict[str, Runs]) -> dict[str, dict[str, Any]]:
    reference = by_config.get(IN_PROCESS.name, {})
    derived = {}
    for config in configs:
        runs = by_config.get(config.name, {})
        if config.in_process or len(runs) < len(PACINGS) or len(reference) < len(PACINGS):
            continue
        derived[config.name] = derive(config, runs, reference)
    return derived


def _progress_line(m: RunMetrics) -> str:
    return (f"{m.fps_out:7.1f} frames/s out, latency p50 {m.latency.p50_ms:.2f} p99 {m.latency.p99_ms:.2f} "
            f"max {m.latency.max_ms:.2f} ms, CPU {m.cpu_ms_per_frame:.2f} ms/frame, PSS {m.pss_total_mb:.0f} MB, "
            f"drops {m.drops}/{m.frames_in}, first command {m.first_command_s:.2f} s")
