"""The committed ``sim-<model>`` camera profiles are what calibrate measures on the simulator now.

``python -m lanepilot.tools.simprofiles`` writes them; if the renderer, a camera model or calibrate
changes, the committed files would silently describe another camera. One camera model is measured
again here (wide-low: the barrel-distorted lens, the hardest) and compared key by key.
"""

from __future__ import annotations

import tomllib

import pytest

from lanepilot.base.config import load_config
from lanepilot.sim.camerafile import load as load_camera
from lanepilot.sim.camerafile import names
from lanepilot.tools import simprofiles

CAMERA = "wide-low"


@pytest.fixture(scope="module")
def measured() -> simprofiles.Measured:
    return simprofiles.measure(CAMERA)


def test_committed_profile_agrees_with_a_fresh_measurement(measured: simprofiles.Measured) -> None:
    fit = measured.result.fit
    assert fit is not None and fit.frames_used >= len(simprofiles.POSES) - 1
    committed = tomllib.loads(simprofiles.profile_path(CAMERA).read_text())
    fresh = tomllib.loads(simprofiles.profile_text(measured))
    rows = fit.height - 1
    assert committed["hough"]["horizon_fraction"] * rows == pytest.approx(fit.horizon_row, abs=2.0)
    assert committed["preprocess"]["horizon_fraction"] == committed["hough"]["horizon_fraction"]
    assert committed["preprocess"]["features"] == fresh["preprocess"]["features"]
    assert committed["preprocess"]["line_max_width_px"] == pytest.approx(fresh["preprocess"]["line_max_width_px"],
                                                                         abs=3)
    assert committed["preprocess"]["roi_top_fraction"] == pytest.approx(fresh["preprocess"]["roi_top_fraction"],
                                                                        abs=0.02)
    for key in ("lane_width_range", "vp_range"):
        assert committed["hough"][key] == pytest.approx(fresh["hough"][key], rel=0.03, abs=0.02)
    for key in ("left_band_deg", "right_band_deg"):
        assert committed["hough"][key] == pytest.approx(fresh["hough"][key], abs=3.0)


def test_every_camera_model_has_a_valid_profile() -> None:
    for camera in names():
        path = simprofiles.profile_path(camera)
        assert path.is_file(), f"{camera}: run python -m lanepilot.tools.simprofiles"
        assert "made by `lanepilot calibrate" in path.read_text()
        config = load_config(preset="lanepilot", camera=f"sim-{camera}")
        assert 0 <= config.preprocess.horizon_fraction < config.preprocess.roi_top_fraction
        assert config.preprocess.horizon_fraction == config.hough.horizon_fraction
        model = load_camera(camera)
        assert model.profile in (f"sim-{camera}", "smallcar"), f"{camera} names {model.profile!r}"
