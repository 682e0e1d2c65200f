"""Runs one measurement: the real ``lanepilot run`` (or ``--in-process``), pinned, on preloaded frames.

Every run gets its own router port, vehicle name and runtime folder, writes a trace, and sends its
commands to a pty the suite drains. The two-board configuration runs board B, waits for it, then
board A, each in its own network namespace; both are pinned to the same cores.
"""

from __future__ import annotations

import json
import logging
import socket
import subprocess
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lanepilot.deploy.certs import ca_file, make_certs, role_files
from lanepilot.perf.configs import RunSpec
from lanepilot.perf.hog import cpu_list, hogs
from lanepilot.perf.launch import Launch, Summary, run_command
from lanepilot.perf.netns import Host, Lab
from lanepilot.perf.sampler import Sampler, Samples
from lanepilot.perf.serialport import DrainedPty

log = logging.getLogger("perf")

SOURCE = "memory"
LINK_PORT = 7448
START_TIMEOUT_S = 60.0
SLACK_S = 60.0
"""Beyond the run's own length: start-up, drain and stop on a loaded machine."""


class RunFailed(RuntimeError):
    """A run did not complete; the message ends with the tail of its log."""


@dataclass
class RunResult:
    spec: RunSpec
    started_ns: int
    records: list[dict[str, Any]]
    frames_in: int
    bytes_per_msg: dict[str, int]
    live_ns: int | None
    first_wire_ns: int | None
    samples: Samples
    boards: dict[str, int] = field(default_factory=dict)
    """Board -> launcher pid."""
    startup_s: dict[str, float] = field(default_factory=dict)
    """Process -> seconds from the launch to its being up (the launcher's start-up line)."""


@dataclass
class TwoBoardLab:
    """The namespaces and certificates the two-board runs share."""

    lab: Lab
    certs: Path

    @classmethod
    def create(cls, folder: Path) -> TwoBoardLab:
        lab = Lab()
        try:
            lab.add("a")
            board_b = lab.add("b")
            make_certs(folder, [board_b.address])
        except Exception:
            lab.close()
            raise
        return cls(lab, folder)

    def board(self, name: str) -> Host:
        return self.lab.hosts[name.lower()]

    @property
    def link(self) -> str:
        return f"tls/{self.board('B').address}:{LINK_PORT}"

    def tls_flags(self, board: str) -> list[str]:
        files = role_files(self.certs, f"board-{board.lower()}")
        return ["--set", f'bus.tls_ca="{ca_file(self.certs)}"', "--set", f'bus.tls_cert="{files.cert}"',
                "--set", f'bus.tls_key="{files.key}"']

    def close(self) -> None:
        self.lab.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pinned(cpus: str, argv: list[str]) -> list[str]:
    return ["taskset", "-c", cpus, *argv]


