"""Process replay: re-run stage steps on a recording's inputs and diff their outputs with the recorded ones.

Each stage is fed its own recorded input (hough the recorded edges, tracking the recorded lanes), so a
difference points at one stage rather than at everything downstream of it. A recording made without a
stage's input (edge maps of someone else's video are not kept in the repository's references) has it
computed from the topic before it by the upstream stage's own step, which is then not itself compared.
A live stage keeps only the newest input, so it skips some; the recorded outputs say which frames it
processed, and exactly those inputs are fed, in recorded order, which keeps stateful stages (tracking's
Kalman filters, serial's change detection) on the live sequence. Timing-only fields (write time,
keepalive reasons) are not compared; floats are compared within tolerances, counts and enums exactly.

The steps are the very objects the stage processes run (``stages/*/step.py``); serial's is its pure
core driven by the recorded decision times, so no port is opened.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lanepilot.base.codec import STAGES, Message
from lanepilot.base.config import AppConfig
from lanepilot.base.messages import CONTROL_COMMANDS, Control, Edges, Lanes, SerialDecision, Steering
from lanepilot.bus.topics import FRAMES, TOPICS
from lanepilot.bus.wiring import BY_NAME, STAGE_IO
from lanepilot.launch.recording import Recorded

log = logging.getLogger("replay")


IGNORED: dict[str, frozenset[str]] = {
    "decisions": frozenset({"sent", "reason", "write_ns"}),
}
"""Fields that depend on when things happened, not on what the stage computed."""

DEFAULT_TOLERANCES: dict[str, float] = {
    "float": 1e-4,
    "edges.data": 0.0,
}
"""``float``: absolute tolerance of every float field (px, slope); ``TOPIC.FIELD`` overrides one field.
``edges.data`` is the fraction of edge pixels allowed to differ."""

Step = Callable[[Message], Message]


class SerialReplayStep:
    """The serial stage's decisions from its pure core, at the times the live stage made them."""

    def __init__(self, config: AppConfig, decision_times: dict[int, int]) -> None:
        from lanepilot.stages.serial.core import SerialCore
        from lanepilot.stages.serial.stage import paced_fps
        from lanepilot.stages.serial.staleness import StaleRule

        cfg = config.serial
        armed = cfg.armed or not cfg.port
        stale = StaleRule.from_config(cfg.stale_periods, cfg.stale_min_ms, cfg.stale_max_ms,
                                      paced_fps(config.capture))
        self.core = SerialCore(keepalive_ns=cfg.keepalive_ms * 1_000_000, stale=stale, armed=armed)
        self._times = decision_times

    def control(self, msg: Control) -> None:
        getattr(self.core, CONTROL_COMMANDS[msg.command])()

    def __call__(self, steering: Message) -> Message:
        assert isinstance(steering, Steering)
        now = self._times[steering.header.frame_id]
        decision = self.core.on_steering(steering.position, steering.stop, steering.width, now)
        if decision.send:
            self.core.sent(decision.value, now)
        return SerialDecision(header=steering.header.derive(), value=decision.value, sent=decision.send,
                              reason=decision.reason_index, armed=self.core.armed, write_ns=now,
                              truth_center=steering.truth_center, truth_row=steering.truth_row)


def source_frames(config: AppConfig, source: str, last_frame: int) -> Iterator[Recorded]:
    """Frames 1..last_frame re-read from a deterministic source (a video file, the synthetic road) with
    the capture stage's own code, for a recording made without its frames (50-300x smaller)."""
    from lanepilot.base.lifecycle import StopFlag
    from lanepilot.stages.capture.step import open_configured, paced_frames

    cfg = dataclasses.replace(config.capture, source=source, max_rate=True, max_frames=last_frame, loop=False)
    opened, rate = open_configured(cfg)
    key = FRAMES.key(config.vehicle)
    with opened:
        for index, frame in enumerate(paced_frames(opened, rate, cfg, StopFlag())):
            yield Recorded(key, config.vehicle, FRAMES, frame.encode(), 0, -1 - index)


def make_step(stage: str, config: AppConfig, outputs: dict[int, Recorded]) -> Step:
    spec = BY_NAME.get(stage)
    if spec is not None and spec.step is not None:
        return spec.build_step(config)
    if stage == "serial":
        serial = STAGES.index("serial")
        times = {fid: rec.decode().header.stamps[serial] for fid, rec in outputs.items()}
        return SerialReplayStep(config, times)
    raise ValueError(f"stage {stage!r} cannot be replayed; choose from {', '.join(STAGE_IO)}")


@dataclass
class Difference:
    frame: int
    field: str
    recorded: Any
    replayed: Any


@dataclass
class StageResult:
    stage: str
    compared: int = 0
    differing_frames: int = 0
    not_processed_live: int = 0
    missing_inputs: int = 0
    differences: list[Difference] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.compared > 0 and self.differing_frames == 0 and (
            self.missing_inputs == 0 or self.stage in ("preprocess", "hough"))

    def summary(self) -> str:
        text = (f"{self.stage}: {self.compared} frames compared, {self.differing_frames} differ, "
                f"{self.not_processed_live} inputs skipped live, "
                f"{self.missing_inputs} outputs without a recorded input")
        return text + (" -> OK" if self.ok else " -> FAIL")

    def to_dict(self) -> dict[str, Any]:
        return {"stage": self.stage, "ok": self.ok, "compared": self.compared,
                "differing_frames": self.differing_frames, "not_processed_live": self.not_processed_live,
                "missing_inputs": self.missing_inputs,
                "differences": [vars(d) for d in self.differences[:50]]}


def _tolerance(tolerances: dict[str, float], topic: str, name: str) -> float:
    return tolerances.get(f"{topic}.{name}", tolerances["float"])


