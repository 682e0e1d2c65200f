"""Lane line geometry: the conventions hough and tracking share must hold exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lanepilot.stages.lanes import Line, average_lines, average_segments, rho_theta_through


@pytest.mark.parametrize(
    ("slope", "intercept"),
    [(-1.0, 300.0), (0.7, -50.0), (-0.47, 180.0), (1.43, -200.0), (-3.0, 10.0), (0.05, 120.0)],
)
def test_line_rho_theta_round_trip(slope: float, intercept: float) -> None:
    line = Line(slope, intercept)
    rho, theta = line.to_rho_theta()
    assert 0.0 <= theta < math.pi
    back = Line.from_rho_theta(rho, theta)
    assert back.slope == pytest.approx(slope, rel=1e-12, abs=1e-12)
    assert back.intercept == pytest.approx(intercept, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("theta_deg", [1.0, 40.0, 65.0, 89.0, 90.0, 91.0, 115.0, 145.0, 179.0])
@pytest.mark.parametrize("rho", [-120.0, 0.0, 35.5, 210.0])
def test_rho_theta_line_rho_theta_round_trip(rho: float, theta_deg: float) -> None:
    theta = math.radians(theta_deg)
    rho2, theta2 = Line.from_rho_theta(rho, theta).to_rho_theta()
    assert theta2 == pytest.approx(theta, abs=1e-12)
    assert rho2 == pytest.approx(rho, abs=1e-9)


def test_rho_theta_is_opencv_normal_form() -> None:
    line = Line(-0.8, 260.0)
    rho, theta = line.to_rho_theta()
    for x in (0.0, 50.0, 213.0):
        y = line.y_at(x)
        assert x * math.cos(theta) + y * math.sin(theta) == pytest.approx(rho)


def test_x_at_and_y_at() -> None:
    line = Line(2.0, 10.0)
    assert line.x_at(30.0) == pytest.approx(10.0)
    assert line.y_at(10.0) == pytest.approx(30.0)
    assert line.x_at(line.y_at(-7.5)) == pytest.approx(-7.5)
    assert Line(0.0, 5.0).x_at(5.0) == math.inf


def test_angle_convention_y_down() -> None:
    # A left lane rises to the right on screen: y falls as x grows, so its angle is negative.
    left = Line.through(60.0, 239.0, 160.0, 139.0)
    right = Line.through(160.0, 139.0, 260.0, 239.0)
    assert left.angle_deg() == pytest.approx(-45.0)
    assert right.angle_deg() == pytest.approx(45.0)
    # The endpoint order does not matter, and theta (the normal's angle) is the angle plus 90 degrees.
    assert Line.through(160.0, 139.0, 60.0, 239.0).angle_deg() == pytest.approx(-45.0)
    assert math.degrees(left.to_rho_theta()[1]) == pytest.approx(45.0)
    assert math.degrees(right.to_rho_theta()[1]) == pytest.approx(135.0)


def test_vertical_lines_have_no_slope_form() -> None:
    with pytest.raises(ValueError):
        Line.from_rho_theta(100.0, 0.0)
    with pytest.raises(ValueError):
        Line.through(3.0, 0.0, 3.0, 10.0)


def test_rho_theta_through_matches_line_and_handles_vertical() -> None:
    rho, theta = rho_theta_through(40.0, 200.0, 150.0, 120.0)
    rho2, theta2 = Line.through(40.0, 200.0, 150.0, 120.0).to_rho_theta()
    assert (rho, theta) == pytest.approx((rho2, theta2))
    rho_v, theta_v = rho_theta_through(30.0, 0.0, 30.0, 100.0)
    assert theta_v == pytest.approx(0.0)
    assert rho_v == pytest.approx(30.0)


def test_average_segments_is_mean_slope_and_intercept() -> None:
    segments = np.array([[0, 100, 100, 0], [0, 200, 50, 150]], np.int32)  # slopes -1, -1; b 100, 200
    line = average_segments(segments)
    assert line is not None
    assert line.slope == pytest.approx(-1.0)
    assert line.intercept == pytest.approx(150.0)
    mixed = average_segments(np.array([[0, 100, 100, 0], [0, 50, 100, 0]]))  # slopes -1, -0.5
    assert mixed is not None
    assert mixed.slope == pytest.approx(-0.75)
    assert mixed.intercept == pytest.approx(75.0)
    assert average_segments(np.empty((0, 4), np.int32)) is None
    assert average_lines(np.array([1.0, 3.0]), np.array([0.0, 10.0]), np.array([3.0, 1.0])) == Line(1.5, 2.5)
