"""Camera models: the lens's distortion and rendering through it, the sensor's effects, the camera files."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.sim import camerafile
from lanepilot.sim.camera import Intrinsics, Mount, Pose, View
from lanepilot.sim.camerafile import CameraFileError
from lanepilot.sim.distortion import distort, undistort, valid_radius
from lanepilot.sim.lens import Lens
from lanepilot.sim.sensor import FrameMotion, Sensor, SensorParams, blur_length_px

REPO = Path(__file__).resolve().parents[2]
WIDE = camerafile.load("wide-low")
POSE = Pose(1.0, 2.0, 0.3)
BARE = SensorParams(vignette=0.0, blur_sigma_px=0.0, read_noise=0.0, shot_noise=0.0, auto_exposure=False,
                    auto_white_balance=False, jpeg_quality=0)
"""A sensor with every effect off; tests switch on the one they look at."""


def _floor_ahead(view: View, n: int, seed: int = 0) -> np.ndarray:
    """Random floor points the camera sees: 0.25-3 m ahead, within +-50 degrees of its heading."""
    rng = np.random.default_rng(seed)
    dist = rng.uniform(0.25, 3.0, n)
    bearing = rng.uniform(-0.87, 0.87, n)
    forward = view.rotation[2, :2] / np.linalg.norm(view.rotation[2, :2])
    side = np.array([-forward[1], forward[0]])
    return (view.centre[:2] + dist[:, None] * (np.cos(bearing)[:, None] * forward
                                               + np.sin(bearing)[:, None] * side))


# ---- the lens ---------------------------------------------------------------------------------------


def test_pi_v1_file_is_todays_camera() -> None:
    pi = camerafile.load("pi-v1")
    assert pi.intrinsics == Intrinsics.pi_camera_v1()
    assert pi.mount == Mount()
    assert not pi.intrinsics.distorted
    assert pi.profile == "smallcar" and (REPO / "lanepilot" / "cameras" / "smallcar.toml").is_file()
    lens = pi.lens()
    assert not lens.distorted and lens.render_intrinsics() == pi.intrinsics
    image = np.zeros((480, 640, 3), np.uint8)
    assert lens.remap(image) is image


@pytest.mark.parametrize("size", [(640, 480), (320, 240)])
def test_distortion_round_trip(size: tuple[int, int]) -> None:
    """Floor point -> distorted pixel -> floor point, and pixel -> floor -> pixel."""
    k = WIDE.intrinsics.scaled(*size)
    view = View.of(POSE, WIDE.mount, k)
    floor = _floor_ahead(view, 400)
    uv, depth = view.project_floor(floor)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= k.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= k.height - 1)
    assert np.all(depth > 0) and inside.sum() > 200
    back, hits = view.pixel_to_floor(uv[inside])
    assert np.all(hits)
    np.testing.assert_allclose(back, floor[inside], atol=1e-9)
    rng = np.random.default_rng(1)
    pixels = np.column_stack([rng.uniform(0, k.width - 1, 300), rng.uniform(0.6 * k.height, k.height - 1, 300)])
    ground, hits = view.pixel_to_floor(pixels)
    assert np.all(hits)
    again, _ = view.project_floor(ground)
    np.testing.assert_allclose(again, pixels, atol=1e-6)


def test_distortion_is_barrel_and_the_pinhole_is_unchanged() -> None:
    k = WIDE.intrinsics
    assert k.k1 < 0 and k.hfov_deg == pytest.approx(120.0, abs=1e-9)
    xy = np.array([[0.5, 0.0], [1.0, 0.5], [0.0, 1.2]])
    d = distort(xy, k.k1, k.k2)
    assert np.all(np.hypot(*d.T) < np.hypot(*xy.T)), "barrel: every point moves towards the centre"
    np.testing.assert_allclose(undistort(d, k.k1, k.k2), xy, atol=1e-12)
    pi = Intrinsics.pi_camera_v1()
    view = View.of(POSE, Mount(), pi)
    floor = np.array([[2.5, 2.4], [1.8, 1.9]])
    uv, _ = view.project_floor(floor)
    cam = (np.column_stack([floor, np.zeros(2)]) - view.centre) @ view.rotation.T
    np.testing.assert_array_equal(uv, cam[:, :2] / cam[:, 2:] * pi.f + [pi.cx, pi.cy])


def test_points_beyond_the_lens_field_have_no_pixel() -> None:
    k1 = -0.2
    limit = valid_radius(k1, 0.0)
    assert limit == pytest.approx(math.sqrt(1 / 0.6))
    out = distort(np.array([[0.5 * limit, 0.0], [1.5 * limit, 0.0]]), k1, 0.0)
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1]))
    peak = limit * (1 + k1 * limit ** 2)
    back = undistort(np.array([[0.9 * peak, 0.0], [1.1 * peak, 0.0]]), k1, 0.0)
    assert back[0, 0] < limit and np.all(np.isnan(back[1]))


def _sagitta(uv: np.ndarray) -> np.ndarray:
    """Signed distance of each point from the chord between the first and last."""
    a, b = uv[0], uv[-1]
    n = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
    return (uv - a) @ n


def test_a_straight_floor_line_bends_under_barrel_distortion_only() -> None:
    """A line across the floor, seen 30 % of the field below the centre: straight through the pinhole,
    a curve bowed away from the centre through the wide lens (its ends, further out, are pulled in more)."""
    for model, straight in ((camerafile.load("pi-v1"), True), (WIDE, False)):
        view = View.of(Pose(0.0, 0.0, 0.0), model.mount, model.intrinsics)
        ahead = model.mount.height_m / math.tan(math.radians(model.mount.pitch_deg + 0.3 * model.intrinsics.vfov_deg))
        half = ahead * math.tan(math.radians(0.45 * model.intrinsics.hfov_deg))
        uv, depth = view.project_floor(np.column_stack([np.full(41, ahead), np.linspace(-half, half, 41)]))
        assert np.all(depth > 0) and np.all(np.isfinite(uv))
        sag = _sagitta(uv)
        if straight:
            assert np.abs(sag).max() < 1e-6
        else:
            middle = uv[20]
            chord_mid = 0.5 * (uv[0] + uv[-1])
            k = model.intrinsics
            assert np.abs(sag).max() > 10.0, "over 10 px of bow at 640x480"
            assert middle[1] > chord_mid[1] > k.cy, "below the centre, the middle bows further down"


def _dot_floor(spacing: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A black floor with white dots (2 cm across) on a grid 0.15-0.85 m ahead (further, a low camera sees
    them too flat to measure): texture, texture-to-world matrix, dots."""
    m_per_px = 0.002
    x0, y0, x1, y1 = -1.5, -2.0, 2.5, 2.0
    w, h = int((x1 - x0) / m_per_px), int((y1 - y0) / m_per_px)
    texture = np.zeros((h, w), np.uint8)
    gx, gy = np.meshgrid(np.arange(0.15, 0.86, spacing), np.arange(-1.0, 1.01, spacing))
    dots = np.column_stack([gx.ravel(), gy.ravel()])
    for x, y in dots:
        cv2.circle(texture, (round((x - x0) / m_per_px * 16), round((y - y0) / m_per_px * 16)),
                   round(0.01 / m_per_px * 16), 255, -1, cv2.LINE_AA, shift=4)
    to_world = np.array([[m_per_px, 0, x0], [0, m_per_px, y0], [0, 0, 1]])
    return texture, to_world, dots


