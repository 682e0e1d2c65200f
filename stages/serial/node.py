"""Serial stage process: tracking's steering -> framed (or paper) bytes on the UART.

It writes a stop on every way out: end of loop, signal, exception. Each steering message gets a
published decision (sent or suppressed), so every frame has an end-to-end latency.
"""

from __future__ import annotations

import logging
import time

from lanepilot.bus.messages import CONTROL_COMMANDS, DECISION_REASONS, Control, SerialDecision, Steering
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import CONTROL, DECISIONS, STEERING, TELEMETRY
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StartupError, StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.serial.core import Decision, SerialCore
from lanepilot.stages.serial.port import PortLink
from lanepilot.stages.serial.protocol import STOP_VALUE, Encoder
from lanepilot.stages.serial.telemetry import parse_stat

log = logging.getLogger("serial")

STOP_REPEATS = 3
PORT_DOWN = DECISION_REASONS.index("port_down")


def serial_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    cfg = config.serial
    if not cfg.port:
        raise StartupError("no serial port given (use --serial PORT, or let the launcher make a virtual one)")
    link = PortLink(cfg.port, cfg.baud, cfg.write_timeout_s, cfg.ready_timeout_s, cfg.reconnect_max_s)
    if not link.exists():
        raise StartupError(f"serial port {cfg.port} does not exist")
    if not link.try_open(time.monotonic()):
        raise StartupError(f"cannot open serial port {cfg.port}")
    link.wait_ready(time.monotonic() + cfg.ready_timeout_s)
    encoder = Encoder(cfg.protocol)
    core = SerialCore(keepalive_ns=cfg.keepalive_ms * 1_000_000,
                      stale_ns=int(STEERING.stale_timeout_s * 1e9), armed=cfg.armed)
    steering = node.subscribe(STEERING, depth=8)
    control = node.subscribe(CONTROL, depth=8)
    decisions = node.publisher(DECISIONS)
    telemetry = node.publisher(TELEMETRY)
    counters = node.counters

    def relay_lines() -> None:
        for line in link.poll_lines():
            stat = parse_stat(line, time.monotonic_ns())
            if stat is not None:
                telemetry.put(stat)

    def write(decision: Decision) -> bool:
        now = time.monotonic_ns()
        if not decision.send:
            return False
        link.try_open(now / 1e9)
        if link.write(encoder.encode(decision.value)):
            core.sent(decision.value, now)
            counters["bytes_sent"] += 1
            counters[f"sent_{decision.reason}"] += 1
            return True
        counters["write_failed"] += 1
        return False

    node.ready(lambda: {"armed": core.armed, "estopped": core.estopped, "port_open": link.is_open,
                        "port_opens": link.opens, "firmware": link.firmware,
                        "last_value": core.last_sent_value})
    log.info("serial stage up: %s protocol on %s, %s", cfg.protocol, cfg.port,
             "armed" if core.armed else "DISARMED (lanepilot arm to drive)")
    try:
        while not stop.is_set():
            _apply_controls(control, core)
            now = time.monotonic_ns()
            timeout = max(0.0, (core.next_deadline_ns(now) - now) / 1e9)
            item = steering.take(timeout=min(timeout, 0.05))
            relay_lines()
            if item is None:
                decision = core.on_tick(time.monotonic_ns())
                write(decision)
                if not link.is_open:
                    link.try_open(time.monotonic())
                continue
            msg: Steering = item[0]
            decision = core.on_steering(msg.position, msg.stop, msg.width, time.monotonic_ns())
            sent = write(decision)
            out = SerialDecision(header=msg.header.derive(), value=decision.value, sent=sent,
                                 reason=decision.reason_index if link.is_open else PORT_DOWN, armed=core.armed,
                                 write_ns=time.monotonic_ns(), truth_center=msg.truth_center,
                                 truth_row=msg.truth_row)
            decisions.put(out)
    finally:
        _send_stop(link, encoder)


def _apply_controls(control, core: SerialCore) -> None:  # type: ignore[no-untyped-def]
    while (item := control.take(timeout=0)) is not None:
        msg: Control = item[0]
        command = CONTROL_COMMANDS[msg.command]
        getattr(core, command)()
        log.warning("%s from %s", command, msg.origin.decode(errors="replace") or "unknown")


def _send_stop(link: PortLink, encoder: Encoder) -> None:
    """The last bytes on the wire are a stop, whatever the way out."""
    if not link.is_open:
        link.try_open(float("inf"))
    for _ in range(STOP_REPEATS):
        link.write(encoder.encode(STOP_VALUE))
    if link.port is not None:
        try:
            link.port.flush()
        except Exception as error:  # noqa: BLE001 - best effort on the way out
            log.debug("flush on exit: %s", error)
    log.info("stop written to %s", link.url)
    link.close()


def main(argv: list[str] | None = None) -> int:
    return run_stage("serial", serial_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
