"""Contract tests: PiCameraSource against a stand-in that keeps picamera2's documented API and failures.

The stand-in (picamera2_standin/picamera2) lays pixels out as the real formats do, checks configurations as
picamera2 does, and fails as it does: no camera, a busy camera, a frame that never comes. These tests say what
lanepilot relies on from picamera2; on a Pi the same calls reach the real library.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from lanepilot.base.config import CaptureConfig
from lanepilot.base.lifecycle import StartupError, StopFlag
from lanepilot.stages.capture.cameras import PI_CAMERA_BUFFERS, PiCameraSource
from lanepilot.stages.capture.source import SourceError
from lanepilot.stages.capture.sources import open_source
from lanepilot.stages.capture.step import paced_frames
from tests.contracts.standin import use_standin


def _camera(module):  # type: ignore[no-untyped-def]
    assert len(module.Picamera2.instances) == 1
    return module.Picamera2.instances[0]


def _calls(cam, name: str) -> list:  # type: ignore[no-untyped-def, type-arg]
    return [c for c in cam.calls if c[0] == name]


def test_asks_for_a_video_configuration_of_the_size_format_rate_and_buffers(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch)
    with PiCameraSource(size=(640, 480), fps=20) as source:
        cam = _camera(module)
        (_, requested), = _calls(cam, "create_video_configuration")
        assert requested["main"]["size"] == [640, 480] and requested["main"]["format"] == "RGB888"
        assert requested["buffer_count"] == PI_CAMERA_BUFFERS
        assert requested["controls"]["FrameRate"] == 20.0
        assert cam.camera_config["controls"]["FrameDurationLimits"] == (50000, 50000)
        assert [c[0] for c in cam.calls[:4]] == ["Picamera2", "create_video_configuration", "configure", "start"]
        assert source.nominal_fps == 20.0
        assert source.description == "picamera2 RGB888 (640x480)"


def test_no_rate_asked_leaves_the_video_default_and_reports_30(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch)
    with PiCameraSource() as source:
        cam = _camera(module)
        assert "FrameRate" not in _calls(cam, "create_video_configuration")[0][1]["controls"]
        assert cam.camera_config["controls"]["FrameDurationLimits"] == (33333, 33333)
        assert source.nominal_fps == 30.0


@pytest.mark.parametrize("fmt", ["RGB888", "BGR888"])
def test_both_rgb_byte_orders_give_opencv_bgr(monkeypatch: pytest.MonkeyPatch, fmt: str) -> None:
    module = use_standin(monkeypatch)
    with PiCameraSource(size=(96, 64), pixel_format=fmt) as source:
        frame = source.read()
    assert frame is not None
    expected = module.scene_bgr(module.Scenario(), 96, 64, 0)
    assert frame.image.dtype == np.uint8 and frame.image.shape == (64, 96, 3)
    assert frame.image.flags.c_contiguous
    np.testing.assert_array_equal(frame.image, expected)
    assert tuple(frame.image[40, 80]) == (0, 0, 255), "the right third of the bars is red, BGR (0, 0, 255)"


def test_the_stand_in_lays_rgb888_out_as_picamera2_documents(monkeypatch: pytest.MonkeyPatch) -> None:
    """picamera2's manual: RGB888 is [B, G, R] per pixel, BGR888 is [R, G, B]."""
    module = use_standin(monkeypatch)
    red = np.zeros((2, 2, 3), np.uint8)
    red[..., 2] = 255  # red in OpenCV's BGR
    assert tuple(module.lay_out(red, "RGB888", 6)[0, 0]) == (0, 0, 255)
    assert tuple(module.lay_out(red, "BGR888", 6)[0, 0]) == (255, 0, 0)


def test_yuv420_gives_the_y_plane_as_gray_without_the_row_padding(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch)
    with PiCameraSource(size=(100, 60), pixel_format="YUV420") as source:
        cam = _camera(module)
        assert cam.camera_config["main"]["stride"] > 100, "the stand-in pads rows as the ISP does"
        frame = source.read()
    assert frame is not None and frame.image.shape == (60, 100) and frame.image.dtype == np.uint8
    scene = module.scene_bgr(module.Scenario(), 100, 60, 0)
    gray = cv2.cvtColor(scene, cv2.COLOR_BGR2GRAY)
    assert int(np.abs(frame.image.astype(int) - gray.astype(int)).max()) <= 1, "Y is the luma a BGR pipeline computes"


