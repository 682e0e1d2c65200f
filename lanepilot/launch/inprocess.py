"""``lanepilot run --in-process``: the same stage steps called one after another, with no bus.

For single-core boards, and as the perf suite's reference. Each step is the very object the stage
processes run (the wiring table's steps in its order, and ``SerialStage``), so the bytes on the wire are the same; the
serial stage's keepalive and stale stop run on a thread of their own (``SerialTicker``), as they do
between messages in the stage process.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from pathlib import Path

from lanepilot.base.codec import Message
from lanepilot.base.config import AppConfig
from lanepilot.base.lifecycle import StopFlag
from lanepilot.base.messages import DECISION_REASONS
from lanepilot.bus.wiring import TRANSFORMS
from lanepilot.launch.launcher import run_dir
from lanepilot.launch.vserial import VirtualSerialPort
from lanepilot.stages.capture.step import open_configured, paced_frames
from lanepilot.stages.serial.report import trace_record
from lanepilot.stages.serial.stage import SerialStage, paced_fps
from lanepilot.stages.serial.ticker import SerialTicker

log = logging.getLogger("inprocess")


def _percentile(values: list[float], q: float) -> float:
    return values[min(len(values) - 1, int(len(values) * q))]


def run_in_process(config: AppConfig, trace: Path | None = None, status: bool = True) -> int:
    vport = None
    if not config.serial.port:
        vport = VirtualSerialPort(run_dir(config.vehicle) / "tty", config.serial.protocol)
        config = dataclasses.replace(config, serial=dataclasses.replace(
            config.serial, port=vport.path, armed=True, ready_timeout_s=0.0))
        log.info("virtual serial port %s (%s)", vport.path, vport.device)
    stop = StopFlag()
    source, rate = open_configured(config.capture)
    steps = [(spec.name, spec.build_step(config)) for spec in TRANSFORMS]
    serial = SerialStage(config.serial, paced_fps(config.capture))
    serial.configure(config.pid, None)
    trace_file = trace.open("w") if trace else None
    latencies: list[float] = []
    frames = 0
    next_status = time.monotonic() + config.launcher.status_interval_s
    started = time.monotonic()
    try:
        with source, SerialTicker(serial) as ticker:
            for frame in paced_frames(source, rate, config.capture, stop):
                frame.header.stamp("capture", time.monotonic_ns())
                message: Message = frame
                for name, step in steps:
                    message = step(message)
                    message.header.stamp(name, time.monotonic_ns())
                steering = message
                with ticker.held() as stage:
                    decision = stage.on_steering(steering)
                    decision.header.stamp("serial", time.monotonic_ns())
                    stage.poll()
                frames += 1
                latencies.append((decision.write_ns - decision.header.capture_ns) / 1e6)
                if trace_file is not None:
                    trace_file.write(json.dumps(trace_record(steering, decision)) + "\n")
                if status and time.monotonic() >= next_status:
                    next_status += config.launcher.status_interval_s
                    log.info("fps %.1f | cmd %02d (%s) | latency p50 %.2f ms", frames / (time.monotonic() - started),
                             decision.value, DECISION_REASONS[decision.reason], sorted(latencies)[len(latencies) // 2])
    finally:
        serial.close()
        if trace_file is not None:
            trace_file.close()
        if vport is not None:
            vport.close()
    elapsed = time.monotonic() - started
    if latencies:
        lat = sorted(latencies)
        log.info("run summary: frames captured %d, decisions %d, %.1f fps, latency p50 %.2f p99 %.2f max %.2f ms",
                 frames, frames, frames / elapsed, _percentile(lat, 0.5), _percentile(lat, 0.99), lat[-1])
    return 0
