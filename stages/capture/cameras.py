"""Frames from cameras: V4L2/USB through OpenCV, and the Pi camera through picamera2 (Pi OS only)."""

from __future__ import annotations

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


# picamera2's formats as lanepilot reads them. In picamera2 "RGB888" is laid out [B, G, R] per pixel (OpenCV's
# order, no conversion), "BGR888" is [R, G, B] (swapped here), and "YUV420" gives its Y plane as the gray frame,
# which a gray pipeline reads with no conversion at all.
PI_CAMERA_FORMATS = ("RGB888", "BGR888", "YUV420")
# lanepilot holds one request at a time and releases it after one copy, so the video default of 6 buffers
# (sized for encoders) only costs CMA memory: 4 leave the ISP two to fill while one waits and one is read.
PI_CAMERA_BUFFERS = 4
# A Pi camera that stops (ribbon pulled, sensor hung) makes picamera2 wait for ever; these bound the wait.
# The first frame comes after the sensor starts and the AGC settles, which takes longer on a Pi Zero.
PI_CAMERA_FIRST_FRAME_S = 10.0
PI_CAMERA_READ_TIMEOUT_S = 2.0


def _one_line(exc: BaseException, limit: int = 200) -> str:
    """An exception as one short line: picamera2's messages can carry a whole multi-line configuration."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


class PiCameraSource(FrameSource):
    """The Raspberry Pi camera through picamera2, stamped with the sensor's own timestamp.

    Frames come at the size the camera delivers (libcamera may adjust the size asked for); the shell resizes
    them to the working size like any source's. Every read waits at most ``read_timeout_s``, so a stalled
    camera is a one-line SourceError, never a hang.
    """

    def __init__(
        self,
        *,
        size: tuple[int, int] = DEFAULT_CAMERA_SIZE,
        fps: float | None = None,
        pixel_format: str = "RGB888",
        buffer_count: int = PI_CAMERA_BUFFERS,
        read_timeout_s: float = PI_CAMERA_READ_TIMEOUT_S,
        first_frame_timeout_s: float = PI_CAMERA_FIRST_FRAME_S,
    ) -> None:
        if pixel_format not in PI_CAMERA_FORMATS:
            raise SourceError(f"picamera format {pixel_format!r} is not one of {', '.join(PI_CAMERA_FORMATS)}")
        try:
            from picamera2 import Picamera2  # type: ignore[import-not-found]
        except ImportError:
            raise SourceError(
                "picamera2 is not installed (on a Raspberry Pi: sudo apt install python3-picamera2, "
                "and make the venv with --system-site-packages)"
            ) from None
        self._format = pixel_format
        self._read_timeout_s = read_timeout_s
        self._cam: Any = None
        try:
            self._cam = Picamera2()
        except IndexError:
            raise SourceError("no Raspberry Pi camera found (picamera2 lists none: is the ribbon cable seated, "
                              "and the camera enabled?)") from None
        except Exception as exc:  # picamera2 raises RuntimeError when another process holds the camera
            raise SourceError(f"Raspberry Pi camera did not open ({_one_line(exc)}); is another program "
                              "using it?") from None
        try:
            controls = {"FrameRate": float(fps)} if fps else {}
            config = self._cam.create_video_configuration(
                main={"size": (int(size[0]), int(size[1])), "format": pixel_format},
                buffer_count=buffer_count, controls=controls,
            )
            self._cam.configure(config)
            self._cam.start()
            delivered = self._cam.camera_configuration()["main"]["size"]
            self._size = (int(delivered[0]), int(delivered[1]))
        except Exception as exc:
            self.close()
            raise SourceError(f"Raspberry Pi camera did not start ({type(exc).__name__}: {_one_line(exc)})") from None
        self._pending: SourceFrame | None = self._capture(first_frame_timeout_s, "did not deliver a first frame")
        self.nominal_fps = float(fps) if fps else 30.0
        self.description = f"picamera2 {pixel_format} ({self._size[0]}x{self._size[1]})"

    def read(self) -> SourceFrame | None:
        if self._cam is None:
            return None
        if self._pending is not None:
            frame, self._pending = self._pending, None
            return frame
        return self._capture(self._read_timeout_s, "stopped delivering frames")

    def _capture(self, timeout_s: float, failure: str) -> SourceFrame:
        """One request, waited for at most ``timeout_s``; its pixels copied out and the buffer given back.

        ``capture_request(wait=False)`` and ``wait(job, timeout)`` bound the wait on every picamera2 release
        (older ones block for ever when ``wait`` is a number).
        """
        try:
            job = self._cam.capture_request(wait=False)
            request = self._cam.wait(job, timeout=timeout_s)
        except TimeoutError:
            self.close()
            raise SourceError(f"Raspberry Pi camera {failure}: no frame within {timeout_s:g} s "
                              "(camera stalled or disconnected?)") from None
        except Exception as exc:
            self.close()
            raise SourceError(f"Raspberry Pi camera {failure} ({type(exc).__name__}: {_one_line(exc)})") from None
        try:
            array = request.make_array("main")
            metadata = request.get_metadata()
        finally:
            request.release()
        stamp = metadata.get("SensorTimestamp")
        return SourceFrame(image=self._to_image(array), source_time_ns=int(stamp) if stamp is not None else None)

    def _to_image(self, array: np.ndarray) -> np.ndarray:
        """picamera2's array for our format as OpenCV's BGR (or gray for YUV420), rows padding dropped."""
        width, height = self._size
        if self._format == "YUV420":
            return np.ascontiguousarray(array[:height, :width])
        image = array[:height, :width, :3]
        return np.ascontiguousarray(image[..., ::-1] if self._format == "BGR888" else image)

    def close(self) -> None:
        cam, self._cam = self._cam, None
        if cam is None:
            return
        for step in (cam.stop, cam.close):
            try:
                step()
            except Exception as exc:  # closing a camera that already failed may fail again; nothing to do
                log.debug("picamera2 %s failed: %s", step.__name__, _one_line(exc))
