"""Frames from files: a video (or parts read back to back) and an image folder or glob, in natural order."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
from collections.abc import Iterator, Sequence
from typing import Any

import cv2

from .source import FrameSource, SourceError, SourceFrame

log = logging.getLogger(__name__)

IMAGE_EXTENSIONS: tuple[str, ...] = (".jpg", ".jpeg", ".png", ".bmp")
VIDEO_EXTENSIONS: tuple[str, ...] = (
    ".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".mjpg", ".mjpeg", ".h264",
)


@contextlib.contextmanager
def quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's own stderr warnings while probing, since we report failures as one line."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


def natural_key(path: str) -> list[Any]:
    """Sort key so frame2.png comes before frame10.png (plain sorting would put it after)."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path)]


def has_ext(path: str, extensions: Sequence[str]) -> bool:
    return os.path.splitext(path)[1].lower() in extensions


def valid_fps(value: float) -> float | None:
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
                    native_fps = valid_fps(cap.get(cv2.CAP_PROP_FPS))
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
        with quiet_opencv():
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


def folder_images(folder: str) -> list[str]:
    names = [os.path.join(folder, n) for n in os.listdir(folder)]
    return sorted((p for p in names if os.path.isfile(p) and has_ext(p, IMAGE_EXTENSIONS)), key=natural_key)
