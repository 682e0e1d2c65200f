"""The ``memory`` source: frames decoded into memory first, then served without end.

The perf suite measures the pipeline, not a decoder: with ``--source memory`` (the synthetic road) or
``memory:SPEC`` (any other source) the first ``MEMORY_FRAMES`` frames are read, resized to the working
size once, and handed out again and again at no cost, so an unthrottled run is limited by the stages
alone. Frames are served forwards, then backwards (0, 1, ..., n-1, n-2, ..., 1, 0, 1, ...): the road
moves back and forth smoothly instead of jumping at a seam, so tracking does the same work as on a
real sequence. At 320x240 the buffer is 64 x 230 KB, about 15 MB.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .source import FrameSource, SourceError, SourceFrame, resize_to

MEMORY_PREFIX = "memory"
MEMORY_FRAMES = 64
DEFAULT_INNER = "synthetic"


def is_memory_spec(spec: str) -> bool:
    lowered = spec.strip().lower()
    return lowered == MEMORY_PREFIX or lowered.startswith(MEMORY_PREFIX + ":")


def inner_spec(spec: str) -> str:
    """The source a ``memory[:SPEC]`` spec preloads; the synthetic road when none is named."""
    _, _, tail = spec.strip().partition(":")
    return tail.strip() or DEFAULT_INNER


def _bounce(index: int, count: int) -> int:
    """Position ``index`` of the endless forward-backward walk over ``count`` frames."""
    if count == 1:
        return 0
    period = 2 * (count - 1)
    step = index % period
    return step if step < count else period - step


class MemorySource(FrameSource):
    """Preloaded frames at the working size, served back and forth for ever."""

    def __init__(self, frames: list[SourceFrame], fps: float | None, description: str) -> None:
        if not frames:
            raise SourceError(f"memory source: {description} gave no frames")
        self._frames = frames
        self._next = 0
        self._closed = False
        self.nominal_fps = fps
        self.description = f"memory ({len(frames)} frames of {description})"

    @classmethod
    def preload(cls, open_inner: Callable[[], FrameSource], size: tuple[int, int] | None,
                count: int = MEMORY_FRAMES) -> MemorySource:
        """Read up to ``count`` frames from the source ``open_inner`` opens, resized to ``size``."""
        frames: list[SourceFrame] = []
        with open_inner() as inner:
            while len(frames) < count and (shot := inner.read()) is not None:
                image = shot.image if size is None else resize_to(shot.image, *size)
                frames.append(SourceFrame(image=np.ascontiguousarray(image), truth_center=shot.truth_center,
                                          truth_row_fraction=shot.truth_row_fraction))
            fps, description = inner.nominal_fps, inner.description
        return cls(frames, fps, description)

    def read(self) -> SourceFrame | None:
        if self._closed:
            return None
        frame = self._frames[_bounce(self._next, len(self._frames))]
        self._next += 1
        return frame

    def close(self) -> None:
        self._closed = True
