"""What every frame source is: ``FrameSource`` (read until None, then close), the frame it gives, its
one-line error, and the resize to the working size that every caller of a source applies."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from types import TracebackType

import cv2
import numpy as np


@dataclass
class SourceFrame:
    """One decoded frame and what the source knows about it.

    `truth_center` is the true lane centre as a fraction of the width at the row `truth_row_fraction` of
    the height (only synthetic sources know it), so tests can score the pipeline end to end.
    `source_time_ns` is the source's own stamp (picamera2 SensorTimestamp); None when it has none, and
    then the shell stamps the capture time itself.
    """

    image: np.ndarray
    truth_center: float | None = None
    truth_row_fraction: float | None = None
    source_time_ns: int | None = None


class SourceError(Exception):
    """A source cannot be opened or has failed; the message is one line meant for the user."""


class FrameSource(ABC):
    """What the capture shell reads from: `read()` until None, then `close()`.

    `nominal_fps` is the source's own rate (video FPS, camera FPS, synthetic rate), or None when it has
    none (image folders), in which case the shell falls back to its configured rate.
    """

    nominal_fps: float | None = None
    description: str = "source"

    @abstractmethod
    def read(self) -> SourceFrame | None:
        """The next frame, or None at the end of the input. May raise SourceError if the device fails."""

    @abstractmethod
    def close(self) -> None:
        """Release the device or file; safe to call twice."""

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __iter__(self) -> Iterator[SourceFrame]:
        while (frame := self.read()) is not None:
            yield frame


def resize_to(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Scale to the working size with INTER_AREA (least aliasing when shrinking); no copy if already there."""
    if image.shape[1] == width and image.shape[0] == height:
        return image
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
