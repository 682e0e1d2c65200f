"""How long each bench should take, printed before it starts, so a user knows an hour from a minute.

Rough figures measured on the project's two-core machine: the pipeline takes about 22 ms of wall
time a frame in lockstep (a 6 fps run of the oval's 214 m, 2,504 frames: 60 s), a run costs some
seconds to start its processes, and a real-time run lasts as long as it drives. A loaded machine is
slower; the tables give every bench's real duration beside its estimate.
"""

from __future__ import annotations

from .closedloop import Case

__all__ = ["LOCKSTEP_S_PER_FRAME", "STARTUP_S", "case_seconds", "track_length_m"]

LOCKSTEP_S_PER_FRAME = 0.022
STARTUP_S = 8.0
REAL_S_PER_FRAME = 0.08
"""Eval on the dev frames: mostly reading the large TuSimple and CULane images."""
REAL_FRAMES, REAL_QUICK_FRAMES = 110, 30
SIMLABEL_S_PER_FRAME = 0.35
"""Rendering, writing and scoring one labelled sim frame (about 3 frames/s here)."""
SEQUENCE_S_PER_FRAME = 0.03
COST_S_PER_FRAME = 0.012


def track_length_m(case: Case) -> float:
    """The distance a case drives: its laps of the track (an open track: start to end)."""
    from lanepilot.sim.trackfile import load_track

    track = load_track(case.track)
    laps = track.laps if case.laps is None or not track.closed else case.laps
    return track.lap_length_m * laps


def case_seconds(case: Case) -> float:
    """Wall seconds for one closed-loop run: start-up, then real time or the lockstep frames."""
    from lanepilot.sim.options import BASE_PWM
    from lanepilot.sim.world import WorldParams

    sim_s = track_length_m(case) / WorldParams().vehicle.speed_at(BASE_PWM)
    if case.clock == "realtime":
        return STARTUP_S + sim_s
    return STARTUP_S + sim_s * case.fps * LOCKSTEP_S_PER_FRAME


def data_seconds(bench: str, quick: bool) -> float:
    """The benches on stored frames: a rough figure from their frame counts."""
    from .cost import QUICK_FRAMES as COST_QUICK
    from .cost import QUICK_RUNS, RUNS, SYNTHETIC_FRAMES
    from .sequence import QUICK_FRAMES as SEQUENCE_QUICK
    from .simsets import FRAMES, QUICK_FRAMES

    if bench == "real":
        return REAL_S_PER_FRAME * (REAL_QUICK_FRAMES if quick else REAL_FRAMES)
    if bench == "sim-labels":
        return SIMLABEL_S_PER_FRAME * (QUICK_FRAMES if quick else FRAMES)
    if bench == "sequence":
        return SEQUENCE_S_PER_FRAME * (SEQUENCE_QUICK if quick else SYNTHETIC_FRAMES)
    if bench == "cost":
        return COST_S_PER_FRAME * 2 * (QUICK_RUNS * COST_QUICK if quick else RUNS * SYNTHETIC_FRAMES)
    raise ValueError(f"not a bench on stored frames: {bench}")
