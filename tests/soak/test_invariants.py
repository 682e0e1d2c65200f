"""The chaos invariants on made-up wire logs: each rule passes what it should and fails what it should."""

from __future__ import annotations

from lanepilot.perf.soak.arduino import MotorChange
from lanepilot.perf.soak.chaos import FaultRecord
from lanepilot.perf.soak.faults import Fault
from lanepilot.perf.soak.invariants import judge, judge_all, motors_off_at, unsafe_outside


def _driving(start: float, end: float, value: int = 40, period: float = 0.033) -> list[tuple[float, int]]:
    values, t = [], start
    while t < end:
        values.append((round(t, 3), value))
        t += period
    return values


def _record(kind: str, started: float, recovered: float | None, target: str = "") -> FaultRecord:
    return FaultRecord(Fault(0, kind, target, 1.0), started, ended_s=started + 1.0, recovered_s=recovered)


def test_a_kill_that_stops_in_time_and_resumes_passes() -> None:
    values = _driving(0, 10.0) + [(10.15, 0), (10.25, 0)] + _driving(11.5, 14.0)
    motors = [MotorChange(0.0, True, 100, 100), MotorChange(10.155, False, 0, 0), MotorChange(11.51, True, 90, 110)]
    result = judge(_record("kill", 10.0, 11.0, "tracking"), values, motors, [], 0.0, 14.0)
    assert result.ok, result.failures
    assert 150 <= result.stop_ms <= 160 and result.wire_stop_ms == 150.0
    assert 490 <= result.resume_ms <= 510


def test_a_stop_later_than_the_bound_fails() -> None:
    values = _driving(0, 10.0) + [(10.4, 0)] + _driving(11.5, 14.0)
    motors = [MotorChange(0.0, True, 100, 100), MotorChange(10.4, False, 0, 0), MotorChange(11.5, True, 100, 100)]
    result = judge(_record("pause", 10.0, 11.0, "serial"), values, motors, [], 0.0, 14.0)
    assert not result.ok
    assert any("stop after 400 ms" in f for f in result.failures)


def test_motors_that_never_stop_fail_a_fault_that_removes_steering() -> None:
    values = _driving(0, 14.0)
    motors = [MotorChange(0.0, True, 100, 100)]
    result = judge(_record("kill", 10.0, 11.0, "hough"), values, motors, [], 0.0, 14.0)
    assert "the motors never stopped" in result.failures


def test_a_hog_needs_no_stop() -> None:
    values = _driving(0, 14.0)
    motors = [MotorChange(0.0, True, 100, 100)]
    result = judge(_record("hog", 10.0, 12.0), values, motors, [], 0.0, 14.0)
    assert result.ok, result.failures
    assert result.stop_ms is None


def test_driving_commands_during_an_emergency_stop_fail() -> None:
    values = _driving(0, 10.0) + [(10.05, 0), (10.5, 30), (10.6, 0)] + _driving(12.1, 14.0)
    motors = [MotorChange(0.0, True, 100, 100), MotorChange(10.05, False, 0, 0), MotorChange(10.5, True, 80, 120),
              MotorChange(10.6, False, 0, 0), MotorChange(12.1, True, 100, 100)]
    result = judge(_record("estop", 10.0, 12.0), values, motors, [], 0.0, 14.0)
    assert result.held_violations == 1
    assert not result.ok


def test_no_resume_and_no_recovery_fail() -> None:
    values = _driving(0, 10.0) + [(10.1, 0)]
    motors = [MotorChange(0.0, True, 100, 100), MotorChange(10.1, False, 0, 0)]
    never = judge(_record("kill", 10.0, 11.0, "capture"), values, motors, [], 0.0, 14.0)
    assert "commands never resumed" in never.failures
    lost = judge(_record("kill", 10.0, None, "capture"), values, motors, [], 0.0, 14.0)
    assert "never recovered" in lost.failures


def test_unsafe_bytes_are_charged_to_the_fault_they_came_in() -> None:
    values = _driving(0, 10.0) + [(10.1, 0)] + _driving(11.2, 30.0)
    motors = [MotorChange(0.0, True, 100, 100), MotorChange(10.1, False, 0, 0), MotorChange(11.2, True, 1, 1)]
    records = [_record("kill", 10.0, 11.0, "capture"), _record("hog", 20.0, 22.0)]
    unsafe = [(12.0, "rejected bytes"), (5.0, "before any fault")]
    first, second = judge_all(records, values, motors, unsafe, 0.0, 30.0)
    assert first.unsafe == 1 and not first.ok
    assert second.unsafe == 0 and second.ok
    assert unsafe_outside(records, unsafe, 30.0) == ["before any fault"]


def test_motors_already_off_count_as_stopped_at_once() -> None:
    motors = [MotorChange(0.0, True, 1, 1), MotorChange(5.0, False, 0, 0)]
    assert motors_off_at(motors, 6.0, 7.0) == 6.0
    assert motors_off_at(motors, 4.0, 4.5) is None


def test_a_run_without_faults_has_no_fault_results() -> None:
    assert judge_all([], _driving(0, 5.0), [MotorChange(0.0, True, 1, 1)], [], 0.0, 5.0) == []