@pytest.mark.parametrize("render_scale", [1.0, 0.6])
def test_remap_puts_rendered_points_where_project_says(render_scale: float) -> None:
    """Dots drawn by the pinhole homography and remapped through the lens land at their projections."""
    k = WIDE.intrinsics
    lens = Lens(k, render_scale)
    pose = Pose(0.0, 0.0, 0.0)
    render_view = View.of(pose, WIDE.mount, lens.render_intrinsics())
    texture, to_world, dots = _dot_floor()
    rk = lens.render_intrinsics()
    pinhole = cv2.warpPerspective(texture, render_view.floor_homography() @ to_world, (rk.width, rk.height),
                                  flags=cv2.INTER_LINEAR)
    image = lens.remap(pinhole)
    assert image.shape == (k.height, k.width)
    uv, _ = View.of(pose, WIDE.mount, k).project_floor(dots)
    _, labels, stats, _ = cv2.connectedComponentsWithStats((image > 60).astype(np.uint8))
    checked = 0
    for u, v in uv:
        if not (15 <= u <= k.width - 16 and k.cy <= v <= k.height - 16):
            continue  # beyond the centre row the dots are too flat to measure
        label = labels[int(round(v)), int(round(u))]
        assert label > 0, f"no dot at the projection ({u:.1f}, {v:.1f})"
        x, y, w, h = stats[label, :4]
        if x == 0 or y == 0 or x + w == k.width or y + h == k.height:
            continue  # cut by the frame's edge: its centroid is not the dot's
        ys, xs = np.nonzero(labels == label)
        weight = image[ys, xs].astype(np.float64)
        centroid = np.array([np.sum(xs * weight), np.sum(ys * weight)]) / weight.sum()
        assert np.hypot(*(centroid - (u, v))) <= 1.0, (u, v, centroid)
        checked += 1
    assert checked >= 25


