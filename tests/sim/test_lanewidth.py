"""A centre+edge road's lane width at the bottom row, measured on its geometry for the pair search."""

from __future__ import annotations

import dataclasses

import pytest

from lanepilot.base.config import load_config
from lanepilot.sim.lanewidth import MARGIN, centre_edge_lane_range
from lanepilot.sim.trackfile import builtin_track_files, builtin_tracks, read_track_file
from lanepilot.sim.world import WorldParams

PARAMS = WorldParams(camera="pi-v1", world="duckietown", world_from_track=False)


def _duckietown():
    return read_track_file(next(p for p in builtin_track_files() if p.stem.endswith("duckietown")))


def test_a_duckietown_lane_is_narrower_than_the_pair_profile_allows() -> None:
    lane = centre_edge_lane_range(_duckietown(), PARAMS)
    assert lane is not None
    low, high = lane
    assert high / low == pytest.approx((1 + MARGIN) / (1 - MARGIN), rel=1e-2)
    pair_low, _ = load_config(camera="smallcar").hough.lane_width_range
    assert high < pair_low  # the camera profile's pair of tapes would reject every true pair


def test_the_measured_width_grows_with_the_lines_apart() -> None:
    track = _duckietown()
    wide = dataclasses.replace(track, markings=tuple(dataclasses.replace(m, offset_m=2 * m.offset_m)
                                                      for m in track.markings))
    narrow, twice = centre_edge_lane_range(track, PARAMS), centre_edge_lane_range(wide, PARAMS)
    assert narrow is not None and twice is not None
    assert twice[0] == pytest.approx(2 * narrow[0], rel=0.02)


def test_a_pair_track_keeps_its_camera_profile() -> None:
    assert centre_edge_lane_range(builtin_tracks()[0], PARAMS) is None
