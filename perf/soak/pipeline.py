"""The car under soak: one board, or two emulated boards, started as a user starts them.

One board: ``lanepilot run`` with the soak's board as its serial port, and the soak's own ``Probe``
on its hub. Two boards (root): board B (hough, tracking, serial, the soak's board) then board A
(capture, preprocess), each ``lanepilot run --profile two-board`` in its own network namespace with
its own /dev/shm, linked over mutual TLS (``perf.runner.TwoBoardLab``); the probe is an agent inside
board B (``agent``), and board A's link is what the link faults cut and throttle.
"""

from __future__ import annotations

import sys
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lanepilot.perf.launch import Launch, run_command
from lanepilot.perf.netns import Host, can_run
from lanepilot.perf.runner import TwoBoardLab, free_port

START_TIMEOUT_S = 90.0
THROTTLE_RATE = "1mbit"


class PipelineError(RuntimeError):
    """The car did not start; the message is one line and the tail of its log."""


@dataclass
class Pipeline:
    launches: dict[str, Launch]
    """Board (``single``, or ``A`` and ``B``) -> its launcher."""
    vehicle: str
    endpoint: str
    lab: TwoBoardLab | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def launchers(self) -> dict[str, int]:
        return {board: launch.pid for board, launch in self.launches.items()}

    @property
    def link_host(self) -> Host | None:
        """Board A: cutting or throttling its link takes board B's frames away."""
        return self.lab.board("A") if self.lab is not None else None

    def exited(self) -> str | None:
        for board, launch in self.launches.items():
            if launch.proc.poll() is not None:
                return f"board {board}'s lanepilot exited with code {launch.proc.returncode}:\n{launch.log_tail()}"
        return None

    def log_tail(self) -> str:
        return "\n".join(f"[{board}]\n{launch.log_tail()}" for board, launch in self.launches.items())

    def agent_argv(self) -> list[str]:
        argv = [sys.executable, "-m", "lanepilot.perf.soak.agent", self.endpoint, self.vehicle]
        return self.lab.board("B").command(argv) if self.lab is not None else argv

    def stop(self, timeout_s: float) -> int:
        """Board A first, as its stages feed B's; the worst exit code."""
        codes = [self.launches[b].stop(timeout_s) for b in sorted(self.launches)]
        return max(codes, key=abs)

    def kill(self) -> None:
        for launch in self.launches.values():
            launch.kill()

    def close(self) -> None:
        """Remove the boards (after the orphan check: it kills whatever still runs in them)."""
        if self.lab is not None:
            self.lab.close()


def start_single(run_dir: Path, port: str, trace: Path, fps: float, extra: tuple[str, ...]) -> Pipeline:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    vehicle = f"soak{uuid.uuid4().hex[:6]}"
    argv = run_command("--vehicle", vehicle, "--router", endpoint, "--trace", str(trace), "--serial", port,
                       "--fps", f"{fps:g}", *extra)
    pipeline = Pipeline({"single": Launch(argv, run_dir)}, vehicle, endpoint)
    _wait_live(pipeline, "single")
    return pipeline


def start_two_boards(run_dir: Path, port: str, trace: Path, fps: float, extra: tuple[str, ...]) -> Pipeline:
    reason = can_run()
    if reason is not None:
        raise PipelineError(f"two boards need network namespaces: {reason}")
    lab = TwoBoardLab.create(run_dir / "certs")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    vehicle = f"soak{uuid.uuid4().hex[:6]}"

    def argv(board: str, *more: str) -> list[str]:
        return lab.board(board).command(run_command(
            "--profile", "two-board", "--board", board, "--link", lab.link, "--topology", "router",
            "--vehicle", vehicle, "--router", endpoint, "--fps", f"{fps:g}", *lab.tls_flags(board), *more, *extra))

    pipeline = Pipeline({}, vehicle, endpoint, lab)
    try:
        pipeline.launches["B"] = Launch(argv("B", "--trace", str(trace), "--serial", port), run_dir / "B")
        _wait_live(pipeline, "B")
        pipeline.launches["A"] = Launch(argv("A"), run_dir / "A")
        _wait_live(pipeline, "A")
    except BaseException:
        pipeline.kill()
        lab.close()
        raise
    return pipeline


def _wait_live(pipeline: Pipeline, board: str) -> None:
    launch = pipeline.launches[board]
    if not launch.wait_live(START_TIMEOUT_S):
        raise PipelineError(f"lanepilot ({board}) did not come up:\n{launch.log_tail()}")


def throttle(host: Host, on: bool) -> None:
    if on:
        host.shape(THROTTLE_RATE)
    else:
        host.run("tc", "qdisc", "del", "dev", host.dev, "root")


def describe(pipeline: Pipeline) -> dict[str, Any]:
    return {"boards": sorted(pipeline.launches), "vehicle": pipeline.vehicle}