def test_render_intrinsics_cover_the_distorted_frame() -> None:
    lens = WIDE.lens()
    rk, k = lens.render_intrinsics(), WIDE.intrinsics
    assert not rk.distorted and rk.f == pytest.approx(k.f * WIDE.render_scale)
    corners = np.array([[-0.5, -0.5], [k.width - 0.5, -0.5], [-0.5, k.height - 0.5], [k.width - 0.5, k.height - 0.5]])
    flat = k.pixels_to_normalised(corners) * rk.f + [rk.cx, rk.cy]
    assert np.all(flat >= -0.5) and np.all(flat[:, 0] <= rk.width - 0.5) and np.all(flat[:, 1] <= rk.height - 0.5)


def test_wide_low_horizon_sits_where_the_deeppicar_frames_have_it() -> None:
    """The tape lines' vanishing point in the DeepPiCar frames is at row 90 of 240 (87-92 over 18 frames)."""
    k = WIDE.intrinsics.scaled(320, 240)
    view = View.of(Pose(0.0, 0.0, 0.0), WIDE.mount, k)
    uv, _ = view.project_floor(np.array([[1000.0, 0.0]]))
    assert uv[0, 1] == pytest.approx(90.2, abs=1.5)
    assert WIDE.intrinsics.vfov_deg == pytest.approx(95.4, abs=0.5)


# ---- the sensor -------------------------------------------------------------------------------------


def _run(sensor: Sensor, frames: list[np.ndarray], fps: float) -> list[np.ndarray]:
    state = sensor.initial_state()
    out = []
    for i, frame in enumerate(frames):
        image, state = sensor.process(frame, state, i, i / fps)
        out.append(image)
    return out


def _crossing_time(values: list[float], start: int, before: float, after: float, fps: float) -> float:
    """Seconds after frame ``start`` when ``values`` first get 63.2 % of the way from before to after."""
    level = before + (1 - math.exp(-1)) * (after - before)
    for i in range(start, len(values)):
        if (values[i] - level) * (after - before) >= 0:
            return (i - start) / fps
    raise AssertionError(f"never reached {level:.1f}: {values[start:]}")


@pytest.mark.parametrize("fps", [6.0, 30.0])
@pytest.mark.parametrize("tau", [0.4, 0.5])
def test_auto_exposure_lags_a_brightness_step(fps: float, tau: float) -> None:
    """The scene halves in brightness: the frame is dark at once, then the gain recovers the target
    63 % of the way after one time constant, to within one frame (the loop acts a frame late)."""
    params = SensorParams(**{**BARE.__dict__, "auto_exposure": True, "ae_time_s": tau, "ae_target": 100.0})
    sensor = Sensor(params, 64, 48, 60.0)
    step = int(fps)
    frames = [np.full((48, 64, 3), 100 if i < step else 50, np.uint8) for i in range(step + int(4 * tau * fps))]
    means = [float(im.mean()) for im in _run(sensor, frames, fps)]
    assert means[step - 1] == pytest.approx(100, abs=0.5) and means[step] == pytest.approx(50, abs=0.5)
    t63 = _crossing_time(means, step, 50.0, 100.0, fps)
    assert abs(t63 - tau) <= 1.0 / fps + 1e-9, (t63, tau)
    assert means[-1] == pytest.approx(100, abs=3)