def test_an_adjusted_size_is_delivered_as_is_and_the_shell_resizes_to_the_working_size(
        monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch, deliver_size=[1296, 972], stall_after=3)
    source = open_source("picamera", size=(640, 480))
    cfg = CaptureConfig(source="picamera", width=320, height=240, max_rate=True)
    with source:
        assert source.description.endswith("(1296x972)")
        frames = []
        with pytest.raises(StartupError, match="stopped delivering frames"):
            for frame in paced_frames(source, 30.0, cfg, StopFlag()):
                frames.append(frame)
    assert len(frames) == 3
    assert all(f.pixels.shape == (240, 320, 3) and (f.width, f.height) == (320, 240) for f in frames)
    scene = cv2.resize(module.scene_bgr(module.Scenario(), 1296, 972, 1), (320, 240), interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(frames[1].pixels, scene)


def test_gray_frames_from_yuv420_stay_gray_through_the_shell(monkeypatch: pytest.MonkeyPatch) -> None:
    use_standin(monkeypatch, stall_after=2)
    cfg = CaptureConfig(source="picamera", width=320, height=240, max_rate=True)
    frames = []
    with PiCameraSource(size=(640, 480), pixel_format="YUV420", read_timeout_s=0.2) as source, \
            pytest.raises(StartupError):
        for frame in paced_frames(source, 30.0, cfg, StopFlag(), gray=True):
            frames.append(frame)
    assert [f.channels for f in frames] == [1, 1] and frames[0].pixels.shape == (240, 320)


def test_every_request_is_released_and_stamped_with_the_sensor_time(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch)
    with PiCameraSource(fps=25) as source:
        cam = _camera(module)
        stamps = []
        for _ in range(3 * PI_CAMERA_BUFFERS):  # more reads than buffers: a leaked request would stall the camera
            frame = source.read()
            assert frame is not None and cam.held == 0
            stamps.append(frame.source_time_ns)
    assert all(b - a == 40_000_000 for a, b in zip(stamps, stamps[1:], strict=False)), stamps
    assert len(_calls(cam, "release")) == 3 * PI_CAMERA_BUFFERS


def test_close_stops_then_closes_and_is_safe_twice(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch)
    source = PiCameraSource()
    cam = _camera(module)
    source.close()
    source.close()
    names = [c[0] for c in cam.calls]
    assert names[-2:] == ["stop", "close"] and names.count("close") == 1
    assert source.read() is None


def test_no_camera_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    use_standin(monkeypatch, cameras=0)
    with pytest.raises(SourceError) as caught:
        PiCameraSource()
    assert str(caught.value).startswith("no Raspberry Pi camera found") and "\n" not in str(caught.value)


def test_the_stand_in_fails_with_no_camera_as_picamera2_does(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch, cameras=0)
    with pytest.raises(IndexError):
        module.Picamera2()


def test_a_busy_camera_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    use_standin(monkeypatch, busy=True)
    with pytest.raises(SourceError) as caught:
        PiCameraSource()
    message = str(caught.value)
    assert "did not open" in message and "another program" in message and "\n" not in message


def test_a_frame_that_never_comes_is_a_source_error_within_the_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch, stall_after=1)
    source = PiCameraSource(read_timeout_s=0.2)
    cam = _camera(module)
    assert source.read() is not None
    with pytest.raises(SourceError) as caught:
        source.read()
    assert "stopped delivering frames: no frame within 0.2 s" in str(caught.value)
    assert ("wait", 0.2) in cam.calls, "the read waited with a timeout"
    assert [c[0] for c in cam.calls][-2:] == ["stop", "close"], "a failed camera is closed"
    assert source.read() is None


def test_a_camera_that_gives_no_first_frame_fails_to_open(monkeypatch: pytest.MonkeyPatch) -> None:
    use_standin(monkeypatch, stall_after=0)
    started = time.monotonic()
    with pytest.raises(SourceError, match="did not deliver a first frame: no frame within 0.3 s"):
        PiCameraSource(first_frame_timeout_s=0.3)
    assert time.monotonic() - started < 25, "gave up by its own timeout, not the stand-in's"


def test_the_stand_in_blocks_a_wait_with_no_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    """What PiCameraSource guards against: picamera2's default wait never returns from a stalled camera."""
    module = use_standin(monkeypatch, stall_after=0)
    monkeypatch.setattr(module, "FOREVER_S", 0.2)
    cam = module.Picamera2()
    cam.configure(cam.create_video_configuration(main={"size": (64, 48), "format": "RGB888"}))
    cam.start()
    with pytest.raises(AssertionError, match="blocked for ever"):
        cam.capture_request()
    with pytest.raises(TimeoutError):
        cam.capture_request(wait=0.05)
    cam.close()


@pytest.mark.parametrize(("change", "error"), [
    ({"main": {"size": (64, 48), "format": "RGB24"}}, "Bad format RGB24"),
    ({"main": {"size": [64, 48], "format": "RGB888"}}, "should be \\(width, height\\)"),
    ({"main": {"size": (64, 48), "format": "RGB888"}, "controls": {"Framerate": 30}}, "not advertised"),
])
def test_the_stand_in_rejects_what_picamera2_rejects(monkeypatch: pytest.MonkeyPatch, change: dict,  # type: ignore[type-arg]
                                                     error: str) -> None:
    module = use_standin(monkeypatch)
    cam = module.Picamera2()
    with pytest.raises(RuntimeError, match=error):
        cam.configure(cam.create_video_configuration(**change))
    with pytest.raises(ValueError, match="Bad key"):
        cam.create_video_configuration(main={"resolution": (64, 48)})


def test_an_unknown_format_is_refused_before_the_camera_is_touched(monkeypatch: pytest.MonkeyPatch) -> None:
    module = use_standin(monkeypatch)
    with pytest.raises(SourceError, match="not one of RGB888, BGR888, YUV420"):
        PiCameraSource(pixel_format="XRGB8888")
    assert module.Picamera2.instances == []
