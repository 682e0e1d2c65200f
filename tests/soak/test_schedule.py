"""The chaos schedule: seeded, covering every kind early, companions only from the background kinds."""

from __future__ import annotations

from lanepilot.perf.soak.faults import BACKGROUND, GAP_S, STAGES, TWO_BOARD, Schedule, fault_bag


def test_the_same_seed_gives_the_same_faults_and_another_seed_others() -> None:
    def names(seed: int) -> list[tuple[str, float, str | None]]:
        schedule = Schedule(seed)
        return [(f.name, f.duration_s, f.companion.name if f.companion else None)
                for f in (schedule.next_fault() for _ in range(40))]

    assert names(3) == names(3)
    assert names(3) != names(4)


def test_every_kind_on_every_target_comes_within_one_bag() -> None:
    schedule = Schedule(11)
    bag = fault_bag(two_boards=False)
    seen = {(f.kind, f.target) for f in (schedule.next_fault() for _ in range(len(bag)))}
    assert seen == set(bag)
    assert {("kill", s) for s in STAGES} | {("pause", s) for s in STAGES} <= seen
    assert not any(kind in TWO_BOARD for kind, _ in seen)


def test_two_boards_add_the_link_faults() -> None:
    assert {kind for kind, _ in fault_bag(two_boards=True)} >= set(TWO_BOARD)


def test_companions_are_background_faults_and_durations_are_bounded() -> None:
    schedule = Schedule(5)
    faults = [schedule.next_fault() for _ in range(200)]
    companions = [f.companion for f in faults if f.companion is not None]
    assert 30 <= len(companions) <= 110
    assert all(c.kind in BACKGROUND and c.companion is None for c in companions)
    assert all(f.kind not in BACKGROUND for f in faults if f.companion is not None)
    for fault in faults:
        if fault.kind in ("kill", "kill-hub"):
            assert fault.duration_s == 0
        else:
            assert 1.0 <= fault.duration_s <= 4.0
    gaps = [schedule.gap_s() for _ in range(100)]
    assert all(GAP_S[0] <= g <= GAP_S[1] for g in gaps)