@pytest.mark.parametrize("fps", [6.0, 30.0])
def test_white_balance_lags_a_colour_step(fps: float) -> None:
    """Grey light turns warm: the blue channel is low at once and recovers towards grey with the AWB's lag."""
    tau = 1.0
    params = SensorParams(**{**BARE.__dict__, "auto_white_balance": True, "awb_time_s": tau,
                             "awb_strength": 1.0})
    sensor = Sensor(params, 64, 48, 60.0)
    step = int(fps)
    warm = np.zeros((48, 64, 3), np.uint8)
    warm[:] = (60, 100, 140)
    frames = [np.full((48, 64, 3), 100, np.uint8) if i < step else warm for i in range(step + int(5 * tau * fps))]
    out = _run(sensor, frames, fps)
    blue = [float(im[..., 0].mean()) for im in out]
    red = [float(im[..., 2].mean()) for im in out]
    assert blue[step] == pytest.approx(60, abs=0.5) and red[step] == pytest.approx(140, abs=0.5)
    assert abs(_crossing_time(blue, step, 60.0, 100.0, fps) - tau) <= 1.0 / fps + 1e-9
    assert abs(_crossing_time(red, step, 140.0, 100.0, fps) - tau) <= 1.0 / fps + 1e-9
    assert blue[-1] == pytest.approx(100, abs=2) and red[-1] == pytest.approx(100, abs=2)


def test_noise_is_deterministic_per_seed_and_index_and_grows_with_brightness() -> None:
    params = SensorParams(**{**BARE.__dict__, "read_noise": 2.0, "shot_noise": 8.0})
    ramp = np.zeros((120, 160, 3), np.uint8)
    ramp[:60] = 30
    ramp[60:] = 200

    def frame(seed: int, index: int) -> np.ndarray:
        return Sensor(params, 160, 120, 100.0, seed=seed).process(ramp, Sensor(params, 160, 120, 100.0)
                                                                  .initial_state(), index, 0.0)[0]

    a = frame(1, 5)
    np.testing.assert_array_equal(a, frame(1, 5))
    assert not np.array_equal(a, frame(1, 6)) and not np.array_equal(a, frame(2, 5))
    dark, bright = (a[:60].astype(np.float64) - 30).std(), (a[60:].astype(np.float64) - 200).std()
    assert dark == pytest.approx(math.sqrt(64 * 30 / 255 + 4), rel=0.1)
    assert bright == pytest.approx(math.sqrt(64 * 200 / 255 + 4), rel=0.1)
    per_channel = [(a[60:, :, c].astype(np.float64) - 200) for c in range(3)]
    assert abs(np.corrcoef(per_channel[0].ravel(), per_channel[2].ravel())[0, 1]) < 0.05, "channels independent"


def _scene(seed: int = 3) -> np.ndarray:
    """A rendered-looking frame: smooth shading, a few hard-edged tapes."""
    rng = np.random.default_rng(seed)
    image = cv2.resize(rng.integers(40, 200, (12, 16, 3), dtype=np.uint8), (640, 480), interpolation=cv2.INTER_CUBIC)
    for i in range(5):
        cv2.line(image, (60 + 120 * i, 479), (300 + 10 * i, 200), (230, 230, 230), 14, cv2.LINE_AA)
    return image


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return 10 * math.log10(255 ** 2 / mse)


def test_jpeg_changes_the_frame_within_a_psnr_bound() -> None:
    scene = _scene()
    psnr = {}
    for quality in (30, 60, 90):
        params = SensorParams(**{**BARE.__dict__, "jpeg_quality": quality})
        out, _ = Sensor(params, 640, 480, 500.0).process(scene, Sensor(params, 640, 480, 500.0).initial_state(), 0, 0.0)
        assert not np.array_equal(out, scene)
        psnr[quality] = _psnr(out, scene)
    assert psnr[30] < psnr[60] < psnr[90]
    assert psnr[60] >= 30.0, psnr
    bare, _ = Sensor(BARE, 640, 480, 500.0).process(scene, Sensor(BARE, 640, 480, 500.0).initial_state(), 0, 0.0)
    np.testing.assert_array_equal(bare, scene)


@pytest.mark.parametrize(("pitch", "yaw"), [(120.0, 0.0), (0.0, 120.0), (-120.0, 60.0)])
def test_motion_blur_smears_along_the_rotation(pitch: float, yaw: float) -> None:
    """A point smears vertically when the camera pitches (bumps) and horizontally when it turns."""
    params = SensorParams(**{**BARE.__dict__, "exposure_time_s": 1 / 30})
    sensor = Sensor(params, 160, 120, 250.0)
    dot = np.zeros((120, 160, 3), np.uint8)
    dot[60, 80] = 255
    out = sensor.optics(dot, FrameMotion(pitch, yaw))[..., 1]
    ys, xs = np.nonzero(out)
    assert blur_length_px(120.0, 250.0, 1 / 30) == pytest.approx(17.45, abs=0.01)
    for rate, spread in ((pitch, np.ptp(ys)), (yaw, np.ptp(xs))):
        length = round(abs(blur_length_px(rate, 250.0, 1 / 30)))
        assert spread == (length - 1 if length >= 2 else 0), (rate, spread)


