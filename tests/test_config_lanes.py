"""The ``[lanes]`` section (issue 17): its default is today's pair model, and bad values name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from lanepilot.base.config import ConfigError, available, dumps_toml, load_config, parse_override
from lanepilot.base.schema.lanes import LANE_MODELS, LanesConfig


def test_every_preset_defaults_to_the_pair_model() -> None:
    for preset in available("preset"):
        config = load_config(preset=preset)
        assert config.lanes == LanesConfig(model="pair", centre_offset=0.0), preset
    assert "[lanes]\nmodel = \"pair\"\ncentre_offset = 0.0\n" in dumps_toml(load_config())


@pytest.mark.parametrize("model", LANE_MODELS)
def test_the_command_line_sets_the_model(model: str) -> None:
    overrides: dict[str, dict[str, object]] = {}
    for text in (f"lanes.model={model}", "lanes.centre_offset=-0.25"):
        section, key, value = parse_override(text)
        overrides.setdefault(section, {})[key] = value
    config = load_config(overrides=overrides)
    assert config.lanes.model == model and config.lanes.centre_offset == -0.25


@pytest.mark.parametrize(("text", "needles"), [
    ('[lanes]\nmodel = "triple"\n', ["car.toml", "[lanes] model", "'triple'", "centre+edge"]),
    ("[lanes]\nmodel = 2\n", ["car.toml", "[lanes] model", "a string"]),
    ("[lanes]\ncentre_offset = 0.7\n", ["car.toml", "[lanes]", "centre_offset", "0.7"]),
    ('[lanes]\ncentre_offset = "left"\n', ["car.toml", "[lanes] centre_offset", "a number"]),
    ("[lanes]\noffset = 0.1\n", ["car.toml", "unknown key 'offset'", "centre_offset"]),
])
def test_a_bad_value_names_the_file_and_the_key(tmp_path: Path, text: str, needles: list[str]) -> None:
    path = tmp_path / "car.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    for needle in needles:
        assert needle in str(info.value)


def test_a_bad_value_on_the_command_line_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"command line: \[lanes\] model = 'center'"):
        load_config(overrides={"lanes": {"model": "center"}})
