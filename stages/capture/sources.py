"""Frame sources for the capture stage, plus the two small helpers its shell needs.

Sources only decode: they hand out BGR uint8 frames at their native size. Resizing to the working size
and pacing are the shell's job, because both come from config; `resize_to` and `Pacer` are here so the
shell stays thin and both are testable without a clock.

A source that cannot be opened raises `SourceError` with one human-readable line; the shell prints it and
exits non-zero, so users never see a traceback for a missing camera or a typo in a path.
"""

from __future__ import annotations

import contextlib
import glob
import logging
import math
import os
import re
import sys
from abc import ABC, abstractmethod
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import cv2
import numpy as np

log = logging.getLogger(__name__)

IMAGE_EXTENSIONS: tuple[str, ...] = (".jpg", ".jpeg", ".png", ".bmp")
VIDEO_EXTENSIONS: tuple[str, ...] = (
    ".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".mjpg", ".mjpeg", ".h264",
)
# The Pi Camera 1.3 mode the paper used; cameras are asked for it unless told otherwise.
DEFAULT_CAMERA_SIZE: tuple[int, int] = (640, 480)
# A camera read can fail once transiently (USB hiccup); this many in a row means it is gone.
CAMERA_READ_ATTEMPTS = 3

SPEC_HELP = (
    "expected synthetic[:SEED], picamera, camera:N, a video file (or comma-separated parts), "
    "an image folder or a glob, or memory[:SPEC] (preloaded)"
)


@dataclass
class SourceFrame:
    """One decoded frame and what the source knows about it.

    `truth_center` is the true lane centre as a fraction of the width at the row `truth_row_fraction` of
    the height (only synthetic sources know it), so tests can score the pipeline end to end.
    `source_time_ns` is the source's own stamp (picamera2 SensorTimestamp); None when it has none, and
    then the shell stamps the capture time itself.
    """

    image: np.ndarray
    truth_center: float | None = None
    truth_row_fraction: float | None = None
    source_time_ns: int | None = None


class SourceError(Exception):
    """A source cannot be opened or has failed; the message is one line meant for the user."""


class FrameSource(ABC):
    """What the capture shell reads from: `read()` until None, then `close()`.

    `nominal_fps` is the source's own rate (video FPS, camera FPS, synthetic rate), or None when it has
    none (image folders), in which case the shell falls back to its configured rate.
    """

    nominal_fps: float | None = None
    description: str = "source"

    @abstractmethod
    def read(self) -> SourceFrame | None:
        """The next frame, or None at the end of the input. May raise SourceError if the device fails."""

    @abstractmethod
    def close(self) -> None:
        """Release the device or file; safe to call twice."""

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __iter__(self) -> Iterator[SourceFrame]:
        while (frame := self.read()) is not None:
            yield frame


@contextlib.contextmanager
def _quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's own stderr warnings while probing, since we report failures as one line."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


