"""The bytes the serial stage wrote, cut into whole frames, for the lockstep clock's bookkeeping.

Lockstep needs to know which frames a read holds (a value? a stop?) without changing them: it keeps
the bytes as written and passes whole frames to the firmware. A frame is everything up to and
including the terminator; a read that ends mid-frame leaves the rest for the next read. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lanepilot.base.protocol import TERMINATOR, Decoder


@dataclass(frozen=True)
class WireFrame:
    raw: bytes
    value: int | None
    """The steering value it carries (0 = stop), or None for anything else (config, garbage)."""


@dataclass
class FrameSplitter:
    protocol: str
    _rest: bytes = field(default=b"", repr=False)

    def feed(self, data: bytes) -> list[WireFrame]:
        """Whole frames completed by ``data``, in order, each with its value."""
        buf = self._rest + data
        *whole, self._rest = buf.split(TERMINATOR)
        frames = []
        for body in whole:
            raw = body + TERMINATOR
            values = Decoder(self.protocol).feed(raw)
            frames.append(WireFrame(raw, values[-1] if values else None))
        return frames
