"""The annotated video: the pipeline's view of each frame, what it made of it, and a top-down inset.

A frame of the video is the camera frame at the pipeline's working size (320x240, resized as the
capture stage does) with the detected lanes in red (the paper's colour), the tracked lanes in green,
the position the car drove on (yellow) and the raw midpoint (orange) against the setpoint (white) and
the true lane centre (cyan) at the ROI's top row, a top-down inset of the floor around the car,
heading up, with its recent path, and under it a band of numbers. ``annotate`` is pure;
``VideoWriter`` is the shell that keeps every ``frame_step``-th frame (at most ``MAX_FPS`` a second)
and encodes it as VP8 in WebM on a thread of its own.

Why this size, rate and codec (one lap of the oval, 2507 frames at 30 fps, measured on this project's
two-core machine): the installed OpenCV cannot write H.264, and its FFmpeg writer fixes the encoder's
settings (a bit rate of 1.5 bits per pixel and frame, a key frame every 12 frames, libvpx's "good"
deadline; OPENCV_FFMPEG_WRITER_OPTIONS does not reach the encoder), so the file follows the pixels
written and the renderer's sensor noise. At 640x480 and 30 fps a lap was 30 MB in mp4v and 130 MB in
VP8 or VP9, which cost 80 and 650 ms of CPU a frame. At 320x296 and 6 fps (every 5th frame) it is
4.8 MB in VP8 for about 18 ms a written frame, 4 ms a simulated one, on the encoder's thread.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import os
import queue
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from .record import FrameRecord
from .texture import RES_M
from .world import World

log = logging.getLogger("sim")

VIDEO_FILE = "video.webm"
VIDEO_CODEC = "VP8 in WebM"
FOURCC = "VP80"
MAX_FPS = 6.0
"""The video keeps every frame_step(fps)-th frame so that it runs at most this many a second (6, the
paper's camera rate: the car moves 8.5 cm between frames)."""
QUEUE_FRAMES = 32
"""Frames that may wait for the encoder; past that the world waits for it."""
RED = (0, 0, 255)
GREEN = (60, 220, 60)
YELLOW = (0, 230, 255)
CYAN = (255, 220, 0)
WHITE = (255, 255, 255)
ORANGE = (0, 140, 255)
GREY = (90, 90, 90)
BAND = 56
"""Rows of the band of numbers under the camera view."""
FONT = cv2.FONT_HERSHEY_PLAIN
FONT_SCALE = 0.8
LINE_PX = 13
INSET = 96
INSET_M_PER_PX = 0.028
"""The inset shows 2.7 m of floor across."""
TRAIL = 600


def frame_step(fps: float) -> int:
    """Keep every n-th frame: 30 fps -> every 5th (6 fps), 10 -> every 2nd (5 fps), 6 -> all."""
    return max(1, math.ceil(fps / MAX_FPS - 1e-9))


def frame_size(work_width: int, work_height: int) -> tuple[int, int]:
    """(width, height) of a video frame: the view at the working size and the band under it."""
    return work_width, work_height + BAND


def _draw_line(image: np.ndarray, line: list[float] | None, top: int, bottom: int,
               colour: tuple[int, int, int], thickness: int) -> None:
    if line is None or line[0] == 0:
        return
    slope, intercept = line
    p = [(int(round((y - intercept) / slope)), int(round(y))) for y in (top, bottom)]
    if all(abs(v) < 10000 for xy in p for v in xy):
        cv2.line(image, p[0], p[1], colour, thickness, cv2.LINE_AA)


def band_lines(record: FrameRecord, track_label: str) -> tuple[list[str], str]:
    """The band's four lines of numbers, and the car's state (shown in colour after the first)."""
    state = "DEPARTED" if record.departed else ("STOP" if not record.motors_on else "drive")
    value = "--" if record.value is None else f"{record.value:02d}"
    return [
        f"{track_label}  frame {record.frame}  ",
        f"t {record.t_s:.1f} s  s {record.s_m:.1f} m  v {record.speed_mps:.2f} m/s",
        f"offset {100 * record.lateral_m:+.1f} cm  heading {record.heading_error_deg:+.1f} deg",
        f"cmd {value} ({record.reason or 'no decision'})  PWM L {record.pwm_left} R {record.pwm_right}",
    ], state


def annotate(image: np.ndarray, record: FrameRecord, *, roi_top: int, work_width: int, setpoint: float,
             track_label: str) -> np.ndarray:
    """The camera frame at the working size with the pipeline's view of it drawn on, over a band of numbers."""
    height = int(round(image.shape[0] * work_width / image.shape[1]))
    view = image if image.shape[1] == work_width else cv2.resize(image, (work_width, height),
                                                                 interpolation=cv2.INTER_AREA)
    out = np.zeros((height + BAND, work_width, 3), np.uint8)
    out[:height] = view if view.ndim == 3 else view[..., None]
    cam = out[:height]
    bottom = height - 1
    y = roi_top
    cv2.line(cam, (0, y), (work_width - 1, y), GREY, 1)
    for line in (record.detected_left, record.detected_right, record.detected_centre):
        _draw_line(cam, line, roi_top, bottom, RED, 2)
    for line in (record.tracked_left, record.tracked_right, record.tracked_centre):
        _draw_line(cam, line, roi_top - 5, bottom, GREEN, 1)
    sx = int(round(setpoint))
    cv2.line(cam, (sx, y - 8), (sx, y + 8), WHITE, 1)
    if record.truth_px is not None:
        cv2.drawMarker(cam, (int(round(record.truth_px)), y), CYAN, cv2.MARKER_TRIANGLE_UP, 8, 1)
    if record.position_raw is not None:
        cv2.circle(cam, (int(round(record.position_raw)), y), 2, ORANGE, -1, cv2.LINE_AA)
    if record.position is not None:
        cv2.circle(cam, (int(round(record.position)), y), 4, YELLOW, 1, cv2.LINE_AA)
    lines, state = band_lines(record, track_label)
    for i, text in enumerate(lines):
        cv2.putText(out, text, (5, height + 14 + LINE_PX * i), FONT, FONT_SCALE, WHITE, 1, cv2.LINE_AA)
    (w, _), _ = cv2.getTextSize(lines[0], FONT, FONT_SCALE, 1)
    colour = RED if record.departed else (ORANGE if state == "STOP" else GREEN)
    cv2.putText(out, state, (5 + w, height + 14), FONT, FONT_SCALE, colour, 1, cv2.LINE_AA)
    return out


HARMLESS = "is not supported with codec id"
"""FFmpeg's writer prints "tag 0x30385056/'VP80' is not supported with codec id 139 and format 'webm /
WebM'" whenever it opens a WebM file (WebM has no table of codec tags) and writes it all the same."""


@contextlib.contextmanager
def _ffmpeg_stderr() -> Iterator[None]:
    """Catch what the C library prints to stderr meanwhile: the harmless tag line goes to the debug log,
    anything else to the log as a warning (a newcomer's first run should not open with a false alarm)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            caught.seek(0)
            for line in caught.read().decode(errors="replace").splitlines():
                if line.strip():
                    log.log(logging.DEBUG if HARMLESS in line else logging.WARNING, "video: %s", line.strip())


def inset_transform(x: float, y: float, psi: float) -> np.ndarray:
    """2x3 affine world (x, y) -> inset pixels: car at (INSET/2, 0.7 INSET), heading up."""
    k = 1.0 / INSET_M_PER_PX
    c, s = math.cos(psi - math.pi / 2), math.sin(psi - math.pi / 2)
    rot = np.array([[c, s], [s, -c]]) * k
    centre = np.array([INSET / 2, 0.7 * INSET])
    return np.column_stack([rot, centre - rot @ np.array([x, y])])


class VideoWriter:
    """Annotates every ``step``-th frame as the run goes and encodes it on a thread of its own.

    The inset reads the world's floor texture, so annotating stays on the caller's (the world's)
    thread; the encoder only gets finished images. ``frames`` counts the frames written.
    """

    def __init__(self, path: Path, fps: float, world: World) -> None:
        self.path = path
        self.world = world
        self.step = frame_step(fps)
        self.fps = fps / self.step
        self.size = frame_size(world.working.width, world.working.height)
        self.trail: collections.deque[tuple[float, float]] = collections.deque(maxlen=TRAIL)
        with _ffmpeg_stderr():
            self._writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*FOURCC), self.fps, self.size)
        if not self._writer.isOpened():
            raise RuntimeError(f"cannot write video {path} (OpenCV without FFmpeg's VP8 encoder?)")
        self.frames = 0
        self._seen = 0
        self.encode_s = 0.0
        """CPU time the encoder thread spent (``time.thread_time``)."""
        self.error: str | None = None
        self._queue: queue.Queue[np.ndarray | None] = queue.Queue(maxsize=QUEUE_FRAMES)
        self._thread = threading.Thread(target=self._encode, name="sim-video", daemon=True)
        self._thread.start()

    def add(self, image: np.ndarray, record: FrameRecord) -> None:
        self.trail.append((record.x, record.y))
        keep = self._seen % self.step == 0
        self._seen += 1
        if not keep:
            return
        world = self.world
        out = annotate(image, record, roi_top=world.params.roi_top, work_width=world.working.width,
                       setpoint=world.working.width / 2, track_label=world.track.name)
        self._inset(out, record)
        self._queue.put(out)
        self.frames += 1

    def _encode(self) -> None:
        while (frame := self._queue.get()) is not None:
            if self.error is not None:
                continue
            t0 = time.thread_time()
            try:
                self._writer.write(frame)
            except cv2.error as error:  # keep draining, so the world never blocks on a full queue
                self.error = str(error)
                log.warning("video %s: %s; the rest of the run is not written", self.path, error)
            self.encode_s += time.thread_time() - t0

    def _inset(self, out: np.ndarray, record: FrameRecord) -> None:
        psi = math.radians(record.psi_deg)
        reach = INSET * INSET_M_PER_PX
        crop, to_world = self.world.texture.region_bgr(record.x - reach, record.y - reach, record.x + reach,
                                                       record.y + reach)
        # Shrink the 4 mm texture to the inset's scale first (area average: the floor's grain does not
        # alias into a shimmer that would cost the encoder), then turn it.
        small = cv2.resize(crop, None, fx=RES_M / INSET_M_PER_PX, fy=RES_M / INSET_M_PER_PX,
                           interpolation=cv2.INTER_AREA)
        to_world = to_world @ np.diag([crop.shape[1] / small.shape[1], crop.shape[0] / small.shape[0], 1.0])
        m = inset_transform(record.x, record.y, psi)
        full = np.vstack([m, [0, 0, 1]]) @ to_world
        view = cv2.warpAffine(small, full[:2], (INSET, INSET), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if len(self.trail) > 1:
            pts = np.array(self.trail) @ m[:, :2].T + m[:, 2]
            cv2.polylines(view, [np.round(pts).astype(np.int32)], False, YELLOW, 1, cv2.LINE_AA)
        body = self.world.params.vehicle
        hw, hl = 0.5 * body.body_width_m, 0.5 * body.body_length_m
        corners = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
        c, s = math.cos(psi), math.sin(psi)
        world_pts = corners @ np.array([[c, s], [-s, c]]) + [record.x, record.y]
        pts = world_pts @ m[:, :2].T + m[:, 2]
        colour = RED if record.departed else GREEN
        cv2.polylines(view, [np.round(pts).astype(np.int32)], True, colour, 1, cv2.LINE_AA)
        x0 = out.shape[1] - INSET - 3
        out[3:3 + INSET, x0:x0 + INSET] = view
        cv2.rectangle(out, (x0 - 1, 2), (x0 + INSET, 3 + INSET), WHITE, 1)

    def close(self) -> None:
        """Encode what is queued, then finish the file."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        self._writer.release()