def _natural_key(path: str) -> list[Any]:
    """Sort key so frame2.png comes before frame10.png (plain sorting would put it after)."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path)]


def _has_ext(path: str, extensions: Sequence[str]) -> bool:
    return os.path.splitext(path)[1].lower() in extensions


def _valid_fps(value: float) -> float | None:
    """OpenCV reports 0 or NaN when a container or device does not know its rate."""
    return float(value) if math.isfinite(value) and 0.0 < value < 1000.0 else None


class VideoSource(FrameSource):
    """One video file, or several parts read back to back (e.g. solidYellowLeft_part00..02.mp4)."""

    def __init__(self, paths: Sequence[str], *, loop: bool = False, fps: float | None = None) -> None:
        if not paths:
            raise SourceError("no video file given")
        self._paths = [str(p) for p in paths]
        self._loop = loop
        native_fps: float | None = None
        # Probe every part now, so a bad third part fails at start-up rather than minutes into a run.
        for i, path in enumerate(self._paths):
            cap = self._open(path)
            try:
                if i == 0:
                    native_fps = _valid_fps(cap.get(cv2.CAP_PROP_FPS))
                ok, _ = cap.read()
            finally:
                cap.release()
            if not ok:
                raise SourceError(f"video file has no readable frames: {path}")
        self.nominal_fps = fps or native_fps
        self.description = "video " + ",".join(self._paths)
        self._part = 0
        self._frames_this_pass = 0
        self._cap: cv2.VideoCapture | None = self._open(self._paths[0])

    @staticmethod
    def _open(path: str) -> cv2.VideoCapture:
        if not os.path.isfile(path):
            raise SourceError(f"video file not found: {path}")
        with _quiet_opencv():
            cap = cv2.VideoCapture(path)
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"cannot open video file: {path} (not a video, or a codec this OpenCV lacks)")
        return cap

    def read(self) -> SourceFrame | None:
        while self._cap is not None:
            ok, image = self._cap.read()
            if ok and image is not None:
                self._frames_this_pass += 1
                return SourceFrame(image=image)
            self._cap.release()
            self._cap = None
            nxt = self._part + 1
            if nxt >= len(self._paths):
                if not self._loop or self._frames_this_pass == 0:
                    return None
                log.debug("video: looping back to %s", self._paths[0])
                nxt = 0
                self._frames_this_pass = 0
            self._part = nxt
            self._cap = self._open(self._paths[nxt])
        return None

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


class ImageSource(FrameSource):
    """A sorted list of still images (a folder or a glob); unreadable files are skipped with a warning."""

    def __init__(self, paths: Sequence[str], *, loop: bool = False, fps: float | None = None) -> None:
        if not paths:
            raise SourceError("no images given")
        self._paths = [str(p) for p in paths]
        self._loop = loop
        self._next = 0
        self._read_this_pass = 0
        self._closed = False
        self.nominal_fps = fps
        self.description = f"{len(self._paths)} images from {os.path.dirname(self._paths[0]) or '.'}"

    def read(self) -> SourceFrame | None:
        while not self._closed:
            if self._next >= len(self._paths):
                if not self._loop or self._read_this_pass == 0:
                    return None
                self._next = 0
                self._read_this_pass = 0
            path = self._paths[self._next]
            self._next += 1
            image = cv2.imread(path, cv2.IMREAD_COLOR)
            if image is None:
                log.warning("skipping unreadable image: %s", path)
                continue
            self._read_this_pass += 1
            return SourceFrame(image=image)
        return None

    def close(self) -> None:
        self._closed = True


class CameraSource(FrameSource):
    """A V4L2/USB camera through cv2.VideoCapture(index)."""

    def __init__(
        self, index: int, *, size: tuple[int, int] = DEFAULT_CAMERA_SIZE, fps: float | None = None
    ) -> None:
        device = f"/dev/video{index}"
        if sys.platform.startswith("linux") and not os.path.exists(device):
            raise SourceError(f"camera {index} not found: {device} does not exist")
        backend = cv2.CAP_V4L2 if sys.platform.startswith("linux") else cv2.CAP_ANY
        with _quiet_opencv():
            cap = cv2.VideoCapture(index, backend)
            if cap.isOpened():
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
                if fps:
                    cap.set(cv2.CAP_PROP_FPS, fps)
                ok, first = cap.read()
            else:
                ok, first = False, None
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"camera {index} did not open ({device} busy or not a capture device?)")
        if not ok or first is None:
            cap.release()
            raise SourceError(f"camera {index} opened but returned no frame")
        self._index = index
        self._cap: cv2.VideoCapture | None = cap
        self._pending: np.ndarray | None = first
        self.nominal_fps = _valid_fps(cap.get(cv2.CAP_PROP_FPS)) or fps
        self.description = f"camera {index} ({first.shape[1]}x{first.shape[0]})"

    def read(self) -> SourceFrame | None:
        if self._cap is None:
            return None
        if self._pending is not None:
            image, self._pending = self._pending, None
            return SourceFrame(image=image)
        for _ in range(CAMERA_READ_ATTEMPTS):
            ok, image = self._cap.read()
            if ok and image is not None:
                return SourceFrame(image=image)
        raise SourceError(f"camera {self._index} stopped delivering frames")

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


class PiCameraSource(FrameSource):
    """The Raspberry Pi camera through picamera2, stamped with the sensor's own timestamp.

    picamera2's "RGB888" format is laid out [B, G, R] per pixel, which is already OpenCV's order, so no
    conversion is needed; `swap_rb` exists for the platforms reported to deliver the other order.
    """

    def __init__(
        self,
        *,
        size: tuple[int, int] = DEFAULT_CAMERA_SIZE,
        fps: float | None = None,
        swap_rb: bool = False,
    ) -> None:
        try:
            from picamera2 import Picamera2  # type: ignore[import-not-found]
        except ImportError:
            raise SourceError(
                "picamera2 is not installed (on a Raspberry Pi: sudo apt install python3-picamera2, "
                "and make the venv with --system-site-packages)"
            ) from None
        self._size = size
        self._swap_rb = swap_rb
        self._cam: Any = None
        try:
            self._cam = Picamera2()
            controls = {"FrameRate": float(fps)} if fps else {}
            config = self._cam.create_video_configuration(
                main={"size": tuple(size), "format": "RGB888"}, controls=controls
            )
            self._cam.configure(config)
            self._cam.start()
        except Exception as exc:  # picamera2 raises IndexError, RuntimeError, ... for a missing camera
            self.close()
            raise SourceError(
                f"Raspberry Pi camera did not start ({type(exc).__name__}: {exc}); is it connected?"
            ) from None
        self.nominal_fps = float(fps) if fps else 30.0
        self.description = f"picamera2 ({size[0]}x{size[1]})"

    def read(self) -> SourceFrame | None:
        if self._cam is None:
            return None
        try:
            request = self._cam.capture_request()
        except Exception as exc:
            raise SourceError(f"Raspberry Pi camera stopped delivering frames ({exc})") from None
        try:
            array = request.make_array("main")
            metadata = request.get_metadata()
        finally:
            request.release()
        width, height = self._size
        image = array[:height, :width, :3]
        image = np.ascontiguousarray(image[..., ::-1] if self._swap_rb else image)
        stamp = metadata.get("SensorTimestamp")
        return SourceFrame(image=image, source_time_ns=int(stamp) if stamp is not None else None)

    def close(self) -> None:
        cam, self._cam = self._cam, None
        if cam is None:
            return
        with contextlib.suppress(Exception):
            cam.stop()
        with contextlib.suppress(Exception):
            cam.close()


def _folder_images(folder: str) -> list[str]:
    names = [os.path.join(folder, n) for n in os.listdir(folder)]
    return sorted((p for p in names if os.path.isfile(p) and _has_ext(p, IMAGE_EXTENSIONS)), key=_natural_key)


def _parse_seed(spec: str, default: int) -> int:
    _, _, tail = spec.partition(":")
    if not tail:
        return default
    try:
        return int(tail)
    except ValueError:
        raise SourceError(f"bad source '{spec}': expected synthetic:SEED with an integer SEED") from None


def open_source(
    spec: str,
    *,
    loop: bool = False,
    seed: int = 0,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
) -> FrameSource:
    """Open the source a config value or `--source` names.

    `loop` restarts files, folders and globs at their end. `seed` picks the synthetic road (a
    `synthetic:SEED` spec overrides it). `fps` overrides the declared rate of synthetic roads, folders and
    videos and is requested from cameras. `size` is the native size asked of cameras and the synthetic
    road (640x480 by default); files keep their own. `memory[:SPEC]` preloads frames of SPEC (the
    synthetic road by default) and stores them at `size` (see `memory`).
    """
    spec = spec.strip()
    if not spec:
        raise SourceError(f"empty source: {SPEC_HELP}")
    lowered = spec.lower()
    if lowered == "memory" or lowered.startswith("memory:"):
        from .memory import MemorySource, inner_spec

        inner = inner_spec(spec)
        return MemorySource.preload(lambda: open_source(inner, loop=loop, seed=seed, fps=fps), size)
    if lowered == "synthetic" or lowered.startswith("synthetic:"):
        from .synthetic import SyntheticRoad

        width, height = size or DEFAULT_CAMERA_SIZE
        return SyntheticRoad(seed=_parse_seed(spec, seed), width=width, height=height, fps=fps)
    if lowered in ("picamera", "picamera2"):
        return PiCameraSource(size=size or DEFAULT_CAMERA_SIZE, fps=fps)
    if lowered.startswith("camera:") or lowered.isdigit():
        index = lowered.removeprefix("camera:")
        if not index.isdigit():
            raise SourceError(f"bad source '{spec}': expected camera:N with N a device index such as 0")
        return CameraSource(int(index), size=size or DEFAULT_CAMERA_SIZE, fps=fps)
    if os.path.isdir(spec):
        images = _folder_images(spec)
        if not images:
            raise SourceError(f"no images ({', '.join(IMAGE_EXTENSIONS)}) in folder: {spec}")
        return ImageSource(images, loop=loop, fps=fps)
    if os.path.isfile(spec):
        if _has_ext(spec, IMAGE_EXTENSIONS):
            return ImageSource([spec], loop=loop, fps=fps)
        return VideoSource([spec], loop=loop, fps=fps)
    if any(ch in spec for ch in "*?["):
        matches = sorted((p for p in glob.glob(spec) if os.path.isfile(p)), key=_natural_key)
        if not matches:
            raise SourceError(f"no files match: {spec}")
        if all(_has_ext(p, VIDEO_EXTENSIONS) for p in matches):
            return VideoSource(matches, loop=loop, fps=fps)
        images = [p for p in matches if _has_ext(p, IMAGE_EXTENSIONS)]
        if not images:
            raise SourceError(f"no images ({', '.join(IMAGE_EXTENSIONS)}) match: {spec}")
        return ImageSource(images, loop=loop, fps=fps)
    if "," in spec:
        return VideoSource([p.strip() for p in spec.split(",") if p.strip()], loop=loop, fps=fps)
    if _has_ext(spec, VIDEO_EXTENSIONS):
        raise SourceError(f"video file not found: {spec}")
    if _has_ext(spec, IMAGE_EXTENSIONS):
        raise SourceError(f"image file not found: {spec}")
    raise SourceError(f"source not found: {spec} ({SPEC_HELP})")


def resize_to(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Scale to the working size with INTER_AREA (least aliasing when shrinking); no copy if already there."""
    if image.shape[1] == width and image.shape[0] == height:
        return image
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)


