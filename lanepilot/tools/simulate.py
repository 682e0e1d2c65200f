"""``lanepilot sim``: drive the simulated car with the whole real pipeline (argument parsing only).

With no flags (what ``./dev run`` runs) it is the demo: one lap of the oval (42.8 m) at 30 fps in
lockstep, about a minute on a two-core machine, with a progress line every 5 s and a video of about
5 MB. ``--full`` drives the track's own laps (the oval's 5), ``--laps N`` N of them; ``--all`` drives
every built-in track in full (``--laps N`` for N laps of each loop).

The work is in ``lanepilot.sim`` (imported when the command runs, so the CLI stays quick to start):
the track, world and closed loop, the runner that starts the stages through the launcher, and the
outputs. Exit code: 0 when every run completed without a lane departure, 3 when a car did not (the
run itself worked), 1 when a run failed (the pipeline did not come up, the world raised), 2 for bad
arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

from lanepilot.base.config import DEFAULT_PRESET, ConfigError, load_config, parse_override

log = logging.getLogger("sim")

DEFAULT_TRACK = "oval"
DEFAULT_LAPS = 1
"""Laps of a loop that ``lanepilot sim --track`` drives unless told otherwise (the demo); ``--full``
and ``--all`` drive a track's own number (an open track is always driven start to end)."""
EXIT_CAR = 3
EXIT_FAILED = 1


