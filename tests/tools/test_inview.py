"""The closed loop's ceiling: how often both tapes can be seen at all, from the world's geometry."""

from __future__ import annotations

import dataclasses

from lanepilot.base.config import load_config
from lanepilot.sim.trackfile import builtin_tracks
from lanepilot.sim.world import WorldParams
from lanepilot.tools.detbench.inview import both_in_view_pct

STEP = 0.5
"""Metres between poses: coarser than the bench's, to keep the test short."""


def _track(name: str):
    return next(t for t in builtin_tracks() if t.name == name)


def test_the_oval_shows_both_tapes_all_lap_and_hairpins_hide_the_inner_one() -> None:
    config = load_config(camera="smallcar")
    world = WorldParams(camera="pi-v1", world="studio", world_from_track=False)
    assert both_in_view_pct(_track("oval"), world, config, STEP) == 100.0
    hairpins = both_in_view_pct(_track("hairpins"), world, config, STEP)
    assert hairpins is not None and 60.0 < hairpins < 90.0


def test_a_roi_cut_to_the_bottom_rows_sees_less_in_turns() -> None:
    config = load_config(camera="smallcar")
    low = dataclasses.replace(config, preprocess=dataclasses.replace(config.preprocess, roi_top_fraction=0.8))
    world = WorldParams(camera="pi-v1", world="studio", world_from_track=False)
    track = _track("hairpins")
    assert both_in_view_pct(track, world, low, STEP) < both_in_view_pct(track, world, config, STEP)
