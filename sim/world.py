"""The simulated world: track, floor, camera, car and firmware on one simulated clock.

Pure core, no bus: the shell (``loop.py``) asks for a frame (``render``), hands over the bytes the
serial stage wrote (``firmware.schedule``) and moves the clock (``advance_to``). Time is integer
milliseconds; every millisecond the firmware ticks and the car moves; every 10 ms the car is located
on the track (progress, offset, lane departures, bumps, auto exposure).

A lane departure is a wheel crossing a lane line: the outer edge of a wheel's contact patch beyond
the middle of the tape. With the 30 cm wheel track and 2.5 cm wheels that is a car centre 11.25 cm
off the lane centre on a straight. On a centre-line track it is the car's centre more than the
track's ``departure_m`` off the path it should drive (``departure``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import Mount, Pose, View
from .camerafile import DEFAULT_CAMERA, CameraModel
from .camerafile import load as load_camera
from .centreline import Centreline
from .departure import departure_excess, departure_limit
from .firmware import Firmware
from .render import CameraLook, GlareSpot, Renderer
from .sensor import FrameMotion, Sensor, SensorParams
from .texture import FloorTexture
from .track import Bump, Exposure, Glare, Track
from .vehicle import Vehicle, VehicleParams
from .worldfile import DEFAULT_WORLD, load, with_seed
from .worldspec import WorldSpec

PROGRESS_EVERY_MS = 10
JOLT_HZ = 6.0
JOLT_DECAY_S = 0.15
OFF_TRACK_M = 0.5
"""Beyond the tape by this much the car has left the track: the run ends."""
WORKING_SIZE = (320, 240)


@dataclass(frozen=True)
class WorldParams:
    mount: Mount | None = None
    """Where the camera sits (None: the camera model's own mount; --camera-height/--camera-pitch set one)."""
    camera: str = DEFAULT_CAMERA
    """The camera model (lens, mount, sensor): a built-in name (``camerafile.names()``) or a .toml path."""
    sensor: SensorParams | None = None
    """The sensor's flaws (None: the camera model's; tests pass a bare one for exact pixels)."""
    look: CameraLook = field(default_factory=CameraLook)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    seed: int = 0
    roi_top: int = 120
    """Row (at the working size) where the pipeline measures the position: the truth is given there."""
    world: str = DEFAULT_WORLD
    """The world (floor, tape, lights, room): a built-in name (``worldfile.names()``) or a .toml path."""
    world_seed: int | None = None
    """The world's variations (None: the world file's own seed)."""
    world_from_track: bool = True
    """A track's own ``world`` key wins over ``world`` (``lanepilot sim --world`` sets this False)."""

    def camera_model(self) -> CameraModel:
        return load_camera(self.camera)

    def mount_of(self, model: CameraModel | None = None) -> Mount:
        """The mount in use: the one given, else the camera model's."""
        if self.mount is not None:
            return self.mount
        return (model or self.camera_model()).mount

    def world_for(self, track: Track) -> WorldSpec:
        """The world a run of ``track`` is drawn in, with its seed."""
        name = track.world if self.world_from_track and track.world else self.world
        return with_seed(load(name), self.world_seed)


@dataclass
class Progress:
    """How the run is going, updated every 10 ms of simulated time."""

    s_lap: float = 0.0
    s_total: float = 0.0
    lateral: float = 0.0
    heading_error: float = 0.0
    index: int = 0
    wheel_excess: float = -1.0
    """How far the worse wheel's outer edge is past the middle of the tape (m); > 0 is a departure."""
    departed: bool = False
    departures: int = 0
    max_abs_lateral: float = 0.0
    abs_lateral_time: float = 0.0
    driven_time: float = 0.0
    off_track: bool = False


@dataclass
class Jolt:
    t0_ms: int
    bump: Bump


class World:
    """``firmware`` may be None for geometry only (rendering and truth at placed poses, no clock)."""

    def __init__(self, track: Track, params: WorldParams, firmware: Firmware | None) -> None:
        self.track = track
        self.params = params
        self.firmware = firmware
        self.line = Centreline(track)
        self.scenery = params.world_for(track)
        self.texture = FloorTexture(track, self.line, self.scenery)
        self.camera_model = params.camera_model()
        self.mount = params.mount_of(self.camera_model)
        self.camera = self.camera_model.intrinsics
        self.working = self.camera.scaled(*WORKING_SIZE)
        self.lens = self.camera_model.lens()
        self.renderer = Renderer(self.texture, self.lens.render_intrinsics(), params.look, params.seed, self.scenery)
        k = self.camera
        self.sensor = Sensor(params.sensor if params.sensor is not None else self.camera_model.sensor, k.width,
                             k.height, k.f, params.seed, (k.cx, k.cy))
        self.sensor_state = self.sensor.initial_state()
        psi = math.radians(track.start_heading_deg)
        self.vehicle = Vehicle(params.vehicle, track.start_x, track.start_y, psi, params.seed)
        self.t_ms = 0
        self.progress = Progress()
        loc = self.line.locate(track.start_x, track.start_y)
        self.progress.index = loc.index
        self._prev_s = loc.s
        self._bumps = [h for h in track.hazards if isinstance(h, Bump)]
        self._exposures = [h for h in track.hazards if isinstance(h, Exposure)]
        self.jolts: list[Jolt] = []
        self.scene_gain = 1.0
        self.glare = tuple(self._glare_spot(h) for h in track.hazards if isinstance(h, Glare))
        p = params.vehicle
        self.departure_limit = departure_limit(track, p)
        """How far the car's centre may be off the centre line on a straight before a departure."""

    def place(self, x: float, y: float, psi: float) -> None:
        """Put the car at a pose (tests, start-up): relocates it on the track, clears its speed."""
        st = self.vehicle.state
        st.x, st.y, st.psi, st.v_left, st.v_right = x, y, psi, 0.0, 0.0
        loc = self.line.locate(x, y)
        self.progress.index = loc.index
        self._prev_s = loc.s
        self._update_progress(0.0)
        self.sensor_state = self.sensor.initial_state()

    # ---- clock --------------------------------------------------------------------------------------

    def advance_to(self, t_ms: int) -> None:
        """Run the firmware and the car up to ``t_ms`` in 1 ms steps."""
        if self.firmware is None:
            raise RuntimeError("this world has no firmware: it can only render placed poses")
        while self.t_ms < t_ms:
            self.t_ms += 1
            self.firmware.step(self.t_ms)
            left, right, enabled = self.firmware.motors
            self.vehicle.step(0.001, left, right, enabled)
            if self.t_ms % PROGRESS_EVERY_MS == 0:
                self._update_progress(PROGRESS_EVERY_MS / 1000.0)

    # ---- progress -------------------------------------------------------------------------------------

    def _update_progress(self, dt: float) -> None:
        st = self.vehicle.state
        pr = self.progress
        loc = self.line.locate(st.x, st.y, pr.index)
        lap = self.line.lap_length
        ds = loc.s - self._prev_s
        if self.line.closed:
            ds = (ds + 0.5 * lap) % lap - 0.5 * lap
        self._prev_s = loc.s
        pr.s_total += ds
        pr.s_lap = float(self.line.wrap_s(loc.s))
        pr.index = loc.index
        pr.lateral = loc.lateral
        pr.heading_error = (st.psi - loc.heading + math.pi) % (2 * math.pi) - math.pi
        pr.max_abs_lateral = max(pr.max_abs_lateral, abs(loc.lateral))
        if st.speed > 0.01:
            pr.abs_lateral_time += abs(loc.lateral) * dt
            pr.driven_time += dt
        excess = departure_excess(self.track, self.line, self.vehicle, loc.lateral, loc.index)
        pr.wheel_excess = excess
        if excess > 0 and not pr.departed:
            pr.departures += 1
        pr.departed = excess > 0
        edge = self.track.line_offset_m if self.track.lane_model == "pair" else self.track.departure_m
        pr.off_track = abs(loc.lateral) > edge + OFF_TRACK_M
        self._check_bumps(pr.s_lap - ds, pr.s_lap, ds)
        self._update_exposure(dt)

    def _check_bumps(self, before: float, after: float, ds: float) -> None:
        if ds <= 0:
            return
        lap = self.line.lap_length
        for bump in self._bumps:
            at = bump.at_m
            crossed = before < at <= after if before <= after else (at > before or at <= after)
            if crossed and (self.line.closed or 0 <= before < lap):
                self.jolts.append(Jolt(self.t_ms, bump))
                if bump.yaw_kick_deg:
                    self.vehicle.kick(math.radians(bump.yaw_kick_deg))
        self.jolts = [j for j in self.jolts if self.t_ms - j.t0_ms < 1000 * 6 * JOLT_DECAY_S]

    def _update_exposure(self, dt: float) -> None:
        s = self.progress.s_lap
        gain = 1.0
        for hazard in self._exposures:
            if hazard.start_m <= s <= hazard.end_m:
                gain *= hazard.gain
        self.scene_gain = gain

    # ---- camera ---------------------------------------------------------------------------------------

    def mount_now(self) -> tuple[Mount, float]:
        """The camera's mount with the bumps' jolts at this instant, and its pitch rate (deg/s)."""
        d_pitch = d_roll = d_height = rate = 0.0
        for jolt in self.jolts:
            t = (self.t_ms - jolt.t0_ms) / 1000.0
            w = 2 * math.pi * JOLT_HZ
            env = math.exp(-t / JOLT_DECAY_S)
            wave = env * math.sin(w * t)
            d_pitch += jolt.bump.pitch_deg * wave
            d_roll += jolt.bump.roll_deg * wave
            d_height += jolt.bump.height_m * wave
            rate += jolt.bump.pitch_deg * env * (w * math.cos(w * t) - math.sin(w * t) / JOLT_DECAY_S)
        return self.mount.jolted(d_pitch, d_roll, d_height), rate

    def pose(self) -> Pose:
        st = self.vehicle.state
        return Pose(st.x, st.y, st.psi)

    def render(self, index: int) -> np.ndarray:
        """The camera frame now (BGR at the camera model's size); ``index`` picks the sensor noise.

        The scene is drawn through a pinhole at the lens's render intrinsics, bent into the lens's
        distorted frame, then the sensor meters it, lags its exposure and white balance, blurs, adds
        noise and compresses.
        """
        mount, pitch_rate = self.mount_now()
        st = self.vehicle.state
        near = tuple(g for g in self.glare if math.hypot(g.x - st.x, g.y - st.y) < 8.0)
        scene = self.renderer.scene(View.of(self.pose(), mount, self.lens.render_intrinsics()), near)
        if scene.ndim == 2:
            scene = cv2.cvtColor(scene, cv2.COLOR_GRAY2BGR)
        if self.scene_gain != 1.0:
            scene = cv2.convertScaleAbs(scene, alpha=self.scene_gain)
        yaw_rate = math.degrees((st.v_right - st.v_left) / self.params.vehicle.track_width_m)
        image, self.sensor_state = self.sensor.process(self.lens.remap(scene), self.sensor_state, index,
                                                       self.t_ms / 1000.0, FrameMotion(pitch_rate, yaw_rate))
        return image

    def _glare_spot(self, hazard: Glare) -> GlareSpot:
        i = self.line.index_of(hazard.at_m)
        x, y = self.line.offset_xy(hazard.offset_m, np.array([i]))[0]
        return GlareSpot(float(x), float(y), hazard.height_m, hazard.strength, hazard.radius_px)

    def lines_at_row(self, row: float, offsets: tuple[float, ...] | None = None) -> list[float | None]:
        """Where the lane centre (and lines at ``offsets``) cross image row ``row`` at the working size.

        The ground truth for the detector: the pipeline measures its position at the ROI's top row.
        """
        mount, _ = self.mount_now()
        view = View.of(self.pose(), mount, self.working)
        idx = self.line.ahead(self.progress.index, 4.0, behind_m=0.5)
        out: list[float | None] = []
        for lateral in offsets if offsets is not None else (0.0,):
            uv, depth = view.project_floor(self.line.offset_xy(lateral, idx))
            out.append(_crossing(uv, depth, row))
        return out

    def truth_center(self) -> float | None:
        """The true lane centre at the ROI's top row, px at the working size."""
        return self.lines_at_row(self.params.roi_top)[0]

    # ---- status ----------------------------------------------------------------------------------------

    @property
    def finished(self) -> bool:
        return self.progress.s_total >= self.track.length_m


def _crossing(uv: np.ndarray, depth: np.ndarray, row: float) -> float | None:
    """x where a projected polyline (ordered away from the camera) first crosses image row ``row``."""
    hit = first_crossing(uv, depth, row)
    return None if hit is None else hit[0]


def first_crossing(uv: np.ndarray, depth: np.ndarray, row: float) -> tuple[float, float] | None:
    """(x, position in samples) where a projected polyline first crosses ``row`` in front of the camera."""
    v = uv[:, 1] - row
    ok = (depth[:-1] > 0.05) & (depth[1:] > 0.05) & (v[:-1] * v[1:] <= 0) & (v[:-1] != v[1:])
    hits = np.flatnonzero(ok)
    if not len(hits):
        return None
    i = int(hits[0])
    t = -v[i] / (v[i + 1] - v[i])
    return float(uv[i, 0] + t * (uv[i + 1, 0] - uv[i, 0])), i + float(t)
