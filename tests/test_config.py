"""Config layering and validation: every error names the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from lanepilot.base.config import ConfigError, dumps_toml, from_dict, load_config, parse_override, to_dict


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "car.toml"
    path.write_text(text)
    return path


def test_the_default_is_the_lanepilot_detector() -> None:
    config = load_config()
    assert (config.preset, config.camera) == ("lanepilot", "paper")
    assert config.preprocess.features == "contrast" and config.hough.lane_model == "curve"
    assert config.preprocess.horizon_fraction == config.hough.horizon_fraction
    assert config.serial.protocol == "framed" and config.bus.topology == "peer"


def test_the_paper_preset_is_one_flag_away_with_its_own_camera() -> None:
    config = load_config(preset="paper")
    assert (config.preset, config.camera) == ("paper", "paper")
    assert config.preprocess.features == "canny"
    assert (config.capture.width, config.capture.height) == (320, 240)
    assert config.preprocess.roi_top_fraction == 0.5
    assert config.hough.left_band_deg == (-50.0, -25.0) and config.hough.right_band_deg == (25.0, 55.0)
    assert config.tracking.paa_window == 8 and config.tracking.stop_after_frames == 8
    assert config.tracking.smoothing == "kalman"
    assert config.serial.protocol == "framed" and config.bus.topology == "peer"
    assert config.bus.multicast_scouting is False


def test_one_board_meshes_and_two_boards_link_routers() -> None:
    """The default topology is stated once (the preset); the two-board profile needs routers to link."""
    assert load_config(profile="single-board").bus.topology == "peer"
    assert load_config(profile="two-board").bus.topology == "router"
    assert load_config(preset="robust").bus.topology == "peer"


def test_layers_apply_in_order(tmp_path: Path) -> None:
    path = _write(tmp_path, '[hough]\nthreshold = 33\n[serial]\nprotocol = "paper"\n')
    config = load_config(path, camera="dashcam", overrides={"hough": {"threshold": 44}})
    assert config.hough.threshold == 44
    assert config.serial.protocol == "paper"
    assert config.capture.width == 480 and config.camera == "dashcam"


@pytest.mark.parametrize(("text", "needles"), [
    ('[serial]\nbaud = "fast"\n', ["car.toml", "[serial] baud", "an integer"]),
    ("[hough]\nthreshhold = 3\n", ["car.toml", "unknown key 'threshhold'", "threshold"]),
    ('[serial]\nprotocol = "morse"\n', ["car.toml", "protocol", "framed"]),
    ("[nosuch]\nx = 1\n", ["car.toml", "unknown key 'nosuch'"]),
    ("[hough]\nleft_band_deg = [1]\n", ["car.toml", "left_band_deg", "array of 2"]),
    ("[preprocess]\nblur_kernel = 4\n", ["car.toml", "[preprocess]", "blur_kernel"]),
    ("serial = 3\n", ["car.toml", "[serial] must be a table"]),
    ("[serial\n", ["car.toml", "not valid TOML"]),
])
def test_errors_name_file_key_and_expectation(tmp_path: Path, text: str, needles: list[str]) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    for needle in needles:
        assert needle in str(info.value)


def test_missing_file_and_unknown_preset_are_clear(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="unknown preset 'fast'"):
        load_config(preset="fast")
    with pytest.raises(ConfigError, match="unknown camera profile"):
        load_config(camera="fisheye")


def test_overrides_parse_as_toml_values() -> None:
    assert parse_override("hough.threshold=30") == ("hough", "threshold", 30)
    assert parse_override("serial.port=/dev/ttyUSB0") == ("serial", "port", "/dev/ttyUSB0")
    assert parse_override("hough.left_band_deg=[-45, -20]") == ("hough", "left_band_deg", [-45, -20])
    with pytest.raises(ConfigError):
        parse_override("threshold=30")


def test_round_trip_through_the_launcher_json_and_toml(tmp_path: Path) -> None:
    config = load_config(camera="dashcam")
    assert from_dict(to_dict(config)) == config
    path = _write(tmp_path, dumps_toml(config))
    again = load_config(path, camera="dashcam")
    assert again == config


def test_perf_suite_calls_the_configured_topology_the_default() -> None:
    from lanepilot.perf.configs import CONFIGURATIONS

    defaults = [c.name for c in CONFIGURATIONS.values() if c.label.endswith("(default)")]
    assert defaults == [load_config().bus.topology] == ["peer"]
