"""Contract test: CameraSource (V4L2 through OpenCV) reading a looped video device that ffmpeg writes to.

It needs the v4l2loopback kernel module loaded (``modprobe v4l2loopback``; Debian's v4l2loopback-dkms) and
ffmpeg. Containers and most CI machines have neither the module nor the right to load one, so the test skips
there with the reason; on a machine with the module it opens the device as a user's USB camera is opened.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from lanepilot.stages.capture.cameras import CameraSource
from lanepilot.stages.capture.source import SourceError
from tests.pipeline import wait_until

SYSFS = Path("/sys/class/video4linux")


def loopback_devices() -> list[int]:
    """Indices of v4l2loopback devices (their sysfs driver is v4l2 loopback, their name its card label)."""
    found = []
    for entry in sorted(SYSFS.glob("video*")) if SYSFS.is_dir() else []:
        driver = entry / "device" / "driver"
        name = (entry / "name").read_text().strip().lower() if (entry / "name").exists() else ""
        if "loopback" in name or (driver.exists() and "loopback" in driver.resolve().name):
            found.append(int(entry.name.removeprefix("video")))
    return found


@pytest.fixture
def looped_red_camera() -> Iterator[int]:
    """A loopback device fed a solid red 640x480 picture at 30 fps by ffmpeg, for the test's length."""
    if not Path("/sys/module/v4l2loopback").exists():
        pytest.skip("v4l2loopback is not loaded (modprobe v4l2loopback; not possible in this container)")
    devices = loopback_devices()
    if not devices:
        pytest.skip("v4l2loopback is loaded but no loopback /dev/video* device exists")
    if shutil.which("ffmpeg") is None:
        pytest.skip("ffmpeg is not installed (apt install ffmpeg) to write frames into the loopback device")
    index = devices[0]
    writer = subprocess.Popen(
        ["ffmpeg", "-loglevel", "error", "-re", "-f", "lavfi", "-i", "color=c=red:size=640x480:rate=30",
         "-pix_fmt", "yuyv422", "-f", "v4l2", f"/dev/video{index}"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        yield index
    finally:
        writer.terminate()
        writer.wait(10)


def _open(index: int) -> CameraSource:
    """The device accepts readers once the writer has set its format; until then opening fails."""
    errors: list[str] = []

    def attempt() -> CameraSource | None:
        try:
            return CameraSource(index, size=(640, 480), fps=30)
        except SourceError as error:
            errors.append(str(error))
            return None

    source = wait_until(attempt, 20, interval=0.2)
    assert source is not None, errors[-1:]
    return source


def test_camera_source_reads_bgr_frames_from_a_looped_device(looped_red_camera: int) -> None:
    with _open(looped_red_camera) as source:
        frames = [source.read() for _ in range(10)]
    assert all(f is not None for f in frames)
    for frame in frames:
        assert frame is not None and frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
        blue, green, red = (float(frame.image[..., c].mean()) for c in range(3))
        assert red > 200 and blue < 60 and green < 60, "red in, red out: OpenCV's BGR with R last"
    assert source.read() is None, "a closed source reads nothing"
