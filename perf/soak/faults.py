"""The chaos schedule: which fault comes next, on what, for how long. Pure and seeded, so a failing run
can be replayed fault for fault with the same ``--seed``.

Faults come from a shuffled bag holding every kind on every target, so a run short enough for CI still
meets each kind, and a long one meets each many times. A third of the faults bring a background fault
(a CPU hog or garbage on the bus) with them, so faults also come together.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

STAGES = ("capture", "preprocess", "hough", "tracking", "serial")

KILL = "kill"
PAUSE = "pause"
KILL_HUB = "kill-hub"
PORT = "port"
GARBAGE = "garbage"
HOG = "hog"
ESTOP = "estop"
DISARM = "disarm"
LINK_CUT = "link-cut"
THROTTLE = "throttle"

REMOVES_STEERING = frozenset({KILL, PAUSE, ESTOP, DISARM, LINK_CUT})
"""Faults after which the car has no fresh steering (or must not use it): each must end in a stop. A
throttled link still delivers frames, late and few: its stop is measured and reported, not required
(the serial stage on board B cannot tell a late frame from board A's clock; see docs/soak.md)."""
BACKGROUND = (HOG, GARBAGE)
TWO_BOARD = (LINK_CUT, THROTTLE)
"""Between two boards: the link cut (a pulled cable), and throttled to 1 Mbit/s, far below the frames'
rate (tc's tbf; the loss and delay of netem need sch_netem, which this kernel and CI's lack)."""
COMPANION_CHANCE = 1 / 3
GAP_S = (3.0, 8.0)


@dataclass(frozen=True)
class Fault:
    index: int
    kind: str
    target: str
    """The stage for kill and pause; the hub for kill-hub (``hub@A``, ``hub@B`` on two boards); '' otherwise."""
    duration_s: float
    """How long the fault lasts (a pause, an unplugged port, a hog); 0 for a kill."""
    companion: Fault | None = None
    """A background fault started at the same moment."""

    @property
    def name(self) -> str:
        return f"{self.kind}:{self.target}" if self.target else self.kind

    @property
    def removes_steering(self) -> bool:
        return self.kind in REMOVES_STEERING


def fault_bag(two_boards: bool) -> list[tuple[str, str]]:
    """Every kind of fault on every target, once."""
    bag = [(KILL, s) for s in STAGES] + [(PAUSE, s) for s in STAGES]
    bag += [(PORT, ""), (GARBAGE, ""), (HOG, ""), (ESTOP, ""), (DISARM, "")]
    if two_boards:
        bag += [(KILL_HUB, "hub@A"), (KILL_HUB, "hub@B")] + [(kind, "") for kind in TWO_BOARD]
    else:
        bag.append((KILL_HUB, "hub"))
    return bag


def _duration(kind: str, rng: random.Random) -> float:
    if kind in (KILL, KILL_HUB):
        return 0.0
    if kind == GARBAGE:
        return 2.0
    if kind in (HOG, THROTTLE):
        return round(rng.uniform(2.0, 4.0), 2)
    return round(rng.uniform(1.0, 3.0), 2)


class Schedule:
    """An endless, seeded stream of faults and the quiet gaps between them."""

    def __init__(self, seed: int, two_boards: bool = False) -> None:
        self._rng = random.Random(seed)
        self._two_boards = two_boards
        self._pending: list[tuple[str, str]] = []
        self._count = 0

    def next_fault(self) -> Fault:
        if not self._pending:
            self._pending = fault_bag(self._two_boards)
            self._rng.shuffle(self._pending)
        kind, target = self._pending.pop()
        companion = None
        if kind not in BACKGROUND and self._rng.random() < COMPANION_CHANCE:
            other = self._rng.choice(BACKGROUND)
            companion = Fault(-1, other, "", _duration(other, self._rng))
        fault = Fault(self._count, kind, target, _duration(kind, self._rng), companion)
        self._count += 1
        return fault

    def gap_s(self) -> float:
        return round(self._rng.uniform(*GAP_S), 2)
