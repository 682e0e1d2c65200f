"""The firmware in the loop: its host build (``liblpcore.so``) on the simulated clock.

``host_library`` builds the library for the firmware sources as they are now (so a change of the
defaults in ``firmware/src/lp_config.h`` is what the next run drives with), once per source version
and under a file lock, so parallel runs never load a half-written library.

``Firmware`` wraps ``HostCore``: bytes from the Pi are scheduled at a simulated time and fed when the
clock gets there; every millisecond the sketch's loop (watchdog, PID at its sample time, telemetry)
ticks *before* that millisecond's bytes are fed, so a value received at a PID sample is applied at
the next sample, as on the board when the loop just ran. Duplicated keepalive frames then change
nothing but the watchdog.
"""

from __future__ import annotations

import fcntl
import hashlib
import heapq
import itertools
import logging
from pathlib import Path

from lanepilot.base.protocol import Encoder
from lanepilot.firmware.hostlib import HostCore
from lanepilot.firmware.toolchain import build_host_lib, default_build_dir, firmware_dir

log = logging.getLogger(__name__)

PID_KEYS = ("P", "I", "D")


def _sources_digest() -> str:
    fw = firmware_dir()
    digest = hashlib.sha256()
    for path in sorted([*fw.glob("src/*"), *fw.glob("host/*"), fw / "Makefile"]):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def host_library(build_root: Path | None = None) -> Path:
    """``liblpcore.so`` built from the current firmware sources (cached by their digest)."""
    root = (build_root or default_build_dir()).resolve()
    root.mkdir(parents=True, exist_ok=True)
    out = root / f"host-{_sources_digest()}"
    lib = out / "host" / "liblpcore.so"
    with (root / "host-lib.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not lib.exists():
            log.info("building the firmware host library in %s", out)
            build_host_lib(out)
    return lib


class Firmware:
    """The firmware core with a queue of timed bytes; advance it one millisecond at a time."""

    def __init__(self, lib: Path, protocol: str, pid: tuple[float, float, float] | None = None) -> None:
        self.core = HostCore(lib, protocol=protocol, now_ms=0)
        self.protocol = protocol
        self.now_ms = 0
        self._queue: list[tuple[int, int, bytes]] = []
        self._order = itertools.count()
        self._left = self._right = 0
        self._enabled = False
        if pid is not None:
            self.configure_pid(pid)

    def configure_pid(self, pid: tuple[float, float, float]) -> None:
        """Set Kp, Ki, Kd with the firmware's own config frames, as at reset (framed protocol only)."""
        if self.protocol != "framed":
            raise ValueError("gains can only be set over the framed protocol")
        encoder = Encoder("framed")
        encoder.seq = 0xF0
        for key, value in zip(PID_KEYS, pid, strict=True):
            self.core.feed(encoder.encode_config(key, float(value)), self.now_ms)
        self._refresh()

    def schedule(self, data: bytes, at_ms: int) -> None:
        """Bytes that reach the UART at ``at_ms`` (fed now if that is not in the future)."""
        if not data:
            return
        if at_ms <= self.now_ms:
            self.core.feed(data, self.now_ms)
            self._refresh()
        else:
            heapq.heappush(self._queue, (at_ms, next(self._order), data))

    def step(self, now_ms: int) -> None:
        """One millisecond: the loop's tick, then the bytes due now."""
        self.now_ms = now_ms
        self.core.tick(now_ms)
        while self._queue and self._queue[0][0] <= now_ms:
            self.core.feed(heapq.heappop(self._queue)[2], now_ms)
        self._refresh()

    def _refresh(self) -> None:
        self._left, self._right, self._enabled = self.core.motors()

    @property
    def motors(self) -> tuple[int, int, bool]:
        return self._left, self._right, self._enabled

    def output(self) -> bytes:
        """Lines the firmware sent to the Pi since the last call (ready, CFG, STAT)."""
        return self.core.read_output().encode("ascii", "replace")

    def counters(self) -> dict[str, int]:
        return self.core.counters()

    def close(self) -> None:
        self.core.close()
