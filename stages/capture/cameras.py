"""Frames from cameras: V4L2/USB through OpenCV, and the Pi camera through picamera2 (Pi OS only)."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from typing import Any

import cv2
import numpy as np

from .files import quiet_opencv, valid_fps
from .source import FrameSource, SourceError, SourceFrame

log = logging.getLogger(__name__)

# The Pi Camera 1.3 mode the paper used; cameras are asked for it unless told otherwise.
DEFAULT_CAMERA_SIZE: tuple[int, int] = (640, 480)
# A camera read can fail once transiently (USB hiccup); this many in a row means it is gone.
CAMERA_READ_ATTEMPTS = 3


class CameraSource(FrameSource):
    """A V4L2/USB camera through cv2.VideoCapture(index)."""

    def __init__(
        self, index: int, *, size: tuple[int, int] = DEFAULT_CAMERA_SIZE, fps: float | None = None
    ) -> None:
        device = f"/dev/video{index}"
        if sys.platform.startswith("linux") and not os.path.exists(device):
            raise SourceError(f"camera {index} not found: {device} does not exist")
        backend = cv2.CAP_V4L2 if sys.platform.startswith("linux") else cv2.CAP_ANY
        with quiet_opencv():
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
        self.nominal_fps = valid_fps(cap.get(cv2.CAP_PROP_FPS)) or fps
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
