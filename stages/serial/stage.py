"""The serial stage's I/O around its pure core: the port, the encoder, telemetry and the final stop.

Both the process shell (steering from the bus) and the in-process runner (steering handed over
directly) drive this one object, so the bytes on the wire never depend on how the stages are run.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable

from lanepilot.base.config import CaptureConfig, SerialConfig
from lanepilot.base.lifecycle import StartupError
from lanepilot.base.messages import DECISION_REASONS, SerialDecision, Steering, Telemetry
from lanepilot.base.protocol import STOP_VALUE, Encoder
from lanepilot.base.schema.pid import PidParams
from lanepilot.stages.serial.core import Decision, SerialCore
from lanepilot.stages.serial.port import PortLink
from lanepilot.stages.serial.staleness import StaleRule
from lanepilot.stages.serial.telemetry import parse_stat

log = logging.getLogger("serial")

STOP_REPEATS = 3
MIN_WAIT_S = 0.001
READY_POLL_S = 0.01
"""How often a reopened port is read for the firmware's ready line."""
PORT_DOWN = DECISION_REASONS.index("port_down")


def paced_fps(capture: CaptureConfig) -> float:
    """The frame rate the config fixes, or 0 when the source sets its own pace (or none: max rate)."""
    return 0.0 if capture.max_rate else capture.fps


class SerialStage:
    def __init__(self, cfg: SerialConfig, fps: float,
                 on_telemetry: Callable[[Telemetry], None] | None = None) -> None:
        """``fps``: the frame rate the config fixes (0 when the source paces itself), for staleness."""
        if not cfg.port:
            raise StartupError("no serial port given (use --serial PORT, or let the launcher make a virtual one)")
        self.cfg = cfg
        self.link = PortLink(cfg.port, cfg.baud, cfg.write_timeout_s, cfg.ready_timeout_s, cfg.reconnect_max_s)
        if not self.link.exists():
            raise StartupError(f"serial port {cfg.port} does not exist")
        if not self.link.try_open(time.monotonic()):
            raise StartupError(f"cannot open serial port {cfg.port}")
        self.link.wait_ready(time.monotonic() + cfg.ready_timeout_s)
        self.encoder = Encoder(cfg.protocol)
        self.core = SerialCore(keepalive_ns=cfg.keepalive_ms * 1_000_000, armed=cfg.armed,
                               stale=StaleRule.from_config(cfg.stale_periods, cfg.stale_min_ms, cfg.stale_max_ms, fps))
        self.counters: Counter[str] = Counter()
        self._on_telemetry = on_telemetry
        self.pid = PidParams()
        self._pid_opens = self.link.opens

    def stats(self) -> dict[str, object]:
        return {"armed": self.core.armed, "estopped": self.core.estopped, "port_open": self.link.is_open,
                "port_opens": self.link.opens, "firmware": self.link.firmware,
                "last_value": self.core.last_sent_value, **self.counters}

    def _write(self, decision: Decision) -> bool:
        if not decision.send:
            return False
        now = time.monotonic_ns()
        self.link.try_open(now / 1e9)
        if self.link.is_open and not self.link.ready(now / 1e9):
            self.counters["held_for_ready"] += 1
            return False
        if self.link.write(self.encoder.encode(decision.value)):
            self.core.sent(decision.value, now)
            self.counters["bytes_sent"] += 1
            self.counters[f"sent_{decision.reason}"] += 1
            return True
        self.counters["write_failed"] += 1
        return False

    def poll(self) -> None:
        """Read what the firmware said; relay its telemetry. A reopened port means a reset Uno (DTR),
        which has lost run-time settings and its last value: once it is ready, both are sent again."""
        for line in self.link.poll_lines():
            stat = parse_stat(line, time.monotonic_ns())
            if stat is not None and self._on_telemetry is not None:
                self._on_telemetry(stat)
            elif line.startswith((b"LP CFG", b"LP ERR")):
                log.info("firmware: %s", line.decode(errors="replace").strip())
        if self.link.opens != self._pid_opens and self.link.ready(time.monotonic()):
            self._pid_opens = self.link.opens
            self.core.forget_sent()
            self.configure(self.pid, None)

    def refuse_pid(self, pid: PidParams) -> str | None:
        """Why PID values cannot reach the firmware, if they cannot."""
        if pid.frames() and self.encoder.protocol != "framed":
            return "the paper protocol has no config frames (run with --protocol framed)"
        return None

    def configure(self, pid: PidParams, previous: PidParams | None) -> int:
        """Send the set PID values (those changed since ``previous``) as framed config frames."""
        self.pid = pid
        if self.refuse_pid(pid):
            log.warning("pid values not sent: %s", self.refuse_pid(pid))
            return 0
        before = dict(previous.frames()) if previous is not None else {}
        sent = 0
        for letter, value in pid.frames():
            if before.get(letter) == value:
                continue
            try:
                frame = self.encoder.encode_config(letter, value)
            except ValueError as error:
                log.warning("pid %s=%s not sent: %s", letter, value, error)
                continue
            if self.link.write(frame):
                sent += 1
                self.counters["config_sent"] += 1
        return sent

    def tick(self) -> None:
        """Between messages: keepalive, stale stop, reconnecting a lost port."""
        self._write(self.core.on_tick(time.monotonic_ns()))
        if not self.link.is_open:
            self.link.try_open(time.monotonic())

    def wait_s(self) -> float:
        """How long the caller may wait for steering before the next tick is due.

        While the port is down nothing can be written, so a due keepalive must not make the loop spin:
        the next useful moment is the next reopen attempt.
        """
        if not self.link.is_open:
            return max(MIN_WAIT_S, self.link.next_attempt_s - time.monotonic())
        if not self.link.ready(time.monotonic()):
            return READY_POLL_S
        now = time.monotonic_ns()
        return max(MIN_WAIT_S, (self.core.next_deadline_ns(now) - now) / 1e9)

    def on_steering(self, msg: Steering) -> SerialDecision:
        decision = self.core.on_steering(msg.position, msg.stop, msg.width, time.monotonic_ns())
        sent = self._write(decision)
        return SerialDecision(header=msg.header.derive(), value=decision.value, sent=sent,
                              reason=decision.reason_index if sent or self.link.ready(time.monotonic())
                              else PORT_DOWN,
                              armed=self.core.armed, write_ns=time.monotonic_ns(), truth_center=msg.truth_center,
                              truth_row=msg.truth_row)

    def control(self, command: str, origin: str) -> None:
        getattr(self.core, command)()
        log.warning("%s from %s", command, origin or "unknown")

    def close(self) -> None:
        """The last bytes on the wire are a stop, whatever the way out."""
        link = self.link
        if not link.is_open:
            link.try_open(float("inf"))
        for _ in range(STOP_REPEATS):
            link.write(self.encoder.encode(STOP_VALUE))
        if link.port is not None:
            try:
                link.port.flush()
            except Exception as error:  # noqa: BLE001 - best effort on the way out
                log.debug("flush on exit: %s", error)
        log.info("stop written to %s", link.url)
        link.close()
