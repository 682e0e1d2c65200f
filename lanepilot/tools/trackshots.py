"""``python -m lanepilot.tools.trackshots``: one camera frame of each centre-line track, with its labels.

What a car on a centre-line track sees (``docs/worlds/track-<name>.png``): the frame as the capture
stage gets it (320x240, through the run's camera model, in the track's own world), and beside it the
same frame with the single-line labels (``lanepilot.sim.linelabels``: the centre line red, the edge
line magenta) the exporters write for it, so a reader can check the labels sit on the paint.

``--lines``: the Duckietown road's line colours in the real frames and in the simulated ones
(``docs/worlds/duckietown-lines.md``), measured with the same masks on both (``line_colours``), for
sim/README.md's account of how the ``duckietown`` world was matched.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import cv2
import numpy as np

log = logging.getLogger("worldshots")

POSE = (3.0, 0.02, 2.0)
"""(s metres along the track, lateral offset m, heading error degrees) of the frame."""
COLOURS = {"centre": (0, 0, 255), "edge": (255, 0, 255)}
BELOW = 0.55
"""Lines are measured below this share of the height (the floor, under every camera's horizon)."""


def line_colours(image: np.ndarray) -> dict[str, tuple[float, float, float] | None]:
    """Median HSV (degrees, %, %) of a 320x240 frame's yellow paint (hue 30-80 degrees, saturation over
    51 %, value over 39 %) and white paint (saturation under 20 %, value over 59 %) below ``BELOW``."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)[int(BELOW * image.shape[0]):].reshape(-1, 3)
    h, sat, val = hsv[:, 0], hsv[:, 1], hsv[:, 2]
    masks = {"yellow": (h > 15) & (h < 40) & (sat > 130) & (val > 100), "white": (sat < 50) & (val > 150)}
    out: dict[str, tuple[float, float, float] | None] = {}
    for name, mask in masks.items():
        if mask.sum() < 20:
            out[name] = None
            continue
        m = np.median(hsv[mask], axis=0)
        out[name] = (2.0 * float(m[0]), 100.0 * float(m[1]) / 255, 100.0 * float(m[2]) / 255)
    return out


def lines_table(data: Path) -> str:
    """The Duckietown frames' and the simulated road's line colours, one row a frame (markdown)."""
    from lanepilot.sim import worldfile

    from .worldshots import POSES, Shooter, fit, reference_frames

    rows = []
    for path in reference_frames(data, worldfile.load("duckietown").reference):
        image = cv2.imread(str(path))
        if image is not None:
            rows.append((f"real: {path.name}", line_colours(fit(image))))
    shooter = Shooter("duckietown", "wide-low", None)
    for k, pose in enumerate(POSES):
        rows.append((f"sim: duckietown at {pose[0]:g} m (wide-low)", line_colours(shooter.frame(k, *pose)[0])))

    def cell(v: tuple[float, float, float] | None) -> str:
        return "-" if v is None else f"{v[0]:.0f}, {v[1]:.0f}, {v[2]:.0f}"

    lines = ["| frame | yellow HSV (deg, %, %) | white HSV (deg, %, %) |", "|---|---|---|"]
    lines += [f"| {name} | {cell(c['yellow'])} | {cell(c['white'])} |" for name, c in rows]
    return "\n".join(lines)


def shot(name: str, camera: str, pose: tuple[float, float, float] = POSE) -> np.ndarray:
    """The frame of track ``name`` at ``pose`` (320x240) beside it with its labels, captioned."""
    from lanepilot.sim.labels import place
    from lanepilot.sim.linelabels import frame_labels
    from lanepilot.sim.trackfile import load_track
    from lanepilot.sim.world import World, WorldParams
    from lanepilot.stages.capture.source import resize_to

    world = World(load_track(name), WorldParams(camera=camera), None)
    place(world, *pose)
    k = world.working
    frame = resize_to(world.render(0), k.width, k.height)
    marked = frame.copy()
    for role, points in frame_labels(world).items():
        for x, y in points:
            cv2.circle(marked, (int(round(x)), int(round(y))), 2, COLOURS[role], -1, cv2.LINE_AA)
    caption = f"{name} ({world.scenery.name}, {camera}) at {pose[0]:g} m"
    return np.hstack([_caption(frame, caption), _caption(marked, "with its line labels")])


def _caption(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 16), (0, 0, 0), -1)
    cv2.putText(out, text, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def main(argv: list[str] | None = None) -> int:
    from lanepilot.base.lifecycle import setup_logging
    from lanepilot.sim.trackfile import builtin_tracks

    parser = argparse.ArgumentParser(prog="python -m lanepilot.tools.trackshots", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs") / "worlds", help="output folder (docs/worlds)")
    parser.add_argument("--camera", default="pi-v1", help="camera model of sim/cameras (pi-v1, lanepilot sim's)")
    parser.add_argument("--tracks", help="comma-separated tracks (default: every built-in centre-line track)")
    parser.add_argument("--lines", action="store_true", help="also measure the Duckietown line colours, real and sim")
    parser.add_argument("--data", type=Path, default=Path("..") / "shared" / "data" / "lanes",
                        help="shared lane data, for --lines (../shared/data/lanes)")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    setup_logging("lanepilot")
    if args.lines:
        if not args.data.is_dir():
            log.error("%s: no lane data folder (give --data)", args.data)
            return 2
        table = lines_table(args.data)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "duckietown-lines.md").write_text(
            "# The Duckietown road's line colours, real and simulated\n\nWritten by `python -m "
            f"lanepilot.tools.trackshots --lines`; sim/README.md (Worlds) says how it was used.\n\n{table}\n")
        for line in table.splitlines():
            log.info("%s", line)
    names = (args.tracks.split(",") if args.tracks else
             [t.name for t in builtin_tracks(None) if t.lane_model != "pair"])
    args.out.mkdir(parents=True, exist_ok=True)
    for name in names:
        path = args.out / f"track-{name}.png"
        cv2.imwrite(str(path), shot(name, args.camera))
        log.info("%s", path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
