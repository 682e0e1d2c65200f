"""One launcher: starts the board's hub and stages, supervises and restarts them, stops them cleanly.

Stages are fresh interpreters (``python -m module``), never forks of this process, which holds a Zenoh
session. Each runs in its own process group, so the terminal's Ctrl-C reaches only the launcher, which
then stops the stages in pipeline order with the serial stage last: its final write is a stop. Stages
ask the kernel to SIGTERM them if the launcher dies, so none is orphaned. The launcher also holds the
operator's latched arm / emergency-stop state for the serial stage it restarts (``control_latch``).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lanepilot.base.config import AppConfig, dumps_json
from lanepilot.base.lifecycle import PARENT_ENV, StopFlag
from lanepilot.bus.session import open_stage_session
from lanepilot.bus.wiring import HUB, SOURCE, ProcessSpec, stages_for
from lanepilot.launch.control_latch import ControlLatch
from lanepilot.launch.monitor import RunMonitor, StatusLine
from lanepilot.launch.serialguard import SerialGuard
from lanepilot.launch.shmjanitor import ShmJanitor
from lanepilot.launch.startup import process_started_monotonic, startup_line
from lanepilot.launch.vserial import VirtualSerialPort
from lanepilot.stages.capture.gate import START_GATE_ENV
from lanepilot.stages.shell import EXIT_STARTUP

log = logging.getLogger("launcher")

STABLE_RUN_S = 10.0
DRAIN_S = 0.5


def run_dir(vehicle: str) -> Path:
    base = os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()
    path = Path(base) / f"lanepilot-{vehicle}"
    path.mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class Managed:
    spec: ProcessSpec
    proc: subprocess.Popen[bytes] | None = None
    started_at: float = 0.0
    restarts: int = 0
    backoff_s: float = 0.0
    restart_at: float | None = None
    exit_codes: list[int] = field(default_factory=list)


STARTUP_REPORT_S = 3.0
"""The start-up line waits at most this long after the go for the stages' own ready times."""


class LaunchError(RuntimeError):
    """The run cannot go on; the message is the one line the user sees."""


