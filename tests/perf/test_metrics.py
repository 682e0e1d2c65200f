"""A run's memory figures from made-up samples: the footprint comes with the PSS and RSS read with it."""

from __future__ import annotations

from lanepilot.perf.configs import CONFIGURATIONS, PACED_30, RunSpec
from lanepilot.perf.metrics import measure
from lanepilot.perf.procfs import Memory
from lanepilot.perf.runner import RunResult
from lanepilot.perf.sampler import FootprintReading, Samples

S = 1_000_000_000
STAGES = ("capture", "preprocess", "hough", "tracking", "serial")


def _run(samples: Samples) -> RunResult:
    # 60 frames decided 0.1 s apart from t = 10 s: the steady part is 10.5 s to 15.9 s.
    records = [{"capture_ns": 10 * S + i * S // 10, "latency_ms": 0.0, "stage_ms": {}} for i in range(60)]
    spec = RunSpec(CONFIGURATIONS["peer"], "0,1", PACED_30, 60)
    return RunResult(spec, 9 * S, records, 60, {}, None, None, samples)


def _memory(mb: int) -> Memory:
    return Memory(pss_kb=mb * 1024, rss_kb=2 * mb * 1024)


def test_the_footprint_brings_the_memory_of_its_own_moment() -> None:
    processes = {"launcher": 10, "hub": 10, **dict.fromkeys(STAGES, 10)}
    grown = {key: _memory(mb * 3) for key, mb in processes.items()}  # later, everything three times bigger
    samples = Samples(memory={key: [(11 * S, _memory(mb)), (15 * S, _memory(mb * 3))]
                              for key, mb in processes.items()})
    samples.footprint = [
        FootprintReading(5 * S, grown, 999 * 1024, 999 * 1024),  # before the steady part: not this one
        FootprintReading(12 * S, {key: _memory(mb) for key, mb in processes.items()}, 100 * 1024, 90 * 1024),
        FootprintReading(15 * S, {"hub": grown["hub"]}, 50 * 1024, 40 * 1024),  # misses processes: not this one
    ]
    m = measure(_run(samples))
    assert m.footprint_mb == 90  # without the launcher: it is not the pipeline here
    assert (m.footprint_pss_mb, m.footprint_rss_mb) == (60, 120)  # six processes of 10 / 20 MB, at 12 s
    assert (m.pss_total_mb, m.rss_total_mb) == (180, 360)  # the last ordinary readings, at 15 s
    assert m.footprint_readings == [[180, 999, 360], [60, 90, 120], [30, 40, 60]], "every reading, as read"


def test_the_suite_reads_the_launchers_startup_line() -> None:
    from lanepilot.launch.startup import parse_startup, startup_line

    line = startup_line(5.0, 5.4, {"hub": 5.9, "hub-single": 5.9, "tracking": 7.25, "capture": 6.5}, 7.3)
    assert parse_startup("12:00:01  lanepilot I " + line) == {"hub": 0.9, "hub-single": 0.9, "capture": 1.5,
                                                              "tracking": 2.25}