def _same_float(a: float | None, b: float | None, atol: float) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(a, b, rel_tol=0.0, abs_tol=atol)


def diff_messages(topic: str, recorded: Message, replayed: Message, tolerances: dict[str, float]) -> list[Difference]:
    """The fields of two messages of one type that differ beyond tolerance."""
    spec = recorded.SPEC
    frame = recorded.header.frame_id
    ignored = IGNORED.get(topic, frozenset())
    out: list[Difference] = []
    for f in spec.fields:
        if f.name in ignored:
            continue
        a, b = getattr(recorded, f.name), getattr(replayed, f.name)
        same = _same_float(a, b, _tolerance(tolerances, topic, f.name)) if f.fmt == "d" else a == b
        if not same:
            out.append(Difference(frame, f.name, a, b))
    if spec.blob and spec.blob not in ignored:
        out.extend(_diff_blob(topic, recorded, replayed, tolerances))
    return out


def _diff_blob(topic: str, recorded: Message, replayed: Message, tolerances: dict[str, float]) -> list[Difference]:
    name = recorded.SPEC.blob
    assert name is not None
    frame = recorded.header.frame_id
    if isinstance(recorded, Edges) and isinstance(replayed, Edges):
        a, b = recorded.image() > 0, replayed.image() > 0
        if a.shape != b.shape:
            return [Difference(frame, name, a.shape, b.shape)]
        fraction = float(np.count_nonzero(a != b)) / a.size
        if fraction > _tolerance(tolerances, topic, name):
            return [Difference(frame, name, f"{int(a.sum())} edge px", f"{fraction:.4%} of pixels differ")]
        return []
    if isinstance(recorded, Lanes):
        a_seg = np.frombuffer(recorded.segments, dtype=np.int16).reshape(-1, 4)
        b_seg = np.frombuffer(getattr(replayed, name), dtype=np.int16).reshape(-1, 4)
        if a_seg.shape != b_seg.shape or not np.array_equal(a_seg, b_seg):
            return [Difference(frame, name, f"{len(a_seg)} segments", f"{len(b_seg)} segments (or moved)")]
        return []
    if getattr(recorded, name) != getattr(replayed, name):
        return [Difference(frame, name, "blob", "differs")]
    return []


def with_missing_inputs(records: list[Recorded], stages: list[str], config: AppConfig) -> list[Recorded]:
    """``records`` plus, for each compared stage whose input topic was not recorded, that input made by
    the upstream step from the topic before it, placed just after its source message."""
    present = {r.topic.name for r in records}
    makers: dict[str, Step] = {}
    for stage in stages:
        needed = STAGE_IO[stage][0]
        upstream = next((s for s, (src, sink) in STAGE_IO.items() if sink == needed), None)
        if needed in present or upstream is None or STAGE_IO[upstream][0] not in present:
            continue
        if upstream in stages:
            raise ValueError(f"{upstream} cannot be compared: the recording has no {needed}")
        makers[STAGE_IO[upstream][0]] = make_step(upstream, config, {})
        log.info("%s: no %s in the recording; made from its %s by the %s step", stage, needed,
                 STAGE_IO[upstream][0], upstream)
    if not makers:
        return records
    filled: list[Recorded] = []
    for rec in records:
        filled.append(rec)
        step = makers.get(rec.topic.name)
        if step is not None:
            sink = TOPICS[next(sk for src, sk in STAGE_IO.values() if src == rec.topic.name)]
            made = step(rec.decode())
            filled.append(Recorded(sink.key(rec.vehicle), rec.vehicle, sink, made.encode(), rec.log_time_ns, rec.index))
    return filled


def compare(records: Iterable[Recorded], stages: list[str], config: AppConfig,
            tolerances: dict[str, float] | None = None) -> list[StageResult]:
    """Re-run ``stages`` on the recording and diff; the recording is read into memory once."""
    tol = {**DEFAULT_TOLERANCES, **(tolerances or {})}
    for stage in stages:
        if stage not in STAGE_IO:
            raise ValueError(f"stage {stage!r} cannot be replayed; choose from {', '.join(STAGE_IO)}")
    wanted = {t for s in stages for t in STAGE_IO[s]} | {"control"}
    ordered = [r for r in with_missing_inputs(list(records), stages, config) if r.topic.name in wanted]
    outputs: dict[str, dict[int, Recorded]] = defaultdict(dict)
    for rec in ordered:
        if rec.topic.name in {STAGE_IO[s][1] for s in stages}:
            outputs[rec.topic.name][rec.decode().header.frame_id] = rec
    results = {s: StageResult(s) for s in stages}
    steps = {s: make_step(s, config, outputs[STAGE_IO[s][1]]) for s in stages}
    fed: dict[str, set[int]] = defaultdict(set)
    for rec in ordered:
        if rec.topic.name == "control":
            serial = steps.get("serial")
            if isinstance(serial, SerialReplayStep):
                control = rec.decode()
                assert isinstance(control, Control)
                serial.control(control)
            continue
        for stage in stages:
            source, sink = STAGE_IO[stage]
            if rec.topic.name != source:
                continue
            msg = rec.decode()
            frame = msg.header.frame_id
            recorded = outputs[sink].get(frame)
            if recorded is None:
                results[stage].not_processed_live += 1
                continue
            fed[stage].add(frame)
            replayed = steps[stage](msg)
            found = diff_messages(sink, recorded.decode(), replayed, tol)
            results[stage].compared += 1
            if found:
                results[stage].differing_frames += 1
                results[stage].differences.extend(found)
    for stage in stages:
        results[stage].missing_inputs = len(set(outputs[STAGE_IO[stage][1]]) - fed[stage])
    return [results[s] for s in stages]