def _pid(text: str) -> tuple[float, float, float]:
    try:
        kp, ki, kd = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KP,KI,KD, e.g. 0.6,0,0.05") from None
    return kp, ki, kd


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``lanepilot sim``; sets ``func(args) -> exit code``."""
    p = subparsers.add_parser(
        "sim", help="drive a simulated car around a track with the whole pipeline (default: one lap, ~1 min)",
        description="Closed loop: simulated camera -> capture -> preprocess -> hough -> tracking -> serial (pty) "
                    "-> firmware host build -> simulated car. With no flags: one lap of the oval (42.8 m) at 30 "
                    "fps in lockstep, about a minute, a progress line every 5 s, and a video of about 5 MB "
                    "(video.webm: VP8, 320x296, 6 fps) with the plots and summary in runs/sim/<time>-oval/. "
                    "--full drives every lap of the track (the oval's 5, 214 m).")
    what = p.add_argument_group("what to drive")
    what.add_argument("--track", default=DEFAULT_TRACK, metavar="NAME|FILE",
                      help=f"a built-in track or a .toml/.json track file (default {DEFAULT_TRACK}; --list); the "
                           "pipeline's lanes.model is the track's unless --set or --config gives one")
    what.add_argument("--all", action="store_true",
                      help="every built-in track of one lane model (pair, the ten, unless --set lanes.model=...) "
                           "in full (their own laps; with --laps N, N of each loop), then a table")
    what.add_argument("--list", action="store_true", help="list the built-in tracks and exit")
    what.add_argument("--world", metavar="NAME|FILE",
                      help="the world the track is drawn in: a built-in world or a .toml world file (default: the "
                           "track's own world key, else studio; --list-worlds)")
    what.add_argument("--world-seed", type=int, metavar="N", help="the world's variations (default: its file's seed)")
    what.add_argument("--list-worlds", action="store_true", help="list the built-in worlds and exit")
    laps = what.add_mutually_exclusive_group()
    laps.add_argument("--laps", type=int, metavar="N",
                      help=f"laps of a loop (default {DEFAULT_LAPS}; an open track is driven start to end)")
    laps.add_argument("--full", action="store_true", help="the track's own number of laps (the oval: 5)")
    how = p.add_argument_group("how")
    how.add_argument("--fps", type=float, default=30.0, help="camera frame rate (6 = the paper's Pi 3B; default 30)")
    how.add_argument("--clock", choices=("lockstep", "realtime"), default="lockstep",
                     help="lockstep: deterministic, as fast as the pipeline goes (default); realtime: wall clock")
    how.add_argument("--latency-frames", type=int, default=0, metavar="N",
                     help="lockstep: commands reach the firmware N frames after their frame")
    how.add_argument("--smoothing", choices=("none", "paa", "kalman"), help="which position drives (default: preset)")
    how.add_argument("--no-steer", action="store_true", help="feed the firmware a constant straight-ahead command")
    how.add_argument("--pid", type=_pid, metavar="KP,KI,KD", help="firmware gains for this run (default: built in)")
    how.add_argument("--seed", type=int, default=0, help="sensor and motor noise seed")
    car = p.add_argument_group("camera and car")
    car.add_argument("--camera-model", metavar="NAME|FILE",
                     help="the simulated camera: lens, mount and sensor (default pi-v1; --list-cameras)")
    car.add_argument("--list-cameras", action="store_true", help="list the simulated camera models and exit")
    car.add_argument("--camera-height", type=float, metavar="M", help="camera height above the floor (the model's)")
    car.add_argument("--camera-pitch", type=float, metavar="DEG", help="camera pitch down (the model's)")
    car.add_argument("--mismatch", type=float, metavar="FRACTION", help="right motor faster by this fraction (0.02)")
    car.add_argument("--motor-noise", type=float, metavar="FRACTION", help="wheel speed noise (0.01)")
    out = p.add_argument_group("outputs")
    out.add_argument("--out", type=Path, help="output folder (default runs/sim/<time>-<track>)")
    out.add_argument("--no-video", action="store_true", help="skip the annotated video (video.webm)")
    out.add_argument("--record", type=Path, metavar="FILE", help="record every topic of the run to MCAP (one track)")
    out.add_argument("--record-exclude", metavar="TOPICS", help="record all topics but these, comma-separated")
    out.add_argument("--export-labels", type=Path, metavar="DIR",
                     help="write every N-th frame (at the working size) and its true tape positions to DIR, a "
                          "folder `lanepilot eval DIR` scores (one track; `lanepilot simlabels` makes a data set)")
    out.add_argument("--every", type=int, default=10, metavar="N", help="with --export-labels: every N-th frame (10)")
    pipe = p.add_argument_group("pipeline")
    pipe.add_argument("--config", type=Path, help="TOML config for the pipeline")
    pipe.add_argument("--preset", help="algorithm values (default lanepilot; --preset paper is the paper's pipeline)")
    pipe.add_argument("--camera", help="the detector's camera profile (default: the one the camera model names, "
                                       "else the preset's)")
    pipe.add_argument("--protocol", choices=("framed", "paper"), help="serial wire format")
    pipe.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a config key")
    pipe.add_argument("--router", metavar="ENDPOINT", help="Zenoh router endpoint (default: a free loopback port)")
    pipe.add_argument("--stage-log-level", default="WARNING", help="log level of the stage processes")
    faults = p.add_argument_group("faults and limits")
    faults.add_argument("--stall-serial-at", type=float, metavar="SECONDS",
                        help="freeze the serial stage at this simulated time (the firmware watchdog must stop the car)")
    faults.add_argument("--decision-timeout", type=float, default=2.0, metavar="SECONDS",
                        help="lockstep: give up waiting for a frame's decision after this long")
    p.set_defaults(func=cmd_sim)


def _base_config(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    flags: dict[str, Any] = {}
    if args.smoothing:
        flags.setdefault("tracking", {})["smoothing"] = args.smoothing
    if args.protocol:
        flags.setdefault("serial", {})["protocol"] = args.protocol
    for text in args.set:
        section, key, value = parse_override(text)
        flags.setdefault(section, {})[key] = value
    return load_config(args.config, preset=args.preset, camera=args.camera or _model_profile(args), overrides=flags)


def track_config(args: argparse.Namespace, lane_model: str, track_name: str):  # type: ignore[no-untyped-def]
    """The pipeline's base config for a track painted for ``lane_model``: the user's, with
    ``--set lanes.model=<the track's>`` added unless they chose a model (``simlanes``)."""
    from .simlanes import with_track_lane_model

    return _base_config(argparse.Namespace(**{**vars(args), "set": with_track_lane_model(args, lane_model,
                                                                                         track_name)}))


def _model_profile(args: argparse.Namespace) -> str | None:
    """The detector profile the simulated camera model names, unless the preset is the paper's own pipeline."""
    from lanepilot.sim import camerafile

    if (args.preset or DEFAULT_PRESET) == "paper":
        return None
    profile = camerafile.load(args.camera_model or camerafile.DEFAULT_CAMERA).profile
    return profile or None


def laps_of(args: argparse.Namespace) -> int | None:
    """The laps a run drives: ``--laps N``; None (the track's own) with ``--full`` or ``--all``; else one."""
    if args.laps is not None:
        return int(args.laps)
    return None if args.full or args.all else DEFAULT_LAPS


