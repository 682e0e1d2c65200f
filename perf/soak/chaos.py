"""Applies the schedule's faults to the running pipeline, one after another, and notes their times.

Each fault is applied, lasts its duration, and is undone; its recovery time is the moment the car has
what it needs to drive again (a killed process's liveliness token back, SIGCONT sent, the port back,
the hog gone, ``arm`` sent). The executor then waits for commands to come back on the wire before
the next quiet gap, so faults never pile up unseen; a companion fault (hog or garbage) runs beside the
main one on a thread. The times go to ``FaultRecord``; the invariants are judged later, on the wire.
Every wait ends early when ``stop`` is set (the soak was interrupted), and every fault is undone.
"""

from __future__ import annotations

import logging
import os
import random
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from lanepilot.perf.hog import hogs
from lanepilot.perf.netns import Host
from lanepilot.perf.soak.agent import RemoteProbe
from lanepilot.perf.soak.arduino import VirtualArduino
from lanepilot.perf.soak.faults import (
    DISARM,
    ESTOP,
    GARBAGE,
    HOG,
    KILL,
    KILL_HUB,
    LINK_CUT,
    PAUSE,
    PORT,
    THROTTLE,
    Fault,
)
from lanepilot.perf.soak.pipeline import throttle
from lanepilot.perf.soak.probe import Probe
from lanepilot.perf.soak.resources import ResourceSampler, tree

log = logging.getLogger("soak")

RESTART_WAIT_S = 30.0
RESUME_WAIT_S = 15.0
@dataclass
class FaultRecord:
    fault: Fault
    started_s: float
    ended_s: float = 0.0
    recovered_s: float | None = None
    """When the car had what it needs to drive again; None if that never came."""
    notes: list[str] = field(default_factory=list)


class ChaosError(RuntimeError):
    """A fault could not be applied (its target was not running)."""


class Chaos:
    def __init__(self, launchers: dict[str, int], probe: Probe | RemoteProbe, arduino: VirtualArduino,
                 sampler: ResourceSampler, seed: int, stop: threading.Event | None = None,
                 link_host: Host | None = None) -> None:
        self.launchers = launchers
        self.link_host = link_host
        self.probe = probe
        self.arduino = arduino
        self.sampler = sampler
        self.rng = random.Random(seed ^ 0x5EED)
        self.records: list[FaultRecord] = []
        self._stop = stop or threading.Event()

    def apply(self, fault: Fault) -> FaultRecord:
        """Apply ``fault`` (and its companion), undo it, and return its times."""
        self.sampler.note_pids()
        record = FaultRecord(fault, time.monotonic())
        companion = None
        if fault.companion is not None:
            companion = threading.Thread(target=self._background, args=(fault.companion, record), daemon=True)
            companion.start()
        record.started_s = time.monotonic()
        try:
            self._action(fault.kind)(fault, record)
        finally:
            record.ended_s = time.monotonic()
            if companion is not None:
                companion.join(10.0)
        self.records.append(record)
        log.info("fault %d %s%s: recovered %s", fault.index, fault.name,
                 f" with {fault.companion.name}" if fault.companion else "",
                 "never" if record.recovered_s is None else f"{record.recovered_s - record.started_s:.2f} s after")
        return record

    def wait_resumed(self, after_s: float, timeout_s: float = RESUME_WAIT_S) -> float | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not self._stop.is_set():
            values, _ = self.arduino.snapshot()
            hit = next((t for t, v in reversed(values) if t > after_s and v != 0), None)
            if hit is not None:
                return hit
            time.sleep(0.05)
        return None

    def _action(self, kind: str) -> Callable[[Fault, FaultRecord], None]:
        return {KILL: self._kill, KILL_HUB: self._kill, PAUSE: self._pause, PORT: self._port,
                GARBAGE: self._garbage, HOG: self._hog, ESTOP: self._hold, DISARM: self._hold,
                LINK_CUT: self._link, THROTTLE: self._link}[kind]

    def _pid(self, target: str) -> int:
        """The pid of ``role`` or ``role@board``, found afresh (a restarted process has a new one)."""
        role, _, board = target.partition("@")
        for name, launcher in self.launchers.items():
            if board and name != board:
                continue
            if (pid := tree(launcher).get(role)) is not None:
                return pid
        raise ChaosError(f"{target} is not running")

    def _kill(self, fault: Fault, record: FaultRecord) -> None:
        pid = self._pid(fault.target)
        record.started_s = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        record.notes.append(f"pid {pid}")
        record.recovered_s = self.probe.wait_up(_alive_name(fault.target), record.started_s, RESTART_WAIT_S)

    def _pause(self, fault: Fault, record: FaultRecord) -> None:
        pid = self._pid(fault.target)
        record.started_s = time.monotonic()
        os.kill(pid, signal.SIGSTOP)
        try:
            self._stop.wait(fault.duration_s)
        finally:
            os.kill(pid, signal.SIGCONT)
        record.recovered_s = time.monotonic()

    def _port(self, fault: Fault, record: FaultRecord) -> None:
        record.started_s = time.monotonic()
        self.arduino.unplug()
        try:
            self._stop.wait(fault.duration_s)
        finally:
            self.arduino.plug()
        record.recovered_s = time.monotonic()

    def _garbage(self, fault: Fault, record: FaultRecord) -> None:
        before = self.probe.garbage_sent
        self.probe.garbage(fault.duration_s, self.rng, self._stop)
        record.notes.append(f"{self.probe.garbage_sent - before} payloads")
        record.recovered_s = time.monotonic()

    def _hog(self, fault: Fault, record: FaultRecord) -> None:
        with hogs(os.cpu_count() or 2) as busy:
            self._stop.wait(fault.duration_s)
        record.notes.append(f"{len(busy)} busy processes")
        record.recovered_s = time.monotonic()

    def _link(self, fault: Fault, record: FaultRecord) -> None:
        host = self.link_host
        if host is None:
            raise ChaosError("link faults need two boards")
        record.started_s = time.monotonic()
        if fault.kind == LINK_CUT:
            host.link(False)
        else:
            throttle(host, True)
        try:
            self._stop.wait(fault.duration_s)
        finally:
            if fault.kind == LINK_CUT:
                host.link(True)
            else:
                throttle(host, False)
        record.recovered_s = time.monotonic()

    def _hold(self, fault: Fault, record: FaultRecord) -> None:
        record.started_s = self.probe.control(fault.kind)
        try:
            self._stop.wait(fault.duration_s)
        finally:
            record.recovered_s = self.probe.control("arm")

    def _background(self, fault: Fault, record: FaultRecord) -> None:
        try:
            (self._garbage if fault.kind == GARBAGE else self._hog)(fault, FaultRecord(fault, time.monotonic()))
        except Exception as error:  # noqa: BLE001 - a companion's failure is noted, never fatal
            record.notes.append(f"companion failed: {error}")


def _alive_name(target: str) -> str:
    """The liveliness token that says ``target`` is back: a hub on two boards has its board's own."""
    role, _, board = target.partition("@")
    return f"{role}-{board}" if board else role
