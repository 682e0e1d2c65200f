"""The recording's options as the command line gives them: sizes, splits, compressions, topics left out.

Apart from the recorder, which needs mcap and zenoh, so that building ``lanepilot``'s argument parser
(and with it every ``lanepilot run``) loads neither.
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass

NOT_RECORDED = frozenset({"view"})
"""Recorded only when asked for (``--topics``): subscribing would make the view render for nobody."""
COMPRESSION_NAMES = ("zstd", "lz4", "none")
_SIZE = re.compile(r"^(\d+(?:\.\d+)?)\s*([kmg]i?b?|b)?$", re.IGNORECASE)
_DURATION = re.compile(r"^(\d+(?:\.\d+)?)\s*(s|min|h)$", re.IGNORECASE)


def parse_size(text: str) -> int:
    """``500M``, ``2G``, ``64k`` or plain bytes; K/M/G are powers of 1024."""
    match = _SIZE.match(text.strip())
    if not match:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a size such as 500M or 2G")
    unit = (match.group(2) or "b")[0].lower()
    return int(float(match.group(1)) * {"b": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30}[unit])


@dataclass(frozen=True)
class Split:
    bytes: int = 0
    seconds: float = 0.0


def parse_split(text: str) -> Split:
    """A part size (``100M``) or a part duration (``60s``, ``5min``, ``1h``)."""
    match = _DURATION.match(text.strip())
    if match:
        seconds = float(match.group(1)) * {"s": 1, "min": 60, "h": 3600}[match.group(2).lower()]
        return Split(seconds=seconds)
    try:
        return Split(bytes=parse_size(text))
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a size (100M) or a duration (60s, 5min)") from None
