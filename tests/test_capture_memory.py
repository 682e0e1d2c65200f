"""The perf suite's capture helpers: the preloaded ``memory`` source and the unpaced in-flight window."""

from __future__ import annotations

import time

import numpy as np
import pytest

from lanepilot.base.codec import Header
from lanepilot.base.config import CaptureConfig
from lanepilot.base.messages import SerialDecision
from lanepilot.stages.capture.flow import InFlightWindow
from lanepilot.stages.capture.memory import MemorySource, inner_spec, is_memory_spec
from lanepilot.stages.capture.source import SourceError, SourceFrame
from lanepilot.stages.capture.sources import open_source
from lanepilot.stages.capture.step import open_configured


def _frames(n: int) -> list[SourceFrame]:
    return [SourceFrame(image=np.full((2, 2, 3), i, np.uint8)) for i in range(n)]


def test_memory_source_walks_back_and_forth_without_a_seam() -> None:
    source = MemorySource(_frames(4), 30.0, "test")
    served = [int(source.read().image[0, 0, 0]) for _ in range(10)]  # type: ignore[union-attr]
    assert served == [0, 1, 2, 3, 2, 1, 0, 1, 2, 3]
    source.close()
    assert source.read() is None


def test_memory_source_of_one_frame_repeats_it() -> None:
    source = MemorySource(_frames(1), None, "test")
    assert all(int(source.read().image[0, 0, 0]) == 0 for _ in range(3))  # type: ignore[union-attr]


def test_memory_spec_names_the_preloaded_source() -> None:
    assert is_memory_spec("memory") and is_memory_spec("Memory:road.mp4") and not is_memory_spec("memoryless.mp4")
    assert inner_spec("memory") == "synthetic" and inner_spec("memory:synthetic:3") == "synthetic:3"


def test_memory_frames_are_stored_at_the_working_size_with_their_truth() -> None:
    source, rate = open_configured(CaptureConfig(source="memory", width=160, height=120))
    first = source.read()
    assert first is not None and first.image.shape == (120, 160, 3) and first.truth_center is not None
    assert rate == 30.0
    second = source.read()
    assert second is not None and second.image is not first.image


def test_memory_of_a_missing_source_fails_like_the_source() -> None:
    with pytest.raises(SourceError, match="not found"):
        open_source("memory:no/such/video.mp4")


class FakeDecisions:
    def __init__(self, ids: list[int]) -> None:
        self.ids = ids

    def take(self, timeout: float | None) -> tuple[SerialDecision, int] | None:
        if not self.ids:
            time.sleep(timeout or 0.0)
            return None
        return SerialDecision(header=Header(frame_id=self.ids.pop(0))), 0


def test_window_lets_frames_through_while_few_are_in_flight() -> None:
    window = InFlightWindow(FakeDecisions([]), depth=2)
    window.wait_turn(1)
    window.wait_turn(2)
    assert window.stalls == 0


def test_window_waits_for_the_serial_stage_to_catch_up() -> None:
    inbox = FakeDecisions([1, 2])
    window = InFlightWindow(inbox, depth=2)
    window.wait_turn(4)
    assert window.decided == 2 and window.stalls == 0 and inbox.ids == []


def test_window_never_waits_for_ever_on_a_lost_decision() -> None:
    window = InFlightWindow(FakeDecisions([]), depth=2, stall_s=0.05)
    started = time.monotonic()
    window.wait_turn(3)
    assert window.stalls == 1 and time.monotonic() - started < 1.0