def test_the_sensor_takes_colour_frames_only() -> None:
    sensor = Sensor(BARE, 64, 48, 60.0)
    with pytest.raises(ValueError, match="BGR uint8"):
        sensor.process(np.zeros((48, 64), np.uint8), sensor.initial_state(), 0, 0.0)
    with pytest.raises(ValueError, match="sensor 64x48"):
        sensor.process(np.zeros((40, 64, 3), np.uint8), sensor.initial_state(), 0, 0.0)


def test_a_wide_low_frame_renders_within_the_cost_budget_shape() -> None:
    """Every effect of wide-low runs on a frame of its size and keeps it a BGR uint8 frame."""
    sensor = Sensor(WIDE.sensor, 640, 480, WIDE.intrinsics.f, seed=4)
    out, state = sensor.process(_scene(), sensor.initial_state(), 0, 0.0, FrameMotion(40.0, 30.0))
    assert out.shape == (480, 640, 3) and out.dtype == np.uint8
    assert state.gain > 0 and state.t_s == 0.0
    assert abs(float(cv2.cvtColor(out, cv2.COLOR_BGR2GRAY).mean()) - WIDE.sensor.ae_target) < 25


# ---- camera files ------------------------------------------------------------------------------------


def test_built_in_cameras_load_and_span_the_mounts() -> None:
    names = camerafile.names()
    assert {"pi-v1", "pi-v1-high", "wide-low", "wide-8cm"} <= set(names)
    heights = []
    for name in names:
        model = camerafile.load(name)
        assert model.name == name and model.title
        heights.append(model.mount.height_m)
        if model.profile:
            assert (REPO / "lanepilot" / "cameras" / f"{model.profile}.toml").is_file(), name
        model.lens()
    assert min(heights) == pytest.approx(0.08) and max(heights) == pytest.approx(0.25)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cam.toml"
    path.write_text(text)
    return path


GOOD = """
name = "mine"
[lens]
width = 640
height = 480
hfov_deg = 100.0
k1 = -0.05
[mount]
height_m = 0.12
pitch_deg = 10.0
[sensor]
jpeg_quality = 70
"""


def test_a_users_camera_file_loads_by_path(tmp_path: Path) -> None:
    model = camerafile.load(_write(tmp_path, GOOD))
    assert model.name == "mine" and model.profile == ""
    assert model.intrinsics.hfov_deg == pytest.approx(100.0) and model.intrinsics.k1 == -0.05
    assert model.sensor.jpeg_quality == 70 and model.sensor.vignette == SensorParams().vignette


@pytest.mark.parametrize(("change", "message"), [
    (("k1 = -0.05", "k1 = -0.05\nk3 = 0.1"), "unknown key 'lens.k3'"),
    (("k1 = -0.05", 'k1 = "barrel"'), "key 'lens.k1' = 'barrel': expected a number"),
    (("width = 640", "width = 640.5"), "key 'lens.width' = 640.5: expected a whole number"),
    (("hfov_deg = 100.0\n", ""), "missing key 'lens.hfov_deg'"),
    (("[mount]\nheight_m = 0.12\npitch_deg = 10.0\n", ""), r"missing table \[mount\]"),
    (("height_m = 0.12", "height_m = 3.0"), "key 'mount.height_m' = 3: expected 0.02..1.0 m"),
    (("jpeg_quality = 70", "jpeg_quality = 170"), "key 'sensor.jpeg_quality' = 170: expected 0..100"),
    (("jpeg_quality = 70", "auto_exposure = 1"), "key 'sensor.auto_exposure' = 1: expected true or false"),
    (("jpeg_quality = 70", "exposure = 1"), "unknown key 'sensor.exposure'"),
    (("k1 = -0.05", "k1 = -0.4"), r"\[lens\]: .*valid field"),
    (('name = "mine"', 'name = "mine'), "not valid TOML"),
])
def test_camera_file_errors_name_the_file_and_the_key(tmp_path: Path, change: tuple[str, str], message: str) -> None:
    old, new = change
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(CameraFileError, match=message) as err:
        camerafile.load(path)
    assert str(path) in str(err.value)


def test_unknown_camera_names_the_built_in_ones() -> None:
    with pytest.raises(CameraFileError, match="no camera 'fisheye': expected one of .*pi-v1.*wide-low"):
        camerafile.load("fisheye")
