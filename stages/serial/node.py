"""Serial stage process: tracking's steering -> framed (or paper) bytes on the UART.

It writes a stop on every way out: end of loop, signal, exception. Each steering message gets a
decision (sent or suppressed), so every frame has an end-to-end latency (``report``). Before its first
byte it takes over the launcher's latched arm / emergency-stop state (``restore``), so a restart
never undoes ``lanepilot stop``.
"""

from __future__ import annotations

import logging

from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.base.messages import CONTROL_COMMANDS, Control, Steering
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import CONTROL, DECISIONS, STEERING, TELEMETRY
from lanepilot.stages.paramserver import ParamServer
from lanepilot.stages.serial.report import DecisionReport
from lanepilot.stages.serial.restore import startup_command
from lanepilot.stages.serial.stage import SerialStage, paced_fps
from lanepilot.stages.shell import run_stage

log = logging.getLogger("serial")

MAX_WAIT_S = 0.05
LATCH_TIMEOUT_S = 2.0


def serial_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    telemetry = node.publisher(TELEMETRY)
    stage = SerialStage(config.serial, paced_fps(config.capture), on_telemetry=telemetry.put)
    steering = node.subscribe(STEERING, depth=8)
    control = node.subscribe(CONTROL, depth=8)
    restored = startup_command(node.session, config.vehicle, LATCH_TIMEOUT_S)
    if restored is not None:
        stage.control(restored, "launcher latch")
    report = DecisionReport(node.publisher(DECISIONS, on_demand=True), config.serial.trace)
    stage.configure(config.pid, None)
    params = ParamServer(node, config, lambda old, new: stage.configure(new, old), deferred=True,
                         refuse=stage.refuse_pid)
    node.ready(lambda: {**stage.stats(), **report.stats()})
    log.info("serial stage up: %s protocol on %s, %s", config.serial.protocol, config.serial.port,
             "armed" if stage.core.armed else "DISARMED (lanepilot arm to drive)")
    try:
        while not stop.is_set():
            while (order := control.take(timeout=0)) is not None:
                msg: Control = order[0]
                stage.control(CONTROL_COMMANDS[msg.command], msg.origin.decode(errors="replace"))
            item = steering.take(timeout=min(stage.wait_s(), MAX_WAIT_S))
            params.apply_pending()
            stage.poll()
            if item is None:
                stage.tick()
                continue
            steer: Steering = item[0]
            report.add(steer, stage.on_steering(steer))
    finally:
        stage.close()
        report.close()


def main(argv: list[str] | None = None) -> int:
    return run_stage("serial", serial_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
