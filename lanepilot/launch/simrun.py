"""One simulator run: the real pipeline started by the launcher, the world in a thread beside it.

The launcher starts the hub and the five stages as fresh processes (never forks of this one, which
holds Zenoh sessions), with the capture stage's ``sim`` source and the serial stage on the world's
pty, and supervises them from the main thread (it owns the signals). The world's loop (``loop.py``)
runs in a second thread and sets the launcher's stop flag when the run is over; Ctrl-C sets the same
flag and ends both. Then the outputs are written (``report.py``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import socket
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lanepilot.base.config import AppConfig
from lanepilot.launch.launcher import Launcher, run_dir
from lanepilot.launch.recorder import recording_of
from lanepilot.sim.firmware import Firmware, host_library
from lanepilot.sim.lanewidth import centre_edge_lane_range
from lanepilot.sim.loop import Outcome, RenderHook, SimShell
from lanepilot.sim.options import LOCKSTEP_KEEPALIVE_MS, SimOptions
from lanepilot.sim.pty import WorldPty
from lanepilot.sim.report import write_outputs
from lanepilot.sim.simbus import SimBus
from lanepilot.sim.track import Track
from lanepilot.sim.video import VIDEO_CODEC, VIDEO_FILE, VideoWriter
from lanepilot.sim.world import World
from lanepilot.stages.preprocess.core import roi_top_row

log = logging.getLogger("sim")


@dataclass
class RunResult:
    track: Track
    options: SimOptions
    outcome: Outcome
    summary: dict[str, Any]
    out_dir: Path | None
    launcher_exit: int


def free_endpoint() -> str:
    """A loopback endpoint nobody listens on, so runs (and tests) never share a router."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def with_laps(track: Track, laps: int | None) -> Track:
    if laps is None or not track.closed:
        return track
    return dataclasses.replace(track, laps=laps)


def pipeline_config(base: AppConfig, options: SimOptions, port: Path, router: str | None) -> AppConfig:
    """The pipeline's config for a run: capture from the simulator, serial on the world's pty, armed."""
    serial = dataclasses.replace(
        base.serial, port=str(port), armed=True, ready_timeout_s=0.0,
        keepalive_ms=LOCKSTEP_KEEPALIVE_MS if options.clock == "lockstep" else base.serial.keepalive_ms)
    capture = dataclasses.replace(base.capture, source="sim", fps=options.fps, max_frames=0)
    bus = dataclasses.replace(base.bus, router_endpoint=router or free_endpoint())
    return dataclasses.replace(base, capture=capture, serial=serial, bus=bus)


def run_track(track: Track, options: SimOptions, base: AppConfig, out_dir: Path | None, *,
              router: str | None = None, record: Path | None = None, record_exclude: str | None = None,
              on_render: RenderHook | None = None) -> RunResult:
    """Drive ``track`` once with the whole pipeline; writes the outputs to ``out_dir`` (if given) and,
    with ``record``, every topic of the run to that MCAP file (a replay reference from the simulator);
    ``on_render`` sees every frame as it is rendered (the label exporter)."""
    track = with_laps(track, options.laps)
    if base.lanes.model != track.lane_model:
        log.warning("%s is painted for lane model %r, the pipeline runs %r: expect departures", track.name,
                    track.lane_model, base.lanes.model)
    base = _with_track_lane_width(track, options, base)
    lib = host_library()
    link = run_dir(base.vehicle) / f"sim-uart-{os.getpid()}"
    config = pipeline_config(base, options, link, router)
    firmware = Firmware(lib, config.serial.protocol, options.pid)
    world = World(track, dataclasses.replace(options.world, roi_top=_roi_top(config)), firmware)
    pty = WorldPty(link)
    video = None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        if options.video:
            video = VideoWriter(out_dir / VIDEO_FILE, options.fps, world)
    launcher = Launcher(config, status=False, companions=frozenset({"recorder"} if record else ()))

    def serial_pid() -> int | None:
        for managed in launcher.stages:
            if managed.spec.name == "serial" and managed.proc is not None and managed.proc.poll() is None:
                return managed.proc.pid
        return None

    shell = SimShell(world, pty, lambda: SimBus(config), options, protocol=config.serial.protocol,
                     car_keepalive_ms=base.serial.keepalive_ms, serial_pid=serial_pid,
                     stop=launcher.stop_flag.event, sink=video.add if video is not None else None, label=track.name,
                     on_render=on_render)
    thread = threading.Thread(target=shell.run, name="sim-world", daemon=True)
    thread.start()
    try:
        with recording_of(config, record, record_exclude) if record else contextlib.nullcontext():
            code = launcher.run()
    finally:
        launcher.stop_flag.set()
        thread.join()
        pty.close()
        if video is not None:
            video.close()
    if code and shell.outcome.end in ("running", "interrupted", "pipeline did not come up"):
        shell.outcome.end = f"pipeline failed (launcher exit {code})"
    if video is not None and video.frames:
        log.info("%s: %d frames at %g fps, %.1f MB (%s; the encoder took %.1f ms of CPU a frame)", video.path,
                 video.frames, video.fps, video.path.stat().st_size / 1e6, VIDEO_CODEC,
                 1000 * video.encode_s / video.frames)
    counters = firmware.counters()
    firmware.close()
    summary = write_outputs(out_dir, track, options, config, shell.outcome, world, counters)
    return RunResult(track, options, shell.outcome, summary, out_dir, code)


def _with_track_lane_width(track: Track, options: SimOptions, base: AppConfig) -> AppConfig:
    """A centre+edge road's lane width, measured on its geometry as calibration would (``sim.lanewidth``)."""
    lane = centre_edge_lane_range(track, options.world)
    if lane is None or base.lanes.model != "centre+edge":
        return base
    log.info("%s: lane width %.3f-%.3f of the width at the bottom row, measured on the track (the camera "
             "profile's %.3f-%.3f is a pair of tapes')", track.name, *lane, *base.hough.lane_width_range)
    return dataclasses.replace(base, hough=dataclasses.replace(base.hough, lane_width_range=lane))


def _roi_top(config: AppConfig) -> int:
    return roi_top_row(config.capture.height, config.preprocess)