def _read_trace(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _serial_flags(port: DrainedPty) -> list[str]:
    return ["--serial", port.path, "--armed", "--set", "serial.ready_timeout_s=0"]


def _source_flags(spec: RunSpec) -> list[str]:
    return ["--source", SOURCE, "--frames", str(spec.frames), *spec.pacing.flags()]


def _timeout_s(spec: RunSpec) -> float:
    return spec.frames / (spec.pacing.fps or 100.0) + SLACK_S


def _finish(launch: Launch, spec: RunSpec, what: str) -> None:
    try:
        code = launch.wait(_timeout_s(spec))
    except subprocess.TimeoutExpired:
        launch.kill()
        raise RunFailed(f"{spec.label}: {what} did not finish\n{launch.log_tail()}") from None
    if code != 0:
        raise RunFailed(f"{spec.label}: {what} exited with code {code}\n{launch.log_tail()}")


def run_single(spec: RunSpec, folder: Path) -> RunResult:
    """In-process, or every stage on one board (router or peer topology)."""
    folder.mkdir(parents=True, exist_ok=True)
    trace = folder / "trace.jsonl"
    config = spec.configuration
    mode = ["--in-process"] if config.in_process else ["--topology", config.topology]
    for setting in config.sets:
        mode += ["--set", setting]
    argv = run_command("--vehicle", f"perf{uuid.uuid4().hex[:8]}", "--router", f"tcp/127.0.0.1:{free_port()}",
                       "--trace", str(trace), *_source_flags(spec), *mode)
    port = DrainedPty()
    sampler = Sampler(spec.footprint_s)
    try:
        with hogs(len(cpu_list(spec.cpus)) if config.hog else 0, spec.cpus):
            launch = Launch(_pinned(spec.cpus, [*argv, *_serial_flags(port)]), folder)
            sampler.watch("single", launch.pid)
            _finish(launch, spec, "lanepilot run")
    finally:
        samples = sampler.close()
        port.close()
    return _result(spec, launch, launch.summary, _read_trace(trace), port, samples, {"single": launch.pid})


def run_two_boards(spec: RunSpec, folder: Path, lab: TwoBoardLab) -> RunResult:
    """Board B first (hough, tracking, serial), then board A (capture, preprocess) once B is live."""
    folder.mkdir(parents=True, exist_ok=True)
    trace = folder / "trace.jsonl"
    vehicle = f"perf{uuid.uuid4().hex[:8]}"

    def board_argv(name: str, *extra: str) -> list[str]:
        argv = run_command("--profile", "two-board", "--board", name, "--link", lab.link, "--topology", "router",
                           "--vehicle", vehicle, *lab.tls_flags(name), *extra)
        return _pinned(spec.cpus, lab.board(name).command(argv))

    port = DrainedPty()
    sampler = Sampler(spec.footprint_s)
    board_a: Launch | None = None
    board_b = Launch(board_argv("B", "--trace", str(trace), *_serial_flags(port)), folder / "B")
    try:
        sampler.watch("B", board_b.pid)
        if not board_b.wait_live(START_TIMEOUT_S):
            raise RunFailed(f"{spec.label}: board B did not come up\n{board_b.log_tail()}")
        board_a = Launch(board_argv("A", *_source_flags(spec)), folder / "A")
        sampler.watch("A", board_a.pid)
        _finish(board_a, spec, "board A")
        time.sleep(0.5)
        code = board_b.stop()
        if code != 0:
            raise RunFailed(f"{spec.label}: board B exited with code {code}\n{board_b.log_tail()}")
    finally:
        samples = sampler.close()
        board_b.kill()
        if board_a is not None:
            board_a.kill()
        port.close()
    summary = Summary(board_a.summary.frames_captured,
                      {**board_b.summary.bytes_per_msg, **board_a.summary.bytes_per_msg})
    return _result(spec, board_a, summary, _read_trace(trace), None, samples,
                   {"A": board_a.pid, "B": board_b.pid})


def _result(spec: RunSpec, launch: Launch, summary: Summary, records: list[dict[str, Any]],
            port: DrainedPty | None, samples: Samples, boards: dict[str, int]) -> RunResult:
    """Times are from ``launch``; on two boards that is board A's, and board B's port has long been
    writing its stale stops by then, so no first-byte time is given (``port`` None)."""
    if not records:
        raise RunFailed(f"{spec.label}: no frame reached the serial stage\n{launch.log_tail()}")
    if summary.frames_captured is None:
        raise RunFailed(f"{spec.label}: no run summary in the log\n{launch.log_tail()}")
    return RunResult(spec, launch.started_ns, records, summary.frames_captured, summary.bytes_per_msg,
                     launch.live_ns, port.first_byte_ns if port is not None else None, samples, boards,
                     launch.startup_s)


def run(spec: RunSpec, folder: Path, lab: TwoBoardLab | None) -> RunResult:
    if spec.configuration.two_board:
        if lab is None:
            raise RunFailed(f"{spec.label}: the two-board configuration needs network namespaces (root)")
        return run_two_boards(spec, folder, lab)
    return run_single(spec, folder)
