"""``lanepilot calibrate``: the command line over ``calibrate``, whose fitting needs OpenCV and numpy.

Apart so that building ``lanepilot``'s argument parser, which every ``lanepilot run`` does, loads
neither: they are imported when the command runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from lanepilot.base.config import ConfigError


def cmd_calibrate(args: argparse.Namespace) -> int:
    import cv2

    from lanepilot.base.options import config_from_args
    from lanepilot.tools.calibrate import calibrate_images, collect, overlay, toml_profile
    from lanepilot.tools.centrecalib import fit_centre
    from lanepilot.tools.params import save

    config = config_from_args(args)
    segments, images = collect(config, args.image, args.samples)
    image = images[-1]
    result, segments = calibrate_images(config, images, segments, car=args.car, margin=args.margin,
                                        auto_features=args.features == "auto")
    if config.lanes.model == "centre":
        result = dataclasses.replace(result, centre=fit_centre(config, images))
    cv2.imwrite(str(args.out), overlay(image, segments, result, config))
    sys.stdout.write(
        f"{len(segments)} segments ({result.n_left} left, {result.n_right} right) on {args.image}\n"
        f"hough.left_band_deg = {list(result.left_band_deg)}   (now {list(config.hough.left_band_deg)})\n"
        f"hough.right_band_deg = {list(result.right_band_deg)}   (now {list(config.hough.right_band_deg)})\n"
        f"preprocess.roi_top_fraction = {result.roi_top_fraction}   (now {config.preprocess.roi_top_fraction})"
        f"{f'; vanishing point at {result.vanishing_point}' if result.vanishing_point else ''}\n"
        f"overlay written to {args.out}\n")
    if result.fit is not None:
        fit = result.fit
        tape = "not seen whole" if fit.tape_width_px is None else f"{fit.tape_width_px:.1f} px"
        sys.stdout.write(
            f"camera, over {fit.frames_used} of {fit.frames} frames: horizon at row {fit.horizon_row:.1f} "
            f"({fit.horizon_row / (fit.height - 1):.3f} of the height), lane {fit.lane_width_px:.1f} px "
            f"({fit.lane_width_px / fit.width:.3f} of the width) and tape {tape} at the bottom row"
            + (f"; features {result.features}" if result.features else "") + "\n")
    if config.lanes.model == "centre":
        centre = result.centre
        sys.stdout.write(
            "note: the centre line was found in fewer than half the frames: no centre_offset measured\n"
            if centre is None else
            f"lanes.centre_offset = {centre.centre_offset}   (now {config.lanes.centre_offset}; the line found in "
            f"{centre.frames_used} of {centre.frames} frames, spread {centre.spread:.3f} of the width)\n")
    for note in result.notes:
        sys.stdout.write(f"note: {note}\n")
    if args.write_profile is not None:
        args.write_profile.write_text(toml_profile(result, config, args.image))
        sys.stdout.write(f"camera profile written to {args.write_profile} (use --camera {args.write_profile})\n")
    if args.save:
        if args.config is None:
            raise ConfigError("--save writes into the --config file; give one")
        save(args.config, result.profile(config))
        sys.stdout.write(f"saved into {args.config}\n")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from lanepilot.base.options import add_config_flags

    cal = sub.add_parser("calibrate", help="overlay the ROI and angle bands on a real frame and suggest better ones")
    cal.add_argument("image", help="an image, a video, camera:N, picamera or synthetic")
    add_config_flags(cal)
    cal.add_argument("--out", type=Path, default=Path("calibration.png"), help="overlay PNG to write")
    cal.add_argument("--samples", type=int, default=10, help="frames of a video or camera to collect segments from")
    cal.add_argument("--margin", type=float, default=5.0, help="degrees added on each side of a band")
    cal.add_argument("--features", choices=("auto", "config"), default="auto",
                     help="auto: try tape lighter, darker or another colour than the floor, and contrast (any "
                     "tape on any floor, preferred when it does as well), and keep the map that finds the "
                     "straight's lines best; config: the preset's and camera profile's")
    cal.add_argument("--car", action="store_true",
                     help="a small car's camera over a taped track with tight turns (wide bands, curves)")
    cal.add_argument("--write-profile", type=Path, metavar="FILE.toml", help="save the result as a camera profile")
    cal.add_argument("--save", action="store_true", help="write the result into the --config file")
    cal.set_defaults(func=cmd_calibrate)