class Launcher:
    def __init__(self, config: AppConfig, board: str = "single", trace: Path | None = None,
                 status: bool = True, companions: frozenset[str] = frozenset(), exits_after: bool = False) -> None:
        """``exits_after``: the process ends when the run does (``lanepilot run``), so the shared-memory
        janitor's last sweep may ignore what this process itself maps (``ShmJanitor``)."""
        self.launched_at = process_started_monotonic()
        self.first_spawn_at = self.launched_at
        self.go_at: float | None = None
        self.board = board
        # Liveliness names of companions (a recorder) that must be up before the source starts.
        self.companions = companions
        self.status = status
        self.dir = run_dir(config.vehicle)
        self.vport: VirtualSerialPort | None = None
        specs = stages_for(board)
        if any(s.name == "serial" for s in specs) and not config.serial.port:
            self.vport = VirtualSerialPort(self.dir / "tty", config.serial.protocol)
            config = dataclasses.replace(
                config, serial=dataclasses.replace(config.serial, port=self.vport.path, armed=True,
                                                   ready_timeout_s=0.0))
            log.info("virtual serial port %s (%s)", self.vport.path, self.vport.device)
        if trace is not None and any(s.name == "serial" for s in specs):
            trace.write_text("")
            config = dataclasses.replace(config, serial=dataclasses.replace(config.serial, trace=str(trace.resolve())))
        self.config = config
        self.guard = (SerialGuard(config.serial.port, config.serial.protocol, config.serial.keepalive_ms / 1000)
                      if any(s.name == "serial" for s in specs) else None)
        self.config_path = self.dir / f"config-{os.getpid()}.json"
        self.config_path.write_text(dumps_json(config))
        self.hub = Managed(HUB)
        self.stages = [Managed(s) for s in specs]
        self.stop_flag = StopFlag()
        self.exit_code = 0
        self.janitor = ShmJanitor(ignore_own_mappings=exits_after)

    def _spawn(self, managed: Managed, gated: bool = False) -> None:
        """Start one process; a ``gated`` source waits for ``_open_gate`` before its first frame."""
        cmd = [sys.executable, "-m", managed.spec.module, "--config-json", str(self.config_path)]
        env = {**os.environ, PARENT_ENV: str(os.getpid())}
        if gated:
            env[START_GATE_ENV] = "1"
        managed.proc = subprocess.Popen(cmd, env=env, process_group=0,
                                        stdin=subprocess.PIPE if gated else subprocess.DEVNULL)
        managed.started_at = time.monotonic()
        managed.restart_at = None
        log.debug("started %s pid %d", managed.spec.name, managed.proc.pid)

    def run(self) -> int:
        """Start everything, supervise until the source ends or a signal arrives, stop; exit code."""
        self.first_spawn_at = time.monotonic()
        self._spawn(self.hub)
        for managed in self.stages:
            self._spawn(managed, gated=managed.spec.name == SOURCE)
        try:
            with open_stage_session(self.config.bus) as session:
                monitor = RunMonitor(session, self.config.vehicle)
                latch = (ControlLatch(session, self.config.vehicle, self.config.serial.armed)
                         if any(m.spec.name == "serial" for m in self.stages) else None)
                try:
                    self._start_stages(monitor)
                    self._supervise(monitor)
                finally:
                    self._stop_all()
                    log.info("%s", monitor.summary())
                    monitor.close()
                    if latch is not None:
                        latch.close()
        except LaunchError as error:
            log.error("%s", error)
            self._stop_all()
            return EXIT_STARTUP
        finally:
            self._stop_process(self.hub)
            if self.vport is not None:
                self.vport.close()
            self.config_path.unlink(missing_ok=True)
            self.janitor.close()
        return self.exit_code

    def _start_stages(self, monitor: RunMonitor) -> None:
        """Wait for the hub and every stage, all started at once, then let the source begin.

        The hub, the stages and the launcher itself start together: a stage's session keeps trying
        the hub's endpoint until it listens, so the critical path is the slowest stage's start-up
        (tracking's scipy), not the sum of the hub's, the consumers' and the source's.
        """
        missing = monitor.wait_alive({"hub"}, self.config.launcher.start_timeout_s)
        self._check_early_exit([self.hub])
        if missing:
            raise LaunchError(f"the Zenoh hub did not come up on {self.config.bus.router_endpoint}")
        names = {m.spec.name for m in self.stages} | set(self.companions)
        deadline = time.monotonic() + self.config.launcher.start_timeout_s
        while time.monotonic() < deadline and not self.stop_flag.is_set():
            missing = monitor.wait_alive(names, 0.1)
            self._check_early_exit(self.stages)
            if not missing:
                break
        else:
            if not self.stop_flag.is_set():
                raise LaunchError(f"stages did not come up: {', '.join(sorted(missing))}")
        self._open_gate()
        log.info("all %d stages up (%s board)", len(self.stages), self.board)
        self.go_at = time.monotonic()

    def _open_gate(self) -> None:
        for managed in self.stages:
            if managed.spec.name == SOURCE and managed.proc is not None and managed.proc.stdin is not None:
                try:
                    managed.proc.stdin.write(b"go\n")
                    managed.proc.stdin.close()
                except OSError as error:
                    log.debug("source gate: %s", error)

    def _check_early_exit(self, group: list[Managed]) -> None:
        for managed in group:
            if managed.proc is not None and (code := managed.proc.poll()) is not None:
                if managed.spec.name == SOURCE and code == 0:
                    continue
                raise LaunchError(f"{managed.spec.name} could not start (exit code {code}); see its message above")

    def _supervise(self, monitor: RunMonitor) -> None:
        status = StatusLine([m.spec.name for m in self.stages])
        next_status = time.monotonic() + self.config.launcher.status_interval_s
        while not self.stop_flag.wait(0.05):
            now = time.monotonic()
            for managed in [self.hub, *self.stages]:
                if self._reap(managed, now):
                    return
            if self.guard is not None:
                self.guard.watch(self._serial_pid(), now)
            self._report_startup(monitor, now)
            if self.status and now >= next_status:
                next_status = now + self.config.launcher.status_interval_s
                port_value = self.vport.last_value if self.vport else None
                log.info("%s", status.render(monitor.snapshot(), port_value))
        log.info("stopping on %s", signal.Signals(self.stop_flag.signal).name if self.stop_flag.signal else "request")

    def _report_startup(self, monitor: RunMonitor, now: float) -> None:
        """Once every stage's first stats report (with its own ready time) is in, or a few seconds
        after the go: log the start-up's critical path."""
        if self.go_at is None:
            return
        names = [m.spec.name for m in self.stages]
        stats = monitor.snapshot()["stats"]
        if not all(stats.get(name, {}).get("up_ns") for name in names) and now < self.go_at + STARTUP_REPORT_S:
            return
        seen = monitor.up_times()
        up_at = {"hub": seen["hub"]} if "hub" in seen else {}
        for name in names:
            up_ns = stats.get(name, {}).get("up_ns")
            up_at[name] = up_ns / 1e9 if up_ns else seen.get(name, now)
        log.info("%s", startup_line(self.launched_at, self.first_spawn_at, up_at, self.go_at))
        self.go_at = None

    def _reap(self, managed: Managed, now: float) -> bool:
        """Handle one process's exit; True when the whole run should end."""
        if managed.restart_at is not None:
            if now >= managed.restart_at:
                managed.restarts += 1
                log.warning("restarting %s (restart %d)", managed.spec.name, managed.restarts)
                self._spawn(managed)
            return False
        if managed.proc is None or (code := managed.proc.poll()) is None:
            return False
        managed.exit_codes.append(code)
        if code < 0:
            self.janitor.sweep_soon()
        if managed.spec.name == "serial" and self.guard is not None:
            self.guard.stage_died(code)
        if managed.spec.name == SOURCE and code == 0:
            log.info("source finished; draining")
            time.sleep(DRAIN_S)
            return True
        if code == EXIT_STARTUP:
            log.error("%s cannot run (exit code %d); stopping", managed.spec.name, code)
            self.exit_code = EXIT_STARTUP
            return True
        ran = now - managed.started_at
        cfg = self.config.launcher
        managed.backoff_s = (cfg.restart_backoff_s if ran > STABLE_RUN_S or not managed.backoff_s
                             else min(managed.backoff_s * 2, cfg.restart_backoff_max_s))
        managed.restart_at = now + managed.backoff_s
        log.warning("%s exited with code %d after %.1f s; restarting in %.1f s", managed.spec.name, code, ran,
                    managed.backoff_s)
        return False

    def _stop_process(self, managed: Managed) -> None:
        proc = managed.proc
        if proc is None or proc.poll() is not None:
            return
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(self.config.launcher.stop_timeout_s)
        except subprocess.TimeoutExpired:
            log.warning("%s did not stop in %.1f s; killing it", managed.spec.name,
                        self.config.launcher.stop_timeout_s)
            proc.kill()
            proc.wait()

    def _stop_all(self) -> None:
        """Upstream first, serial last, so the final bytes on the wire are a stop."""
        upstream = [m for m in self.stages if m.spec.name != "serial"]
        for managed in upstream:
            if managed.proc is not None and managed.proc.poll() is None:
                managed.proc.send_signal(signal.SIGTERM)
        for managed in upstream:
            self._stop_process(managed)
        for managed in self.stages:
            if managed.spec.name == "serial":
                self._stop_process(managed)
                code = managed.proc.returncode if managed.proc is not None else None
                if code is not None and code < 0 and self.guard is not None:
                    self.guard.stage_died(code)

    def _serial_pid(self) -> int | None:
        for managed in self.stages:
            if managed.spec.name == "serial" and managed.proc is not None and managed.proc.poll() is None:
                return managed.proc.pid
        return None


def publish_control(config: AppConfig, command: str, origin: str) -> None:
    """``lanepilot arm`` / ``disarm`` / ``stop`` on the car itself: one control message over its own hub."""
    with open_stage_session(config.bus) as session:
        send_control(session, config.vehicle, command, origin)


def send_control(session: Any, vehicle: str, command: str, origin: str) -> None:
    """One control message (sent three times) once the serial stage's subscriber is seen, on any session:
    the car's own hub, or a laptop's TLS session as the operator."""
    from lanepilot.base.messages import CONTROL_COMMANDS, Control
    from lanepilot.bus.node import declare_publisher
    from lanepilot.bus.topics import CONTROL

    msg = Control(command=CONTROL_COMMANDS.index(command), origin=origin.encode())
    pub = declare_publisher(session, vehicle, CONTROL)
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        if pub.matching_status.matching:
            break
        time.sleep(0.02)
    else:
        raise LaunchError(f"no running lanepilot serial stage found for vehicle {vehicle!r}")
    for _ in range(3):
        msg.header.publish_ns = time.monotonic_ns()
        pub.put(msg.encode())
        time.sleep(0.02)
    pub.undeclare()