def _options(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from lanepilot.sim.options import SimOptions
    from lanepilot.sim.world import WorldParams

    params = WorldParams(camera=args.camera_model) if args.camera_model else WorldParams()
    mount = dataclasses.replace(
        params.mount_of(), **{k: v for k, v in (("height_m", args.camera_height), ("pitch_deg", args.camera_pitch))
                         if v is not None})
    vehicle = dataclasses.replace(
        params.vehicle,
        **{k: v for k, v in (("mismatch", args.mismatch), ("noise", args.motor_noise)) if v is not None})
    world = dataclasses.replace(params, mount=mount, vehicle=vehicle, seed=args.seed)
    if args.world is not None or args.world_seed is not None:
        world = dataclasses.replace(world, world=args.world or world.world, world_from_track=args.world is None,
                                    world_seed=args.world_seed)
    try:
        return SimOptions(fps=args.fps, clock=args.clock, latency_frames=args.latency_frames, no_steer=args.no_steer,
                          laps=laps_of(args), world=world, pid=args.pid, decision_timeout_s=args.decision_timeout,
                          video=not args.no_video, stall_serial_at_s=args.stall_serial_at)
    except ValueError as error:
        raise ConfigError(str(error)) from None


def cmd_sim(args: argparse.Namespace) -> int:
    from lanepilot.sim import camerafile, worldfile
    from lanepilot.sim.trackfile import TrackError, builtin_tracks, load_track

    from .simlanes import all_lane_model

    try:
        if args.list_cameras:
            for name in camerafile.names():
                model = camerafile.load(name)
                log.info("%-10s %-40s profile %s", name, model.title, model.profile or "-")
            return 0
        if args.camera_model is not None:
            camerafile.load(args.camera_model)
    except camerafile.CameraFileError as error:
        raise ConfigError(str(error)) from None
    try:
        if args.list_worlds:
            for name in worldfile.names():
                log.info("%-10s %s", name, worldfile.load(name).title)
            return 0
        if args.world is not None:
            worldfile.load(args.world)
    except worldfile.WorldError as error:
        raise ConfigError(str(error)) from None
    try:
        if args.list:
            for track in builtin_tracks(None):
                log.info("%-14s %-11s %6.0f m  %s: %s", track.name, track.lane_model, track.length_m, track.title,
                         ", ".join(track.conditions()))
            return 0
        tracks = builtin_tracks(all_lane_model(args)) if args.all else [load_track(args.track)]
    except TrackError as error:
        raise ConfigError(str(error)) from None
    if not tracks:
        raise ConfigError(f"--all: no built-in track is painted for lane model {all_lane_model(args)!r}")
    base = track_config(args, tracks[0].lane_model, "all" if args.all else tracks[0].name)
    options = _options(args)
    if options.pid is not None and base.serial.protocol != "framed":
        raise ConfigError("--pid sets the gains with the firmware's config frames, which need the framed protocol")
    os.environ["LANEPILOT_LOG"] = args.stage_log_level
    label = "all" if args.all else tracks[0].name
    out = args.out or Path("runs") / "sim" / f"{time.strftime('%Y%m%d-%H%M%S')}-{label}"
    if args.record and args.all:
        raise ConfigError("--record records one run; give --track instead of --all")
    if args.export_labels and args.all:
        raise ConfigError("--export-labels exports one run; give --track, or make a data set with lanepilot simlabels")
    if args.all:
        from lanepilot.tools.simbatch import run_all, table

        summaries = run_all(tracks, options, base, out, router=args.router)
        for line in table(summaries).splitlines():
            log.info("%s", line)
        log.info("outputs in %s", out)
        return _exit_code(summaries)
    from lanepilot.launch.simrun import run_track
    from lanepilot.sim.report import summary_text
    from lanepilot.tools.labelwriter import DriveExporter
    from lanepilot.tools.linewriter import DriveLineExporter

    exporter: DriveExporter | DriveLineExporter | None = None
    if args.export_labels:
        exporter = DriveExporter(args.export_labels, args.every, {"fps": args.fps, "clock": args.clock})
        if tracks[0].markings:
            exporter = DriveLineExporter(exporter)
    try:
        result = run_track(tracks[0], options, base, out, router=args.router, record=args.record,
                           record_exclude=args.record_exclude, on_render=exporter)
    finally:
        if exporter is not None:
            exporter.close()
    for line in summary_text(result.summary).splitlines():
        log.info("%s", line)
    log.info("outputs in %s", out)
    return _exit_code([result.summary])


def _exit_code(summaries: list[dict[str, Any]]) -> int:
    if any(s["end"] in ("error", "interrupted") or s["end"].startswith(("pipeline", "never")) for s in summaries):
        return EXIT_FAILED
    if all(s["completed"] and not s["departures"] for s in summaries):
        return 0
    return EXIT_CAR


def main(argv: list[str] | None = None) -> int:
    """``python -m lanepilot.tools.simulate``: the same command without the main CLI."""
    from lanepilot.base.lifecycle import setup_logging

    parser = argparse.ArgumentParser(prog="lanepilot")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sim", *(argv if argv is not None else sys.argv[1:])])
    setup_logging("lanepilot")
    try:
        return int(args.func(args))
    except ConfigError as error:
        log.error("%s", error)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
