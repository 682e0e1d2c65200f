"""The firmware's own parser, PID, mixer and watchdog on the host, through ``liblpcore.so`` (ctypes), so the
simulated car is driven by the firmware's code and not a Python copy of it.
"""

from __future__ import annotations

import ctypes
from pathlib import Path


class HostCore:
    """The firmware's own parser, PID, mixer and watchdog, in-process through ``liblpcore.so``.

    For the simulator: the simulated car is driven by the firmware's code, not a Python copy of it. Time
    is an argument, as in the firmware: pass the simulation's clock in milliseconds.
    """

    def __init__(self, lib_path: Path, *, protocol: str = "framed", now_ms: int = 0) -> None:
        lib = ctypes.CDLL(str(lib_path))
        lib.lp_core_new.restype = ctypes.c_void_p
        lib.lp_core_new.argtypes = [ctypes.c_int, ctypes.c_uint32]
        lib.lp_core_free.argtypes = [ctypes.c_void_p]
        lib.lp_core_feed.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint32]
        lib.lp_core_tick.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
        i16p, intp, u32p = (ctypes.POINTER(t) for t in (ctypes.c_int16, ctypes.c_int, ctypes.c_uint32))
        lib.lp_core_motors.argtypes = [ctypes.c_void_p, i16p, i16p, intp]
        lib.lp_core_read_output.restype = ctypes.c_size_t
        lib.lp_core_read_output.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
        lib.lp_core_counters.argtypes = [ctypes.c_void_p, u32p, u32p, u32p, u32p]
        self._lib = lib
        self._core = lib.lp_core_new(0 if protocol == "paper" else 1, now_ms & 0xFFFFFFFF)

    def feed(self, data: bytes, now_ms: int) -> None:
        """Bytes from the Pi, received at ``now_ms``."""
        self._lib.lp_core_feed(self._core, data, len(data), now_ms & 0xFFFFFFFF)

    def tick(self, now_ms: int) -> None:
        """One pass of the sketch's loop: watchdog, PID at its sample time, telemetry."""
        self._lib.lp_core_tick(self._core, now_ms & 0xFFFFFFFF)

    def motors(self) -> tuple[int, int, bool]:
        """(left PWM, right PWM, enabled)."""
        left, right, enabled = ctypes.c_int16(), ctypes.c_int16(), ctypes.c_int()
        self._lib.lp_core_motors(self._core, ctypes.byref(left), ctypes.byref(right), ctypes.byref(enabled))
        return left.value, right.value, bool(enabled.value)

    def read_output(self) -> str:
        """Lines the firmware sent since the last call (ready, CFG/ERR, STAT)."""
        chunks = []
        buf = ctypes.create_string_buffer(512)
        while n := self._lib.lp_core_read_output(self._core, buf, len(buf)):
            chunks.append(buf.raw[:n].decode("ascii", "replace"))
        return "".join(chunks)

    def counters(self) -> dict[str, int]:
        """Accepted values, CRC errors, discarded partial frames and watchdog trips."""
        vals = [ctypes.c_uint32() for _ in range(4)]
        self._lib.lp_core_counters(self._core, *(ctypes.byref(v) for v in vals))
        return dict(zip(("values", "crc_errors", "discards", "watchdog_trips"), (v.value for v in vals), strict=True))

    def close(self) -> None:
        """Free the core."""
        if self._core:
            self._lib.lp_core_free(self._core)
            self._core = None

    def __enter__(self) -> HostCore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

