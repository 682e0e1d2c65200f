"""The world's pure parts: the car, lane departures, the firmware on the simulated clock, the wire."""

from __future__ import annotations

import math
import shutil

import pytest

from lanepilot.base.protocol import Encoder
from lanepilot.sim.firmware import Firmware, host_library
from lanepilot.sim.trackfile import parse_track
from lanepilot.sim.vehicle import Vehicle, VehicleParams
from lanepilot.sim.wire import FrameSplitter
from lanepilot.sim.world import World, WorldParams


def test_car_speed_and_turn_follow_the_papers_hardware() -> None:
    p = VehicleParams(mismatch=0.0, noise=0.0)
    assert p.top_speed_mps == pytest.approx(300 * 11.1 / 12 * 0.9 / 60 * math.pi * 0.12)
    assert p.speed_at(100) == pytest.approx(0.51, abs=0.01) and p.speed_at(20) == 0.0
    car = Vehicle(p, 0.0, 0.0, 0.0)
    for _ in range(3000):
        car.step(0.001, 100, 100, True)
    assert car.state.speed == pytest.approx(p.speed_at(100), rel=1e-3)
    assert car.state.y == pytest.approx(0.0, abs=1e-9)
    assert car.state.x == pytest.approx(p.speed_at(100) * (3.0 - p.time_constant_s), abs=0.005), "first-order lag"
    for _ in range(3000):
        car.step(0.001, 90, 110, True)
    omega = (p.speed_at(110) - p.speed_at(90)) / p.track_width_m
    assert car.state.psi == pytest.approx(omega * 3.0, rel=0.1), "a PWM split turns the car left"
    for _ in range(3000):
        car.step(0.001, 100, 100, False)
    assert car.state.speed < 0.01, "with the bridges off the car coasts to a stop"


def test_mismatch_makes_an_unsteered_car_drift() -> None:
    car = Vehicle(VehicleParams(mismatch=0.02, noise=0.0), 0.0, 0.0, 0.0)
    for _ in range(5000):
        car.step(0.001, 100, 100, True)
    assert car.state.psi > 0.05 and car.state.y > 0.05, "the stronger right motor turns it left"


@pytest.mark.parametrize(("lateral", "departed"), [(0.0, False), (0.11, False), (0.115, True), (-0.115, True)])
def test_a_departure_is_a_wheel_over_the_middle_of_the_tape(lateral: float, departed: bool) -> None:
    world = World(parse_track({"closed": False, "segments": [{"straight": 6.0}]}, "t"), WorldParams(), None)
    assert world.departure_limit == pytest.approx(0.275 - 0.15 - 0.0125)
    world.place(2.0, lateral, 0.0)
    assert world.progress.departed is departed
    assert world.progress.departures == int(departed)


@pytest.fixture(scope="module")
def lib():  # type: ignore[no-untyped-def]
    if shutil.which("g++") is None or shutil.which("make") is None:
        pytest.skip("g++/make not installed")
    return host_library()


def test_firmware_takes_bytes_at_their_simulated_time_and_ignores_repeats(lib) -> None:  # type: ignore[no-untyped-def]
    fw = Firmware(lib, "framed", pid=(1.0, 0.0, 0.0))
    enc = Encoder("framed")
    fw.schedule(enc.encode(40), at_ms=100)
    for t in range(1, 100):
        fw.step(t)
    assert fw.motors == (0, 0, False), "nothing before its time"
    fw.step(100)
    left, right, on = fw.motors
    assert on and right - left == 20
    fw.step(101)
    for _ in range(5):
        fw.schedule(enc.encode(40), at_ms=101)
    assert fw.motors == (left, right, True), "repeated keepalives change nothing but the watchdog"
    for t in range(102, 700):
        fw.step(t)
    assert fw.motors[2] is False and fw.counters()["watchdog_trips"] == 1, "500 ms of silence stops it"
    fw.close()


def test_wire_frames_are_cut_whole_across_reads() -> None:
    enc = Encoder("framed")
    data = enc.encode(50) + enc.encode(0) + enc.encode(61)
    split = FrameSplitter("framed")
    first = split.feed(data[:13])
    rest = split.feed(data[13:])
    assert [f.value for f in first] == [50] and [f.value for f in rest] == [0, 61]
    assert b"".join(f.raw for f in first + rest) == data
    assert [f.value for f in FrameSplitter("paper").feed(b"50\n7\n99\n")] == [50, None, 99]
