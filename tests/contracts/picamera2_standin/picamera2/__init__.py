"""A stand-in for picamera2 that keeps picamera2's documented contract, for tests on machines with no Pi camera.

It follows the real library where lanepilot touches it (picamera2.py, request.py, formats.py, controls.py):

- ``Picamera2(camera_num)`` raises IndexError when no camera is attached (the real one indexes an empty
  ``global_camera_info()``), and RuntimeError("Camera __init__ sequence did not complete.") when the camera
  cannot be acquired (another process holds it);
- ``create_video_configuration(main=..., buffer_count=6, controls=..., queue=True, ...)`` with the real
  defaults, ValueError for a stream key it does not know, and sizes rounded down to even numbers;
- ``configure`` checks the configuration as ``check_camera_config`` does (RuntimeError for an unknown format,
  a size that is not a 2-tuple of even numbers, an unadvertised control, configuring while started) and, like
  libcamera, may adjust the size it was asked for (the ``deliver_size`` scenario);
- ``capture_request(wait=None, signal_function=None, flush=None)`` and ``capture_array`` run as jobs: ``wait``
  True or None blocks until a frame completes, False returns the job for ``wait(job, timeout)``, a number is a
  timeout; an expired timeout raises TimeoutError (concurrent.futures' own);
- a request holds its buffer until ``release()``; with every buffer held, no frame completes, as on a Pi;
- ``make_array("main")`` lays pixels out as the real formats do: "RGB888" is [B, G, R] per pixel, "BGR888" is
  [R, G, B], "XRGB8888" is [B, G, R, 255], "XBGR8888" is [R, G, B, 255], and "YUV420" is one plane of
  (height * 3 / 2, stride) bytes with Y on top and the row padding left in;
- ``get_metadata()`` carries SensorTimestamp (ns), FrameDuration and ExposureTime (us).

What the camera sees and how it fails come from the scenario: JSON in the environment variable named by
``SCENARIO_ENV`` (so a stage subprocess sees the same camera), read when ``Picamera2()`` is made. Every call
is kept in ``Picamera2.instances[i].calls``, and appended as a JSON line to the scenario's ``record`` file
when one is named, so a test can read what a subprocess asked for.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

SCENARIO_ENV = "PICAMERA2_STANDIN_SCENARIO"

YUV_FORMATS = {"NV21", "NV12", "YUV420", "YVU420", "YVYU", "YUYV", "UYVY", "VYUY"}
RGB_FORMATS = {"BGR888", "RGB888", "XBGR8888", "XRGB8888"}
# The formats this stand-in can lay out; the others are valid to picamera2 but have no pixels here.
RENDERED_FORMATS = RGB_FORMATS | {"YUV420"}
# Controls a Pi camera module advertises that matter here; FrameRate is picamera2's alias, turned into
# FrameDurationLimits as its Controls class does.
ADVERTISED_CONTROLS = {"FrameDurationLimits", "NoiseReductionMode", "ExposureTime", "AnalogueGain", "AeEnable",
                       "AwbEnable", "ScalerCrop", "Brightness", "Contrast"}
STREAM_KEYS = ("format", "size", "stride", "preserve_ar")
# A wait with no timeout on a camera that never delivers blocks for ever on a Pi; here it fails after this
# long instead, so a test of code that forgets its timeout fails rather than hangs.
FOREVER_S = 30.0


@dataclass
class Scenario:
    """The camera the stand-in plays: how many are attached, what they see, when they fail."""

    cameras: int = 1
    busy: bool = False
    deliver_size: tuple[int, int] | None = None
    stall_after: int | None = None
    scene: str = "bars"
    seed: int = 0
    record: str | None = None
    fps: float = 30.0

    @classmethod
    def from_env(cls) -> Scenario:
        raw = json.loads(os.environ.get(SCENARIO_ENV) or "{}")
        if raw.get("deliver_size") is not None:
            raw["deliver_size"] = tuple(raw["deliver_size"])
        return cls(**raw)


def global_camera_info(scenario: Scenario) -> list[dict[str, Any]]:
    return [{"Model": "ov5647", "Location": 2, "Rotation": 0, "Id": f"/base/soc/i2c0mux/i2c@1/ov5647@36/{n}",
             "Num": n} for n in range(scenario.cameras)]


def scene_bgr(scenario: Scenario, width: int, height: int, index: int) -> np.ndarray:
    """What the lens sees, in true BGR: colour bars with a moving bar, or the synthetic road."""
    if scenario.scene == "road":
        from lanepilot.stages.capture.synthetic import SyntheticRoad

        road = _roads.get((scenario.seed, width, height))
        if road is None:
            road = _roads[(scenario.seed, width, height)] = SyntheticRoad(seed=scenario.seed, width=width,
                                                                            height=height, loop=True)
        frame = road.read()
        assert frame is not None
        return frame.image
    image = np.zeros((height, width, 3), np.uint8)
    third = max(1, width // 3)
    image[:, :third] = (255, 0, 0)  # blue
    image[:, third:2 * third] = (0, 255, 0)  # green
    image[:, 2 * third:] = (0, 0, 255)  # red
    image[: height // 4] = (40, 120, 200)  # an orange-ish band: B != G != R
    column = (index * 7) % width
    image[:, column] = 255
    return image


_roads: dict[tuple[int, int, int], Any] = {}


def bgr_to_y(image: np.ndarray) -> np.ndarray:
    """BT.601 luma, as the ISP's YUV420 Y plane carries it."""
    b, g, r = (image[..., i].astype(np.float32) for i in range(3))
    return np.clip(0.114 * b + 0.587 * g + 0.299 * r + 0.5, 0, 255).astype(np.uint8)


