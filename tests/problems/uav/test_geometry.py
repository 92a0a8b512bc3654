"""Plane geometry of the equal-step encoding (docs/problem.md section 3): frames, the search box, eq. 4, turns."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from metaopt.problems.uav import EqualStepProblem, paper_t0
from metaopt.problems.uav.geometry import (
    frame_angle_rad,
    point_segment_distance,
    segment_headings_deg,
    station_box,
    to_frame,
    to_world,
    turn_angles_deg,
    wrap_deg,
)

R2 = math.sqrt(2.0)
HW = 10_000.0

coord = st.floats(-HW, HW, allow_nan=False)
angle = st.floats(-10.0, 10.0, allow_nan=False)


# ---------------------------------------------------------------- frames


@pytest.mark.parametrize(
    "target, theta_deg",
    [
        ((1.0, 0.0), 0.0),
        ((1.0, 1.0), 45.0),
        ((0.0, 1.0), 90.0),
        ((-1.0, 1.0), 135.0),  # behind and to the left: arctan(dy/dx) would give -45
        ((-1.0, 0.0), 180.0),
        ((-1.0, -1.0), -135.0),  # behind and below: arctan would give +45
        ((0.0, -1.0), -90.0),
        ((1.0, -1.0), -45.0),
    ],
)
def test_frame_angle_uses_atan2_in_every_quadrant(target, theta_deg):
    s = np.array([300.0, -200.0])
    t = s + 700.0 * np.asarray(target)
    assert math.degrees(frame_angle_rad(s, t)) == pytest.approx(theta_deg, abs=1e-12)
    # The target must land on the positive x' axis at distance |ST|, whatever the quadrant.
    f = to_frame(t, s, frame_angle_rad(s, t))
    assert f == pytest.approx([float(np.hypot(*(t - s))), 0.0], abs=1e-9)


def test_to_frame_hand_cases():
    s = (0.0, 0.0)
    th45 = math.radians(45.0)
    assert to_frame((1.0, 1.0), s, th45) == pytest.approx([R2, 0.0], abs=1e-12)
    assert to_frame((1.0, 0.0), s, th45) == pytest.approx([1 / R2, -1 / R2], abs=1e-12)
    assert to_frame((-1.0, 1.0), s, th45) == pytest.approx([0.0, R2], abs=1e-12)
    th90 = math.radians(90.0)
    assert to_frame((0.0, 5.0), s, th90) == pytest.approx([5.0, 0.0], abs=1e-12)
    assert to_frame((5.0, 0.0), s, th90) == pytest.approx([0.0, -5.0], abs=1e-12)  # right of the track
    th180 = math.pi
    assert to_frame((-5.0, 0.0), s, th180) == pytest.approx([5.0, 0.0], abs=1e-12)
    assert to_frame((0.0, 3.0), s, th180) == pytest.approx([0.0, -3.0], abs=1e-12)
    # A start away from the origin only translates.
    assert to_frame((11.0, 21.0), (10.0, 20.0), th45) == pytest.approx([R2, 0.0], abs=1e-12)


def test_to_world_hand_cases():
    s = (-9000.0, -9000.0)
    th = math.radians(45.0)
    # Half way along ST of the paper's t = 0 plan is the origin; one metre left of it is (-1, 1)/sqrt 2.
    half = 9000.0 * R2
    assert to_world((half, 0.0), s, th) == pytest.approx([0.0, 0.0], abs=1e-9)
    assert to_world((half, 1.0), s, th) == pytest.approx([-1 / R2, 1 / R2], abs=1e-9)
    assert to_world((2.0, 0.0), (1.0, 1.0), math.pi) == pytest.approx([-1.0, 1.0], abs=1e-12)


def test_to_frame_broadcasts_over_leading_axes():
    pts = np.arange(24.0).reshape(3, 4, 2)
    out = to_frame(pts, (1.0, 2.0), 0.3)
    assert out.shape == (3, 4, 2)
    assert out[2, 1] == pytest.approx(to_frame(pts[2, 1], (1.0, 2.0), 0.3))


@settings(max_examples=150, deadline=None)
@given(x=coord, y=coord, sx=coord, sy=coord, theta=angle)
def test_frame_round_trip(x, y, sx, sy, theta):
    p = np.array([x, y])
    f = to_frame(p, (sx, sy), theta)
    assert to_world(f, (sx, sy), theta) == pytest.approx(p, abs=1e-8)
    # A rotation keeps distances to S.
    assert float(np.hypot(*f)) == pytest.approx(float(np.hypot(x - sx, y - sy)), abs=1e-8)


# ---------------------------------------------------------------- station box


def test_station_box_paper_t0_by_hand():
    # Station k's foot on ST is (b, b) with b = -9000 + 1800 k; along n = (-1, 1)/sqrt 2 the point leaves
    # the square when |b| + y'/sqrt 2 reaches 10000, so the box is +-sqrt 2 (10000 - |b|).
    p = paper_t0()
    b = -9000.0 + 1800.0 * np.arange(1, 10)
    expect = R2 * (HW - np.abs(b))
    assert p.dim == 9
    assert p.upper == pytest.approx(expect, rel=1e-12)
    assert p.lower == pytest.approx(-expect, rel=1e-12)
    assert p.upper[4] == pytest.approx(R2 * HW, rel=1e-12)
    assert p.upper[0] == pytest.approx(R2 * 2800.0, rel=1e-12)
    assert p.upper == pytest.approx(p.upper[::-1], rel=1e-12)  # symmetric about the middle station


def test_station_box_function_matches_problem():
    p = paper_t0()
    lo, up = station_box(p.start, p.theta_rad, p.stations_m, HW)
    assert np.array_equal(lo, p.lower) and np.array_equal(up, p.upper)


def test_box_limits_lie_on_the_border_and_beyond_leaves():
    p = paper_t0()
    for y in (p.upper, p.lower):
        w = p.waypoints(y)[0, 1:-1]
        assert np.max(np.abs(w), axis=1) == pytest.approx(np.full(9, HW), abs=1e-6)
    # Upper limit: stations left of the centre (b < 0) hit the left wall at y = 2b + 10000, those right
    # of it the top wall at x = 2b - 10000, and the middle one the corner (-10000, 10000).
    b = -9000.0 + 1800.0 * np.arange(1, 10)
    w = p.waypoints(p.upper)[0, 1:-1]
    assert w[:5, 0] == pytest.approx(np.full(5, -HW), abs=1e-6)
    assert w[:5, 1] == pytest.approx(2 * b[:5] + HW, abs=1e-6)
    assert w[4:, 1] == pytest.approx(np.full(5, HW), abs=1e-6)
    assert w[4:, 0] == pytest.approx(2 * b[4:] - HW, abs=1e-6)
    # 1 cm beyond the limit, every station is outside the square.
    for y in (p.upper + 0.01, p.lower - 0.01):
        w = p.waypoints(y)[0, 1:-1]
        assert np.all(np.max(np.abs(w), axis=1) > HW)


def test_station_box_axis_aligned_cases():
    # Along +x at y = 2000 the lateral axis is +y: y' in [-12000, 8000] for every station.
    lo, up = station_box((-5000.0, 2000.0), 0.0, [1000.0, 5000.0, 9000.0], HW)
    assert lo == pytest.approx([-12000.0] * 3) and up == pytest.approx([8000.0] * 3)
    # Along +y at x = 3000 the lateral axis is -x: x = 3000 - y', so y' in [-7000, 13000].
    lo, up = station_box((3000.0, -5000.0), math.pi / 2, [2500.0, 5000.0], HW)
    assert lo == pytest.approx([-7000.0] * 2) and up == pytest.approx([13000.0] * 2)
    # Along -x at y = -4000 the lateral axis is -y: y = -4000 - y', so y' in [-14000, 6000].
    lo, up = station_box((9000.0, -4000.0), math.pi, [3000.0], HW)
    assert lo == pytest.approx([-14000.0]) and up == pytest.approx([6000.0])


def test_station_box_differs_per_station_off_axis():
    # S = (0, 0), theta = 45 deg, station at x' = 1000 sqrt 2 has foot (1000, 1000): +-sqrt 2 * 9000.
    lo, up = station_box((0.0, 0.0), math.radians(45.0), [1000.0 * R2, 5000.0 * R2], HW)
    assert up == pytest.approx(R2 * np.array([9000.0, 5000.0]))
    assert lo == pytest.approx(-R2 * np.array([9000.0, 5000.0]))


@settings(max_examples=150, deadline=None)
@given(sx=coord, sy=coord, tx=coord, ty=coord, u=st.floats(0.0, 1.0))
def test_box_contains_straight_line_and_limits_touch_border(sx, sy, tx, ty, u):
    if math.hypot(tx - sx, ty - sy) < 1.0:
        return
    p = EqualStepProblem((sx, sy), (tx, ty), 0.0, (), n_points=5)
    assert np.all(p.lower <= 0.0) and np.all(p.upper >= 0.0)  # the square is convex
    for y in (p.lower, p.upper):
        w = p.waypoints(y)[0, 1:-1]
        assert np.max(np.abs(w), axis=1) == pytest.approx(np.full(5, HW), abs=1e-6)
    w = p.waypoints(p.lower + u * (p.upper - p.lower))[0]
    assert np.all(np.abs(w) <= HW + 1e-6)


# ---------------------------------------------------------------- eq. 4


def test_point_segment_distance_three_cases_of_eq4():
    a, b = (0.0, 0.0), (10.0, 0.0)
    assert point_segment_distance((-3.0, 4.0), a, b) == pytest.approx(5.0)  # projection before A
    assert point_segment_distance((13.0, 4.0), a, b) == pytest.approx(5.0)  # projection after B
    assert point_segment_distance((5.0, -4.0), a, b) == pytest.approx(4.0)  # foot inside the segment
    assert point_segment_distance((7.0, 0.0), a, b) == pytest.approx(0.0)
    # Oblique segment: the foot of (0, 10) on (0,0)-(10,10) is (5, 5), distance 5 sqrt 2.
    assert point_segment_distance((0.0, 10.0), a, (10.0, 10.0)) == pytest.approx(5.0 * R2)


def test_point_segment_distance_zero_length_segment():
    assert point_segment_distance((5.0, 6.0), (2.0, 2.0), (2.0, 2.0)) == pytest.approx(5.0)
    assert np.isfinite(point_segment_distance((2.0, 2.0), (2.0, 2.0), (2.0, 2.0)))


def test_point_segment_distance_broadcasts():
    pts = np.array([[-3.0, 4.0], [13.0, 4.0], [5.0, 4.0]])
    d = point_segment_distance(pts, np.array([0.0, 0.0]), np.array([10.0, 0.0]))
    assert d == pytest.approx([5.0, 5.0, 4.0])
    # One point against several segments.
    segs_a = np.array([[0.0, 0.0], [0.0, 0.0]])
    segs_b = np.array([[10.0, 0.0], [0.0, 0.0]])
    assert point_segment_distance(np.array([3.0, 4.0]), segs_a, segs_b) == pytest.approx([4.0, 5.0])


# ---------------------------------------------------------------- headings and turns


def test_wrap_deg():
    assert wrap_deg([190.0, -190.0, 180.0, -180.0, 360.0, 725.0]) == pytest.approx(
        [-170.0, 170.0, -180.0, -180.0, 0.0, 5.0]
    )


def _polyline(headings_deg, step=100.0):
    pts = [np.zeros(2)]
    for h in headings_deg:
        r = math.radians(h)
        pts.append(pts[-1] + step * np.array([math.cos(r), math.sin(r)]))
    return np.array(pts)


def test_segment_headings():
    w = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [-1.0, -1.0]])
    assert segment_headings_deg(w) == pytest.approx([0.0, 90.0, 180.0, -90.0, -135.0])


def test_turn_angles_wrap_across_180():
    assert turn_angles_deg(_polyline([170.0, -170.0])) == pytest.approx([20.0])
    assert turn_angles_deg(_polyline([-170.0, 170.0])) == pytest.approx([20.0])
    assert turn_angles_deg(_polyline([10.0, -10.0, 30.0])) == pytest.approx([20.0, 40.0])
    assert turn_angles_deg(_polyline([0.0, 180.0 - 1e-9])) == pytest.approx([180.0], abs=1e-6)
    # Batched polylines (..., K, 2).
    batch = np.stack([_polyline([170.0, -170.0]), _polyline([45.0, 90.0])])
    assert turn_angles_deg(batch) == pytest.approx(np.array([[20.0], [45.0]]))
