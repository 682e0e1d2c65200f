"""The closed loop's shell: world <-> bus and pty, on one of two clocks.

**Lockstep** (default, deterministic). Frame k is rendered at simulated time t_k = k / fps and
published; the world then waits until the serial stage has published its decision for that frame
(sent or suppressed: a suppressed value is still a decision, so nothing deadlocks), reads what the
serial stage wrote to the pty, and schedules those bytes at t_{k+L} (L = ``latency_frames``). Then the
firmware and the car run on to t_{k+1} and the next frame is rendered. A decision that never comes is
given up after ``decision_timeout_s`` and counted.

Keepalive and watchdog. The serial stage's keepalive runs on the wall clock (100 ms on a car), the
firmware's watchdog on simulated time (500 ms), and lockstep compresses time: a frame is 33-167 ms
simulated but only ~10 ms of wall time. Left alone, the keepalive would fire every ten frames or so
and a steady value at 6 fps would starve the watchdog. So: bytes that arrived for frame k are fed at
frame k's simulated time; whenever the car's keepalive interval of simulated time has passed without
a value frame, the world waits for the serial stage's own next keepalive (real bytes from its real
timer) and feeds it at this frame's time; and the serial stage runs with a short wall-clock keepalive
(``LOCKSTEP_KEEPALIVE_MS``) so that wait is short. Extra keepalives repeat the last value, and the
firmware is ticked before bytes are fed, so they refresh its watchdog and change nothing else: the
trajectory is the same run to run. The one wall-clock effect that could change it, the serial stage's
stale-input stop when the world itself is slow (over three frame periods between frames on a loaded machine), is
dropped and counted (``_keep``); a stall that is real in simulated time (lost decisions) goes through.

**Real time**. The camera renders at ``fps`` on the wall clock, the pipeline runs free, and bytes are
fed to the firmware when they arrive; simulated time is wall time since the start.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lanepilot.base.protocol import CENTRE_VALUE, Encoder

from .options import BASE_PWM, SimOptions
from .pty import WorldPty
from .record import FrameRecord
from .simbus import SimBus
from .wire import FrameSplitter, WireFrame
from .world import World

log = logging.getLogger("sim")

PROGRESS_LOG_S = 5.0
STILL_MPS = 0.005


@dataclass
class Outcome:
    """How a run ended and what happened on the way."""

    end: str = "running"
    records: list[FrameRecord] = field(default_factory=list)
    lost_decisions: int = 0
    stale_stops: int = 0
    keepalive_waits: int = 0
    keepalive_timeouts: int = 0
    wall_s: float = 0.0
    error: str | None = None

    @property
    def completed(self) -> bool:
        return self.end == "finished"


FrameSink = Callable[[np.ndarray, FrameRecord], None]
"""Receives each frame's camera image and its finished record (the video writer)."""
RenderHook = Callable[[int, np.ndarray, World], None]
"""Called with frame k's index, camera image and the world as it was rendered, before the world moves
on (the label exporter: the truth must be taken at the frame's own pose)."""