def stride_for(fmt: str, width: int) -> int:
    """Bytes per row as the Pi's ISP pads them (64-byte aligned)."""
    per_pixel = {"RGB888": 3, "BGR888": 3, "XRGB8888": 4, "XBGR8888": 4}.get(fmt, 1)
    return int(math.ceil(width * per_pixel / 64) * 64)


def lay_out(image: np.ndarray, fmt: str, stride: int) -> np.ndarray:
    """The BGR scene as make_array returns it for ``fmt``."""
    if fmt == "RGB888":
        return np.ascontiguousarray(image)
    if fmt == "BGR888":
        return np.ascontiguousarray(image[..., ::-1])
    if fmt in ("XRGB8888", "XBGR8888"):
        order = image if fmt == "XRGB8888" else image[..., ::-1]
        alpha = np.full(image.shape[:2] + (1,), 255, np.uint8)
        return np.ascontiguousarray(np.concatenate([order, alpha], axis=2))
    if fmt == "YUV420":
        height, width = image.shape[:2]
        plane = np.zeros((height * 3 // 2, stride), np.uint8)
        plane[:height, :width] = bgr_to_y(image)
        plane[height:] = 128  # U and V of a grey world; only Y is read here
        return plane
    raise RuntimeError("Format " + fmt + " not supported")


@dataclass
class CompletedRequest:
    """One frame's buffers, held until released (picamera2.request.CompletedRequest)."""

    camera: Picamera2
    arrays: dict[str, np.ndarray]
    metadata: dict[str, Any]
    released: bool = False

    def make_array(self, name: str = "main") -> np.ndarray:
        if self.released:
            raise RuntimeError("request used after release")
        if name not in self.arrays:
            raise KeyError(name)
        return np.copy(self.arrays[name])

    def make_buffer(self, name: str = "main") -> np.ndarray:
        return self.make_array(name).reshape(-1)

    def get_metadata(self) -> dict[str, Any]:
        if self.released:
            raise RuntimeError("request used after release")
        return dict(self.metadata)

    def release(self) -> None:
        if self.released:
            raise RuntimeError("request released twice")
        self.released = True
        self.camera._returned(self)


class Job:
    """A capture waiting for a frame (picamera2.job.Job): a Future the event loop completes."""

    def __init__(self, camera: Picamera2, kind: str, name: str) -> None:
        self.camera, self.kind, self.name = camera, kind, name
        self._future: Future[Any] = Future()
        self._future.set_running_or_notify_cancel()

    def get_result(self, timeout: float | None = None) -> Any:
        if timeout is None:
            try:
                return self._future.result(timeout=FOREVER_S)
            except TimeoutError:
                raise AssertionError("blocked for ever waiting for a frame that never comes "
                                     "(picamera2 would hang here: pass a timeout)") from None
        return self._future.result(timeout=timeout)


@dataclass
class Picamera2:
    """The camera object; one per ``Picamera2()``."""

    camera_num: int = 0
    scenario: Scenario = field(default_factory=Scenario.from_env)
    calls: list[tuple[Any, ...]] = field(default_factory=list)

    instances: ClassVar[list[Picamera2]] = []
    """Every camera made in this process, for in-process tests."""

    def __post_init__(self) -> None:
        Picamera2.instances.append(self)
        self._record("Picamera2", self.camera_num)
        info = global_camera_info(self.scenario)
        info[self.camera_num]  # IndexError with no such camera, exactly as picamera2 fails
        if self.scenario.busy:
            raise RuntimeError("Camera __init__ sequence did not complete.")
        self.is_open = True
        self.started = False
        self.camera_config: dict[str, Any] | None = None
        self.frames = 0
        self._lock = threading.Lock()
        self._jobs: list[Job] = []
        self._held: list[CompletedRequest] = []
        self._t0_ns = time.monotonic_ns()

    # ---- what tests read -------------------------------------------------------------------------------
    def _record(self, *call: Any) -> None:
        self.calls.append(call)
        if self.scenario.record:
            with open(self.scenario.record, "a") as out:
                out.write(json.dumps(call, default=str) + "\n")

    @property
    def held(self) -> int:
        """Requests handed out and not released."""
        return len(self._held)

    # ---- configuration ---------------------------------------------------------------------------------
    @staticmethod
    def _stream(defaults: dict[str, Any], updates: dict[str, Any] | None) -> dict[str, Any] | None:
        if updates is None:
            return None
        stream = dict(defaults)
        for key, value in updates.items():
            if key not in STREAM_KEYS:
                raise ValueError(f"Bad key {key!r}: valid stream configuration keys are {STREAM_KEYS}")
            stream[key] = value
        size = stream["size"]
        if isinstance(size, tuple) and len(size) == 2:
            stream["size"] = (size[0] - size[0] % 2, size[1] - size[1] % 2)
        return stream

    def create_video_configuration(self, main: dict[str, Any] | None = None, lores: dict[str, Any] | None = None,
                                   raw: dict[str, Any] | None = None, transform: Any = None,
                                   colour_space: Any = None, buffer_count: int = 6,
                                   controls: dict[str, Any] | None = None, display: str | None = "main",
                                   encode: str | None = "main", queue: bool = True,
                                   sensor: dict[str, Any] | None = None, use_case: str = "video") -> dict[str, Any]:
        self._check_open()
        main_stream = self._stream({"format": "XBGR8888", "size": (1280, 720), "preserve_ar": True}, main or {})
        assert main_stream is not None
        config = {"use_case": use_case, "transform": transform, "colour_space": colour_space,
                  "buffer_count": buffer_count, "queue": queue, "main": main_stream,
                  "lores": self._stream({"format": "YUV420", "size": main_stream["size"]}, lores),
                  "raw": raw, "controls": {"NoiseReductionMode": 1, "FrameDurationLimits": (33333, 33333)}
                  | dict(controls or {}), "display": display, "encode": encode, "sensor": sensor}
        self._record("create_video_configuration", json_safe(config))
        return config

    def configure(self, camera_config: dict[str, Any]) -> None:
        self._check_open()
        if self.started:
            raise RuntimeError("Camera must be stopped before configuring")
        config = dict(camera_config)
        main = config.get("main")
        if type(main) is not dict:
            raise RuntimeError("main stream should be a dictionary")
        fmt, size = main.get("format"), main.get("size")
        if not isinstance(fmt, str) or (fmt not in YUV_FORMATS and fmt not in RGB_FORMATS and fmt != "MJPEG"):
            raise RuntimeError(f"Bad format {fmt} in stream main")
        if fmt not in RENDERED_FORMATS:
            raise NotImplementedError(f"the picamera2 stand-in does not lay out {fmt}")
        if type(size) is not tuple or len(size) != 2:
            raise RuntimeError("size in main stream should be (width, height)")
        if size[0] % 2 or size[1] % 2:
            raise RuntimeError("width and height should be even")
        count = config.get("buffer_count")
        if not isinstance(count, int) or count < 1:
            raise RuntimeError(f"buffer_count must be a positive integer, not {count!r}")
        controls = dict(config.get("controls") or {})
        if "FrameRate" in controls:
            rate = controls.pop("FrameRate")
            if not isinstance(rate, (int, float)) or rate <= 0:
                raise RuntimeError(f"FrameRate must be a positive number, not {rate!r}")
            period = int(1e6 / rate)
            controls["FrameDurationLimits"] = (period, period)
        for name in controls:
            if name not in ADVERTISED_CONTROLS:
                raise RuntimeError(f"Control {name} is not advertised by libcamera")
        delivered = self.scenario.deliver_size or size
        main = dict(main, size=tuple(delivered), stride=stride_for(fmt, delivered[0]))
        config.update(main=main, controls=controls)
        self.camera_config = config
        self._record("configure", json_safe(config))

    def camera_configuration(self) -> dict[str, Any] | None:
        return self.camera_config

    # ---- running ---------------------------------------------------------------------------------------
    def start(self, config: dict[str, Any] | None = None, show_preview: bool | None = False) -> None:
        self._check_open()
        if config is not None:
            self.configure(config)
        if self.camera_config is None:
            raise RuntimeError("Camera has not been configured")
        self.started = True
        self._record("start")

    def stop(self) -> None:
        if self.started:
            self.started = False
            with self._lock:
                for job in self._jobs:
                    job._future.cancel()
                self._jobs.clear()
        self._record("stop")

    def close(self) -> None:
        if not getattr(self, "is_open", False):
            return
        self.stop()
        self.is_open = False
        self._record("close")

    def _check_open(self) -> None:
        if not self.is_open:
            raise RuntimeError("Camera not opened")

    # ---- capturing -------------------------------------------------------------------------------------
    def capture_request(self, wait: bool | float | None = None, signal_function: Any = None,
                        flush: Any = None) -> Any:
        return self._dispatch(Job(self, "request", "main"), wait, signal_function)

    def capture_array(self, name: str = "main", wait: bool | float | None = None, signal_function: Any = None) -> Any:
        return self._dispatch(Job(self, "array", name), wait, signal_function)

    def wait(self, job: Job, timeout: float | None = None) -> Any:
        self._record("wait", timeout)
        return job.get_result(timeout=timeout)

    def _dispatch(self, job: Job, wait: bool | float | None, signal_function: Any) -> Any:
        self._record(f"capture_{job.kind}", wait)
        if not self.started:
            raise RuntimeError("Camera is not running")
        if wait is None:
            wait = signal_function is None
        timeout = None if wait is True else wait
        with self._lock:
            self._jobs.append(job)
        self._complete_jobs()
        return job.get_result(timeout=timeout) if wait else job

    def _can_deliver(self) -> bool:
        stalled = self.scenario.stall_after is not None and self.frames >= self.scenario.stall_after
        assert self.camera_config is not None
        return not stalled and len(self._held) < self.camera_config["buffer_count"]

    def _complete_jobs(self) -> None:
        """The event loop: each waiting job gets the next frame, while the camera has frames and buffers."""
        with self._lock:
            while self._jobs and self.started and self._can_deliver():
                job = self._jobs.pop(0)
                request = self._next_request()
                if job.kind == "array":
                    array = request.arrays[job.name].copy()
                    job._future.set_result(array)
                else:
                    self._held.append(request)
                    job._future.set_result(request)

    def _next_request(self) -> CompletedRequest:
        assert self.camera_config is not None
        main = self.camera_config["main"]
        width, height = main["size"]
        image = scene_bgr(self.scenario, width, height, self.frames)
        period_us = self.camera_config["controls"]["FrameDurationLimits"][0]
        stamp = self._t0_ns + self.frames * period_us * 1000
        self.frames += 1
        metadata = {"SensorTimestamp": stamp, "FrameDuration": period_us, "ExposureTime": period_us // 2}
        return CompletedRequest(self, {"main": lay_out(image, main["format"], main["stride"])}, metadata)

    def _returned(self, request: CompletedRequest) -> None:
        with self._lock:
            self._held.remove(request)
        self._record("release")
        self._complete_jobs()



def json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value
