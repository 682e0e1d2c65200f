"""The video mode of ``lanepilot eval``: unlabelled real video, measured by what can be told without labels.

Raw detections only, before tracking, as the car's steering would first see them: a frame counts as
a both-lane frame when both lanes are detected and their width at the bottom row lies in the camera
profile's lane-width range (the same check for every preset, so the paper's averaging is held to it
too). The position is the lanes' midpoint at the ROI's top row, the paper's; its jitter is the change
from one both-lane frame to the next, in % of the width. The longest run of frames without a
both-lane detection is what tracking would have to bridge (it stops the car after 8).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from lanepilot.base.config import AppConfig, ConfigError
from lanepilot.stages.capture.files import VideoSource
from lanepilot.stages.capture.source import SourceError, resize_to

from .detector import Detection, Detector
from .runner import Progress

__all__ = ["VideoSummary", "lane_width_ok", "run_videos", "summarize_video"]

log = logging.getLogger(__name__)

DEFAULT_CAMERA = "dashcam"
_FOURCC = "mp4v"


@dataclass(frozen=True)
class VideoSummary:
    """One video's figures."""

    name: str
    frames: int
    both: int
    jitter_mean_pct: float | None
    jitter_p90_pct: float | None
    longest_lost: int
    ms_per_frame: float

    @property
    def both_rate(self) -> float:
        return self.both / self.frames if self.frames else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "video": self.name,
            "frames": self.frames,
            "both_lanes": self.both,
            "both_rate": self.both_rate,
            "jitter_mean_pct": self.jitter_mean_pct,
            "jitter_p90_pct": self.jitter_p90_pct,
            "longest_lost_run": self.longest_lost,
            "ms_per_frame": self.ms_per_frame,
        }


def lane_width_ok(detection: Detection, width_range: tuple[float, float]) -> bool:
    """Both lanes found, on their own sides, and as far apart at the bottom row as a lane is."""
    if detection.left is None or detection.right is None:
        return False
    w, h = detection.work_size
    bottom = h - 1
    lane = detection.right.x_at(bottom) - detection.left.x_at(bottom)
    return bool(np.isfinite(lane) and width_range[0] * w <= lane <= width_range[1] * w)


def summarize_video(
    name: str, ok: list[bool], positions: list[float | None], ms: list[float], width: int
) -> VideoSummary:
    """Figures from per-frame outcomes: both-lane flags, positions (px, None when not both) and times."""
    longest = run = 0
    for flag in ok:
        run = 0 if flag else run + 1
        longest = max(longest, run)
    steps = [
        abs(b - a) * 100.0 / width
        for a, b in zip(positions, positions[1:], strict=False)
        if a is not None and b is not None
    ]
    return VideoSummary(
        name=name,
        frames=len(ok),
        both=sum(ok),
        jitter_mean_pct=float(np.mean(steps)) if steps else None,
        jitter_p90_pct=float(np.percentile(steps, 90)) if steps else None,
        longest_lost=longest,
        ms_per_frame=float(np.mean(ms)) if ms else 0.0,
    )


def _annotate(frame: np.ndarray, detection: Detection, ok: bool, top: int) -> np.ndarray:
    out = frame.copy()
    h = out.shape[0]
    for line in (detection.left, detection.right):
        if line is None or line.slope == 0:
            continue
        p0 = (int(round(line.x_at(top))), top)
        p1 = (int(round(line.x_at(h - 1))), h - 1)
        cv2.line(out, p0, p1, (0, 0, 255) if ok else (0, 160, 255), 2, cv2.LINE_AA)
    if ok and detection.left is not None and detection.right is not None:
        centre = int(round(0.5 * (detection.left.x_at(top) + detection.right.x_at(top))))
        cv2.circle(out, (centre, top), 4, (0, 255, 0), -1)
    cv2.putText(out, "both" if ok else "lost", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
    return out


def _one_video(spec: str, config: AppConfig, out: Path) -> tuple[VideoSummary, list[dict[str, Any]]]:
    parts = [p for p in spec.split(",") if p]
    try:
        source = VideoSource(parts)
    except SourceError as error:
        raise ConfigError(str(error)) from None
    detector = Detector(config)
    width, height = detector.size
    top = detector.roi_top()
    name = Path(parts[0]).stem
    writer = cv2.VideoWriter(
        str(out / f"{name}_annotated.mp4"), cv2.VideoWriter_fourcc(*_FOURCC), source.nominal_fps or 25.0,
        (width, height),
    )
    ok_flags: list[bool] = []
    positions: list[float | None] = []
    times: list[float] = []
    records: list[dict[str, Any]] = []
    progress = Progress(total=0)
    with source:
        for frame in source:
            detection = detector(frame.image)
            ok = lane_width_ok(detection, config.hough.lane_width_range)
            position = None
            if ok and detection.left is not None and detection.right is not None:
                position = 0.5 * (detection.left.x_at(top) + detection.right.x_at(top))
            ok_flags.append(ok)
            positions.append(position)
            times.append(detection.ms)
            records.append({"frame": len(records), "both": ok, "position_px": position, "ms": round(detection.ms, 3)})
            writer.write(_annotate(resize_to(frame.image, width, height), detection, ok, top))
            progress.total = len(records)
            progress.step(name)
    writer.release()
    return summarize_video(name, ok_flags, positions, times, width), records


def format_video_table(summaries: list[VideoSummary]) -> str:
    header = ("video", "frames", "both lanes", "jitter mean %", "jitter p90 %", "longest lost", "ms/frame")
    rows = [header]
    for s in summaries:
        rows.append(
            (
                s.name,
                str(s.frames),
                f"{100 * s.both_rate:.1f}% {s.both}/{s.frames}",
                "-" if s.jitter_mean_pct is None else f"{s.jitter_mean_pct:.2f}",
                "-" if s.jitter_p90_pct is None else f"{s.jitter_p90_pct:.2f}",
                str(s.longest_lost),
                f"{s.ms_per_frame:.2f}",
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def run_videos(args: argparse.Namespace, config_for: Callable[[argparse.Namespace, str], AppConfig]) -> int:
    camera = DEFAULT_CAMERA if args.camera == "auto" else args.camera
    config = config_for(args, camera)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    summaries = []
    data: dict[str, Any] = {"preset": args.preset, "camera": camera, "videos": []}
    for spec in args.video:
        summary, records = _one_video(spec, config, out)
        summaries.append(summary)
        data["videos"].append({**summary.as_dict(), "files": spec.split(","), "frames_detail": records})
    table = format_video_table(summaries)
    sys.stdout.write(f"preset {args.preset}, camera {camera}, raw detections with the lane-width check\n{table}\n")
    (out / "video.json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    (out / "video_table.txt").write_text(table + "\n", encoding="utf-8")
    log.info("wrote %s (video.json, video_table.txt, *_annotated.mp4)", out)
    return 0