class Pacer:
    """A fixed-rate schedule that never drifts: tick k is due at t0 + k / rate_hz, t0 being the first call.

    Call `wait_s(now)` before emitting each frame and sleep for what it returns. Policy when late:
    - late by less than a period: emit at once, and the next tick stays on the grid (it comes sooner), so
      small delays are made up and the long-run rate is exact;
    - late by a whole period or more (a stall): the missed ticks are skipped and counted in `skipped`, one
      frame goes out at once, and the schedule resumes on the original grid. A stall therefore never
      causes a burst: at most one extra frame in any period.
    `rate_hz=None` means as fast as possible (`wait_s` is always 0).
    """

    def __init__(self, rate_hz: float | None) -> None:
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"pacing rate must be a positive number of Hz, got {rate_hz}")
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz if rate_hz else 0.0
        self.skipped = 0
        self._t0: float | None = None
        self._tick = 0

    def reset(self) -> None:
        """Start a fresh schedule at the next call (e.g. after a source restart)."""
        self._t0 = None
        self._tick = 0

    def wait_s(self, now_s: float) -> float:
        """Seconds to sleep before the next tick, given the current time; 0 when it is already due."""
        if self.period_s == 0.0:
            return 0.0
        if self._t0 is None:
            self._t0 = now_s
            self._tick = 1
            return 0.0
        due = self._t0 + self._tick * self.period_s
        if now_s <= due:
            self._tick += 1
            return due - now_s
        missed = math.floor((now_s - due) / self.period_s)
        if missed > 0:
            self.skipped += missed
            self._tick += missed
        self._tick += 1
        return 0.0
