"""What the suite measures: configurations, core pinnings, pacings and run lengths, each named once."""

from __future__ import annotations

from dataclasses import dataclass

from lanepilot.perf.launch import Pacing

BUS_HOPS = 4
"""capture -> preprocess -> hough -> tracking -> serial: four bus hops in every multi-process layout."""


@dataclass(frozen=True)
class Configuration:
    name: str
    doc: str
    in_process: bool = False
    topology: str = "router"
    two_board: bool = False
    hog: bool = False
    """A busy process on each of the run's cores, at the normal priority, for the whole run."""
    sets: tuple[str, ...] = ()
    """Config overrides (``--set``) of the run, for the scheduling variants."""

    @property
    def hops(self) -> int:
        return 0 if self.in_process else BUS_HOPS

    @property
    def label(self) -> str:
        """Its name, marked "(default)" when it is what ``lanepilot run`` does on one board: read from the
        config, so the suite's tables can never call another layout the default."""
        return f"{self.name} (default)" if self.name == default_configuration() else self.name


def default_configuration() -> str:
    """The configuration ``lanepilot run`` runs without flags: its one-board topology."""
    from lanepilot.base.config import load_config

    return load_config().bus.topology


IN_PROCESS = Configuration("in-process", "the same stage steps in one process, no bus (the reference)",
                           in_process=True)
CONFIGURATIONS: dict[str, Configuration] = {c.name: c for c in (
    IN_PROCESS,
    Configuration("router", "five stage processes, clients of the board's Zenoh router"),
    Configuration("peer", "five stage processes in a Zenoh peer mesh (--topology peer)", topology="peer"),
    Configuration("two-board", "board A (capture, preprocess) and board B in network namespaces, "
                  "routers linked by mutual TLS", two_board=True),
    Configuration("peer+hog", "the peer mesh beside a busy process on each core, with the default scheduling "
                  "(the stages in the real-time round-robin class)", topology="peer", hog=True),
    Configuration("peer+hog-nice", "the same with the stages at nice -5 (serial -10) instead",
                  topology="peer", hog=True, sets=("scheduling.policy=nice",)),
    Configuration("peer+hog-nosched", "the same with every stage at nice 0, the hog's priority",
                  topology="peer", hog=True,
                  sets=("scheduling.policy=nice", "scheduling.nice=0", "scheduling.serial_nice=0")),
)}

FLOOR_SIZES: tuple[int, ...] = (200, 76_800)
"""Bare-Zenoh payloads: a small message (lanes, steering, decisions) and a 320x240 one-byte map (gray
frames, edges)."""

PINNINGS: tuple[str, ...] = ("0,1", "0")
"""taskset -c lists: two cores, and one core (roughly a Pi with the other cores busy)."""

MAX = Pacing(None)
PACED_30 = Pacing(30.0)
PACED_90 = Pacing(90.0)
PACINGS: tuple[Pacing, ...] = (MAX, PACED_30, PACED_90)


@dataclass(frozen=True)
class Lengths:
    """Frames per run at each pacing."""

    max_rate: int
    paced_30: int
    paced_90: int
    floor_s: float
    """Seconds of the bare-Zenoh floor measurement, per payload size."""
    footprint_s: float = 2.0
    """Seconds between two footprint readings (root only; each costs about 25 ms of CPU a process, on
    the cores measured)."""

    def frames(self, pacing: Pacing) -> int:
        return {MAX: self.max_rate, PACED_30: self.paced_30, PACED_90: self.paced_90}[pacing]


FULL = Lengths(max_rate=2000, paced_30=360, paced_90=1800, floor_s=6.0)
"""12 s at 30 fps gives a p99 from 300+ steady frames; 20 s at 90 fps resolves 0.1 % of drops."""
QUICK = Lengths(max_rate=100, paced_30=45, paced_90=45, floor_s=1.5, footprint_s=1.0)
"""A smoke run: every measurement, none of it meaningful as a figure. The steady part of a run at 30 fps
is about a second, so the footprint is read every second, for a reading to fall inside it now and then
and for every run to have some."""


@dataclass(frozen=True)
class RunSpec:
    configuration: Configuration
    cpus: str
    pacing: Pacing
    frames: int
    footprint_s: float = 2.0

    @property
    def label(self) -> str:
        return f"{self.configuration.name}-cpu{self.cpus.replace(',', '')}-{self.pacing.name}"