class SimShell:
    """Drives one run: call ``run`` in a thread while the launcher runs the stages."""

    def __init__(self, world: World, pty: WorldPty, bus_factory: Callable[[], SimBus], options: SimOptions, *,
                 protocol: str, car_keepalive_ms: int, serial_pid: Callable[[], int | None],
                 stop: threading.Event, sink: FrameSink | None = None, label: str = "",
                 on_render: RenderHook | None = None) -> None:
        self.world = world
        self.pty = pty
        self.bus_factory = bus_factory
        self.opt = options
        self.protocol = protocol
        self.car_keepalive_ms = car_keepalive_ms
        self.serial_pid = serial_pid
        self.stop = stop
        self.sink = sink
        self.on_render = on_render
        self.label = label or world.track.name
        self.outcome = Outcome()
        self._splitter = FrameSplitter(protocol)
        self._constant = Encoder(protocol)
        self._stalled_pid: int | None = None
        self._moved = False
        self._still_since_ms = 0
        self._next_log = 0.0
        self._t0 = 0.0

    # ---- shared --------------------------------------------------------------------------------------

    def frame_ms(self, k: int) -> int:
        return round(k * 1000.0 / self.opt.fps)

    def time_limit_ms(self) -> int:
        nominal = self.world.params.vehicle.speed_at(BASE_PWM)
        return int(1000 * (self.opt.time_limit_factor * self.world.track.length_m / nominal + 10.0))

    def run(self) -> None:
        self._t0 = time.monotonic()
        bus: SimBus | None = None
        try:
            bus = self.bus_factory()
            if not bus.wait_ready(self.opt.startup_timeout_s, self.stop.is_set):
                self.outcome.end = "interrupted" if self.stop.is_set() else "pipeline did not come up"
                return
            log.info("%s: pipeline up; driving %.0f m at %g fps (%s%s)", self.label, self.world.track.length_m,
                     self.opt.fps, self.opt.clock,
                     f", +{self.opt.latency_frames} frames latency" if self.opt.latency_frames else "")
            if self.opt.clock == "lockstep":
                self._lockstep(bus)
            else:
                self._realtime(bus)
        except Exception as error:  # noqa: BLE001 - the run ends with the reason; the launcher must stop
            log.exception("%s: the world failed", self.label)
            self.outcome.end = "error"
            self.outcome.error = f"{type(error).__name__}: {error}"
        finally:
            self._resume_serial()
            self.outcome.wall_s = time.monotonic() - self._t0
            if bus is not None:
                bus.close()
            self.stop.set()

    def _ended(self) -> str | None:
        """Why the run is over now, or None."""
        w = self.world
        if self.stop.is_set():
            return "interrupted"
        if w.finished:
            return "finished"
        if w.progress.off_track:
            return "left the track"
        speed = abs(w.vehicle.state.speed)
        if speed > 0.05:
            self._moved = True
        if speed > STILL_MPS:
            self._still_since_ms = w.t_ms
        elif self._moved and w.t_ms - self._still_since_ms > 1000 * self.opt.stopped_limit_s:
            return "stopped"
        elif not self._moved and w.t_ms > 1000 * (self.opt.stopped_limit_s + 10.0):
            return "never started"
        if w.t_ms > self.time_limit_ms():
            return "time limit"
        return None

    def _fault(self) -> None:
        at = self.opt.stall_serial_at_s
        if at is None or self._stalled_pid is not None or self.world.t_ms < at * 1000:
            return
        pid = self.serial_pid()
        if pid is not None:
            os.kill(pid, signal.SIGSTOP)
            self._stalled_pid = pid
            log.warning("%s: fault: serial stage (pid %d) frozen at t=%.2f s", self.label, pid, self.world.t_ms / 1e3)

    def _resume_serial(self) -> None:
        if self._stalled_pid is not None:
            try:
                os.kill(self._stalled_pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
            self._stalled_pid = None

    def _log_progress(self, k: int) -> None:
        """Every PROGRESS_LOG_S of wall time: ``oval: lap 1/1  62%  26.6 m  1540 frames  41 fps  max
        offset 3.1 cm`` (fps: frames a wall-clock second since the last line; the first call only marks
        the start, so the rate never counts the pipeline's start-up)."""
        now = time.monotonic()
        if now < self._next_log:
            return
        self._next_log = now + PROGRESS_LOG_S
        last = getattr(self, "_progress_mark", None)
        self._progress_mark = (now, k)
        if last is None:
            return
        track, pr = self.world.track, self.world.progress
        lap = min(track.laps, int(pr.s_total // track.lap_length_m) + 1)
        fps = (k - last[1]) / (now - last[0]) if now > last[0] else 0.0
        departures = f"  {pr.departures} departure{'s' if pr.departures != 1 else ''}" if pr.departures else ""
        log.info("%s: lap %d/%d  %2.0f%%  %.1f m  %d frames  %.0f fps  max offset %.1f cm%s", self.label, lap,
                 track.laps, 100 * pr.s_total / track.length_m, pr.s_total, k, fps, 100 * pr.max_abs_lateral,
                 departures)

    def _bytes_for_firmware(self, data: bytes) -> bytes:
        """What reaches the firmware: the serial stage's bytes, or with no_steer a constant command."""
        if self.opt.no_steer:
            return self._constant.encode(CENTRE_VALUE)
        return data

    def _finish_frame(self, record: FrameRecord, bus: SimBus, frame_id: int, image: np.ndarray) -> None:
        lanes, steering, decision, arrived = bus.take(frame_id)
        latency = None
        if decision is not None and arrived is not None:
            latency = (decision.write_ns - decision.header.capture_ns) / 1e6
        record.add_pipeline(lanes, steering, decision, latency)
        self.outcome.records.append(record)
        if self.sink is not None:
            self.sink(image, record)

    # ---- lockstep ------------------------------------------------------------------------------------

    def _lockstep(self, bus: SimBus) -> None:
        w = self.world
        last_value_at = -(10**9)
        pending: tuple[FrameRecord, int, np.ndarray] | None = None
        k = 0
        while True:
            w.advance_to(self.frame_ms(k))
            end = self._ended()
            if end is not None:
                self.outcome.end = end
                break
            self._fault()
            image = w.render(k)
            if self.on_render is not None:
                self.on_render(k, image, w)
            truth = w.truth_center()
            record = FrameRecord.of_world(k + 1, w, truth)
            bus.publish(k + 1, image, None if truth is None else truth / w.working.width,
                        w.params.roi_top / w.working.height)
            if pending is not None:
                self._finish_frame(pending[0], bus, pending[1], pending[2])
                pending = None
            got = bus.wait_decision(k + 1, self.opt.decision_timeout_s)
            if not got:
                self.outcome.lost_decisions += 1
            decided = bus.decision_value(k + 1) if got else None
            frames = self._keep(self._splitter.feed(self.pty.read()), decided)
            at = self.frame_ms(k + self.opt.latency_frames)
            if got and not self._has_value(frames) and at - last_value_at >= self.car_keepalive_ms:
                frames += self._wait_keepalive(decided)
            if self._has_value(frames):
                last_value_at = at
            w.firmware.schedule(self._bytes_for_firmware(b"".join(f.raw for f in frames)), at)
            self.pty.write(w.firmware.output())
            pending = (record, k + 1, image)
            self._log_progress(k)
            k += 1
        if pending is not None:
            self._finish_frame(pending[0], bus, pending[1], pending[2])

    @staticmethod
    def _has_value(frames: list[WireFrame]) -> bool:
        return any(f.value is not None for f in frames)

    def _keep(self, frames: list[WireFrame], decided: int | None) -> list[WireFrame]:
        """The frames to feed: all but stale-input stops that only wall-clock time produced.

        The serial stage stops when its input is stale for three periods of *wall* time. In lockstep the
        pipeline waits in simulated time while the world works, so when this frame's decision did
        come and is not a stop, a stop frame beside it is an artefact of a slow world (a loaded
        machine), not of the simulated run: it is dropped, and counted. When decisions are lost the
        stall is real in simulated time too, and every byte goes through.
        """
        if decided in (None, 0):
            return frames
        kept = [f for f in frames if f.value != 0]
        self.outcome.stale_stops += len(frames) - len(kept)
        return kept

    def _wait_keepalive(self, decided: int | None) -> list[WireFrame]:
        """The serial stage's next keepalive (its own timer, on the wall clock), or nothing after a while."""
        self.outcome.keepalive_waits += 1
        deadline = time.monotonic() + self.opt.keepalive_wait_s
        got: list[WireFrame] = []
        while (left := deadline - time.monotonic()) > 0 and not self.stop.is_set():
            if self.pty.wait_readable(min(left, 0.05)):
                got += self._keep(self._splitter.feed(self.pty.read()), decided)
                if self._has_value(got):
                    return got
        self.outcome.keepalive_timeouts += 1
        return got

    # ---- real time -----------------------------------------------------------------------------------

    def _realtime(self, bus: SimBus) -> None:
        w = self.world
        start = time.monotonic()
        waiting: dict[int, tuple[FrameRecord, np.ndarray, float]] = {}
        k = 0
        while True:
            now_ms = int((time.monotonic() - start) * 1000)
            data = self.pty.read()
            if not self.opt.no_steer:
                w.firmware.schedule(data, now_ms)
            w.advance_to(now_ms)
            end = self._ended()
            if end is not None:
                self.outcome.end = end
                break
            self._fault()
            if now_ms >= self.frame_ms(k):
                image = w.render(k)
                if self.on_render is not None:
                    self.on_render(k, image, w)
                truth = w.truth_center()
                record = FrameRecord.of_world(k + 1, w, truth)
                bus.publish(k + 1, image, None if truth is None else truth / w.working.width,
                            w.params.roi_top / w.working.height)
                waiting[k + 1] = (record, image, time.monotonic())
                if self.opt.no_steer:
                    w.firmware.schedule(self._bytes_for_firmware(b""), now_ms)
                k += 1
                self._log_progress(k)
            self.pty.write(w.firmware.output())
            # Oldest first, and none before an older one: the records (and the video) stay in frame
            # order even when a lost decision holds its frame back for its full second.
            for frame_id in sorted(waiting):
                record, image, sent_at = waiting[frame_id]
                decided = bus.wait_decision(frame_id, 0.0)
                if not decided and time.monotonic() - sent_at <= 1.0:
                    break
                if not decided:
                    self.outcome.lost_decisions += 1
                self._finish_frame(record, bus, frame_id, image)
                del waiting[frame_id]
            time.sleep(max(0.0, 0.001 - math.fmod(time.monotonic() - start, 0.001)))
        for frame_id in sorted(waiting):
            record, image, _ = waiting[frame_id]
            self._finish_frame(record, bus, frame_id, image)
