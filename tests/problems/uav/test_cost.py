"""The cost of one plan (docs/problem.md section 4): every term and constraint by hand, then properties at random.

Hand cases lie on the world x axis (theta = 0), where the plan frame is the world frame shifted, so
every length and angle below is plain trigonometry. 20-99-101 and 8-15-17 triangles keep lengths exact.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from metaopt.problems.uav import EqualStepProblem, paper_t0
from metaopt.problems.uav.geometry import (
    point_segment_distance,
    segment_headings_deg,
    turn_angles_deg,
    wrap_deg,
)

KERNELS = ["numpy", "numba"]
HW = 10_000.0


def one(problem, y):
    """Objective, violation, paper cost of a single candidate."""
    ev = problem.evaluate(np.atleast_2d(y))
    return float(ev.objective[0]), float(ev.violation[0]), float(problem.paper_cost(np.atleast_2d(y))[0])


def paper_f(turn_deg, length_m, threat):
    return 0.2 * turn_deg + 0.3 * length_m + 0.5 * threat


# One station, kink of a 20-99-101 triangle: S = (-9900, 0), P1 = (0, 2000), T = (9900, 0).
K1_TURN = 2.0 * math.degrees(math.atan(20.0 / 99.0))  # 22.85 deg, two equal half-turns
K1_LEN = 2.0 * 10_100.0
# Two stations, 8-15-17 triangles: S = (-9000, 0), P1 = (-3000, 3200), P2 = (3000, 3200), T = (9000, 0).
K2_TURN = 2.0 * math.degrees(math.atan(8.0 / 15.0))  # 28.07 deg at each of P1 and P2
K2_LEN = 6800.0 + 6000.0 + 6800.0


# ---------------------------------------------------------------- every term by hand


@pytest.mark.parametrize("kernel", KERNELS)
def test_straight_line_no_threat(kernel):
    p = EqualStepProblem((-9000.0, 0.0), (9000.0, 0.0), 0.0, (), n_points=2, kernel=kernel)
    obj, vio, paper = one(p, [0.0, 0.0])
    assert vio == 0.0
    assert paper == pytest.approx(0.3 * 18_000.0, rel=1e-12)
    assert obj == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_one_station_turn_and_length(kernel):
    p = EqualStepProblem((-9900.0, 0.0), (9900.0, 0.0), 0.0, (), n_points=1, kernel=kernel)
    obj, vio, paper = one(p, [2000.0])
    assert vio == 0.0
    assert paper == pytest.approx(paper_f(K1_TURN, K1_LEN, 0.0), rel=1e-12)
    assert obj == pytest.approx(paper, rel=1e-12)
    # The kink to the other side costs the same.
    assert one(p, [-2000.0])[2] == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_one_station_threat_nearest_at_the_vertex(kernel):
    # A threat straight above P1 = (0, 2000): for both segments the foot falls beyond P1 (eq. 4's end
    # cases), so both distances are 4000 and the term is 2 * 1000 / 4000.
    p = EqualStepProblem((-9900.0, 0.0), (9900.0, 0.0), 0.0, [(0.0, 6000.0, 1000.0)], n_points=1, kernel=kernel)
    obj, vio, paper = one(p, [2000.0])
    assert vio == 0.0
    assert paper == pytest.approx(paper_f(K1_TURN, K1_LEN, 0.5), rel=1e-12)
    assert obj == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_two_stations_straight_with_threat(kernel):
    # Threat (0, 4000): the middle segment's foot is (0, 0), d = 4000; the outer segments are nearest
    # at (-+3000, 0), d = 5000. Sum r/d = 0.2 + 0.25 + 0.2.
    p = EqualStepProblem((-9000.0, 0.0), (9000.0, 0.0), 0.0, [(0.0, 4000.0, 1000.0)], n_points=2, kernel=kernel)
    obj, vio, paper = one(p, [0.0, 0.0])
    assert vio == 0.0
    assert paper == pytest.approx(0.3 * 18_000.0 + 0.5 * 0.65, rel=1e-12)
    assert obj == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_two_stations_turns_lengths_threat(kernel):
    # Threat (0, 7200) above the lifted middle segment: d = 4000 there and 5000 to P1 and P2.
    p = EqualStepProblem((-9000.0, 0.0), (9000.0, 0.0), 0.0, [(0.0, 7200.0, 1000.0)], n_points=2, kernel=kernel)
    obj, vio, paper = one(p, [3200.0, 3200.0])
    assert vio == 0.0
    assert paper == pytest.approx(paper_f(K2_TURN, K2_LEN, 0.65), rel=1e-12)
    assert obj == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_two_threats_add_up(kernel):
    threats = [(0.0, 4000.0, 1000.0), (0.0, -4000.0, 2000.0)]
    p = EqualStepProblem((-9000.0, 0.0), (9000.0, 0.0), 0.0, threats, n_points=2, kernel=kernel)
    _, vio, paper = one(p, [0.0, 0.0])
    assert vio == 0.0
    assert paper == pytest.approx(0.3 * 18_000.0 + 0.5 * (0.65 + 1.3), rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_rotated_and_shifted_instance(kernel):
    # A case built on the x axis, then turned by 135 deg and shifted: the cost must not depend on where
    # the plan lies. Frame: |ST| = 12000, dx = 4000, a 3-4-5 lift of 3000 gives segments 5000, 4000, 5000
    # and turns of atan(3/4) at P1 = (4000, 3000) and P2 = (8000, 3000). The threat at frame (6000, 7200)
    # is 4200 above the middle segment's foot and hypot(2000, 4200) from P1 and from P2.
    c, s = math.cos(math.radians(135.0)), math.sin(math.radians(135.0))

    def rot(x, y):
        return (c * x - s * y + 500.0, s * x + c * y - 300.0)

    p = EqualStepProblem(rot(-6000.0, 0.0), rot(6000.0, 0.0), 135.0, [(*rot(0.0, 7200.0), 1000.0)], n_points=2, kernel=kernel)
    obj, vio, paper = one(p, [3000.0, 3000.0])
    turn = 2.0 * math.degrees(math.atan(3000.0 / 4000.0))
    # 36.87 deg turns (and a 36.87 deg start turn) break the limit: literal cost inf.
    assert vio == pytest.approx(3 * (turn / 2 - 30.0) / 30.0, rel=1e-9)
    assert paper == math.inf
    threat = 1000.0 / 4200.0 + 2.0 * 1000.0 / math.hypot(2000.0, 4200.0)
    assert obj == pytest.approx(paper_f(turn, 14_000.0, threat), rel=1e-12)


# ---------------------------------------------------------------- objective options


@pytest.mark.parametrize("kernel", KERNELS)
def test_yaw_unit_rad_changes_objective_not_paper_cost(kernel):
    args = ((-9000.0, 0.0), (9000.0, 0.0), 0.0, [(0.0, 7200.0, 1000.0)], 2)
    p = EqualStepProblem(*args, yaw_unit="rad", kernel=kernel)
    obj, vio, paper = one(p, [3200.0, 3200.0])
    assert vio == 0.0
    assert obj == pytest.approx(0.2 * math.radians(K2_TURN) + 0.3 * K2_LEN + 0.5 * 0.65, rel=1e-12)
    assert paper == pytest.approx(paper_f(K2_TURN, K2_LEN, 0.65), rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_normalized_objective(kernel):
    args = ((-9000.0, 0.0), (9000.0, 0.0), 0.0, [(0.0, 7200.0, 1000.0)], 2)
    p = EqualStepProblem(*args, normalized=True, kernel=kernel)
    obj, vio, paper = one(p, [3200.0, 3200.0])
    assert vio == 0.0
    assert obj == pytest.approx(0.2 * K2_TURN / 30.0 + 0.3 * K2_LEN / 18_000.0 + 0.5 * 0.65, rel=1e-12)
    assert paper == pytest.approx(paper_f(K2_TURN, K2_LEN, 0.65), rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_weights_option(kernel):
    args = ((-9000.0, 0.0), (9000.0, 0.0), 0.0, [(0.0, 7200.0, 1000.0)], 2)
    y = [3200.0, 3200.0]
    assert one(EqualStepProblem(*args, weights=(1, 0, 0), kernel=kernel), y)[0] == pytest.approx(K2_TURN, rel=1e-12)
    assert one(EqualStepProblem(*args, weights=(0, 1, 0), kernel=kernel), y)[0] == pytest.approx(K2_LEN, rel=1e-12)
    assert one(EqualStepProblem(*args, weights=(0, 0, 1), kernel=kernel), y)[0] == pytest.approx(0.65, rel=1e-12)
    # The literal cost keeps the paper's weights.
    assert one(EqualStepProblem(*args, weights=(1, 0, 0), kernel=kernel), y)[2] == pytest.approx(
        paper_f(K2_TURN, K2_LEN, 0.65), rel=1e-12
    )


# ---------------------------------------------------------------- constraints


@pytest.mark.parametrize("kernel", KERNELS)
def test_start_heading_constraint_on_by_default(kernel):
    args = ((-9000.0, 0.0), (9000.0, 0.0), 90.0, (), 2)
    p = EqualStepProblem(*args, kernel=kernel)
    assert p.options["start_heading_constraint"] is True
    obj, vio, paper = one(p, [0.0, 0.0])
    assert vio == pytest.approx((90.0 - 30.0) / 30.0, rel=1e-12)
    assert paper == math.inf
    # A constraint only: the objective is that of the same path flown from heading 0.
    assert obj == pytest.approx(0.3 * 18_000.0, rel=1e-12)
    assert not p.evaluate([[0.0, 0.0]]).feasible[0]


@pytest.mark.parametrize("kernel", KERNELS)
def test_start_heading_constraint_off_restores_paper(kernel):
    p = EqualStepProblem((-9000.0, 0.0), (9000.0, 0.0), 90.0, (), 2, start_heading_constraint=False, kernel=kernel)
    obj, vio, paper = one(p, [0.0, 0.0])
    assert vio == 0.0
    assert paper == pytest.approx(0.3 * 18_000.0, rel=1e-12)
    assert obj == pytest.approx(paper, rel=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_start_heading_limits(kernel):
    def vio(heading, y=(0.0, 0.0), s=(-9000.0, 0.0), t=(9000.0, 0.0)):
        return one(EqualStepProblem(s, t, heading, (), 2, kernel=kernel), list(y))[1]

    assert vio(30.0) == 0.0  # exactly the limit is allowed
    assert vio(-30.0) == 0.0
    assert vio(31.0) == pytest.approx(1.0 / 30.0, rel=1e-9)
    assert vio(-36.0) == pytest.approx(6.0 / 30.0, rel=1e-9)
    assert vio(350.0) == 0.0  # 350 deg is -10 deg
    # It is the first segment that counts, not ST: the first segment of the 8-15-17 lift heads 28.07 deg.
    first = math.degrees(math.atan(8.0 / 15.0))
    assert vio(0.0, (3200.0, 3200.0)) == 0.0
    assert vio(-5.0, (3200.0, 3200.0)) == pytest.approx((first + 5.0 - 30.0) / 30.0, rel=1e-9)
    # Wrapping across 180: flying west (ST at 180 deg) with heading -170 is a 10 deg difference.
    assert vio(-170.0, s=(9000.0, 0.0), t=(-9000.0, 0.0)) == 0.0
    assert vio(-140.0, s=(9000.0, 0.0), t=(-9000.0, 0.0)) == pytest.approx(10.0 / 30.0, rel=1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_start_heading_is_not_a_cost_term(kernel):
    y = [3200.0, 3200.0]
    args = ((-9000.0, 0.0), (9000.0, 0.0))
    a = one(EqualStepProblem(*args, 28.0, (), 2, kernel=kernel), y)
    b = one(EqualStepProblem(*args, -1.0, (), 2, kernel=kernel), y)
    assert a[1] == 0.0 and b[1] == 0.0
    assert a[0] == b[0] and a[2] == b[2]


@pytest.mark.parametrize("kernel", KERNELS)
def test_min_segment_500(kernel):
    p = EqualStepProblem((0.0, 0.0), (1000.0, 0.0), 0.0, (), 1, kernel=kernel)
    obj, vio, paper = one(p, [0.0])
    assert vio == 0.0  # 500 m exactly is allowed
    assert paper == pytest.approx(300.0, rel=1e-12)
    p = EqualStepProblem((0.0, 0.0), (999.0, 0.0), 0.0, (), 1, kernel=kernel)
    obj, vio, paper = one(p, [0.0])
    assert vio == pytest.approx(2 * 0.5 / 500.0, rel=1e-9)  # two segments of 499.5 m
    assert paper == math.inf
    assert obj == pytest.approx(0.3 * 999.0, rel=1e-12)
    # A lateral offset of 250 lengthens the segments to 558.6 m, but turns 2 atan(250/499.5) = 53 deg.
    _, vio, _ = one(p, [250.0])
    turn = 2 * math.degrees(math.atan(250.0 / 499.5))
    assert vio == pytest.approx((turn - 30.0) / 30.0, rel=1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_threat_constraint_is_strict(kernel):
    # S = (0, 0), T = (2000, 0), P1 = (1000, 0); threat (500, 1000): the first segment's foot is (500, 0),
    # d = 1000; the second segment is nearest at (1000, 0), d = hypot(500, 1000).
    def case(r):
        p = EqualStepProblem((0.0, 0.0), (2000.0, 0.0), 0.0, [(500.0, 1000.0, r)], 1, kernel=kernel)
        return one(p, [0.0])

    _, vio, paper = case(1000.0)
    assert vio > 0.0 and paper == math.inf  # d == r breaks eq. 5
    _, vio, paper = case(999.999)
    assert vio == 0.0
    assert paper == pytest.approx(0.3 * 2000.0 + 0.5 * (0.999999 + 999.999 / math.hypot(500.0, 1000.0)), rel=1e-12)
    _, vio, paper = case(1000.5)
    assert vio == pytest.approx(0.5 / 1000.5, rel=1e-9)
    assert paper == math.inf


@pytest.mark.parametrize("kernel", KERNELS)
def test_threat_on_path_keeps_objective_finite(kernel):
    p = EqualStepProblem((0.0, 0.0), (1000.0, 0.0), 0.0, [(250.0, 0.0, 100.0)], 1, kernel=kernel)
    obj, vio, paper = one(p, [0.0])
    # d = 0 on the first segment (violation (100 - 0)/100), d = 250 on the second.
    assert vio == pytest.approx(1.0, rel=1e-12)
    assert paper == math.inf
    assert obj == pytest.approx(0.3 * 1000.0 + 0.5 * (100.0 / 1e-3 + 100.0 / 250.0), rel=1e-12)
    assert np.isfinite(obj)


def _exact_15_pair():
    """Offsets a, b over dx = 1000 whose computed headings add up to exactly 30.0 degrees.

    No float heading equals 15.0 exactly, but one just under and one just over it can sum to 30.0.
    """
    def h(y):
        return math.degrees(math.atan2(y, 1000.0))

    y0 = 1000.0 * math.tan(math.radians(15.0))
    cands = [y0]
    for direction in (math.inf, -math.inf):
        y = y0
        for _ in range(8):
            y = math.nextafter(y, direction)
            cands.append(y)
    for a in cands:
        for b in cands:
            if h(a) + h(b) == 30.0:
                return a, b
    raise AssertionError("no offsets give an exact 30 deg turn")


@pytest.mark.parametrize("kernel", KERNELS)
def test_turn_limit_exactly_30_is_feasible(kernel):
    a, b = _exact_15_pair()
    # Path S=(0,0) -> (1000, a) -> (2000, a - b) -> T=(3000, 0): the turn at P1 is h(a) + h(b) = 30.
    p = EqualStepProblem((0.0, 0.0), (3000.0, 0.0), 0.0, (), 2, kernel=kernel)
    y = [a, a - b]
    # Unwrapped differences: wrap_deg's +180 shift would round away the last ulp.
    assert abs(np.diff(segment_headings_deg(p.waypoints(y)[0]))[0]) == 30.0
    _, vio, paper = one(p, y)
    assert vio == 0.0 and np.isfinite(paper)
    # The next steeper descent the float grid can express is over the limit.
    b_up = b
    while math.degrees(math.atan2(a, 1000.0)) + math.degrees(math.atan2(b_up, 1000.0)) <= 30.0:
        b_up = math.nextafter(b_up, math.inf)
    y_up = [a, a - b_up]
    assert abs(np.diff(segment_headings_deg(p.waypoints(y_up)[0]))[0]) > 30.0
    _, vio, paper = one(p, y_up)
    assert vio > 0.0 and paper == math.inf


@pytest.mark.parametrize("kernel", KERNELS)
def test_turn_violation_value(kernel):
    # One station, half-turns of 20 deg: the turn is 40 deg, 10 over the limit.
    p = EqualStepProblem((0.0, 0.0), (4000.0, 0.0), 0.0, (), 1, kernel=kernel)
    y = 2000.0 * math.tan(math.radians(20.0))
    obj, vio, paper = one(p, [y])
    assert vio == pytest.approx(10.0 / 30.0, rel=1e-9)
    assert paper == math.inf
    assert obj == pytest.approx(paper_f(40.0, 2 * 2000.0 / math.cos(math.radians(20.0)), 0.0), rel=1e-12)


def test_paper_t0_straight_line_crosses_the_centre_threat():
    p = paper_t0()
    _, vio, paper = one(p, np.zeros(9))
    assert paper == math.inf and vio > 0.0
    # Station 5 sits on the centre threat: the two segments meeting there breach it by the full radius
    # (d = 0), and the two beyond end at stations 4 and 6, 1800 sqrt 2 m from it, still inside 3000 m.
    assert vio == pytest.approx(2.0 + 2.0 * (3000.0 - 1800.0 * math.sqrt(2.0)) / 3000.0, rel=1e-9)


def test_invalid_arguments_raise():
    with pytest.raises(ValueError):
        EqualStepProblem((1.0, 2.0), (1.0, 2.0), 0.0)
    with pytest.raises(ValueError):
        EqualStepProblem((0.0, 0.0), (1.0, 2.0), 0.0, yaw_unit="grad")
    with pytest.raises(ValueError):
        EqualStepProblem((0.0, 0.0), (1.0, 2.0), 0.0, kernel="fortran")
    with pytest.raises(ValueError):
        EqualStepProblem((0.0, 0.0), (1.0, 2.0), 0.0, n_points=0)
    with pytest.raises(ValueError):
        EqualStepProblem((0.0, 0.0), (1.0, 2.0), 0.0, [(0.0, 0.0, 0.0)])
    with pytest.raises(ValueError):
        EqualStepProblem((0.0, 0.0), (1000.0, 2.0), 0.0, n_points=3).evaluate(np.zeros((2, 4)))


# ---------------------------------------------------------------- properties on random instances

coord = st.floats(-HW, HW, allow_nan=False)


@st.composite
def instances(draw):
    s = (draw(coord), draw(coord))
    t = (draw(coord), draw(coord))
    if math.hypot(t[0] - s[0], t[1] - s[1]) < 10.0:
        t = (-s[0] if abs(s[0]) > 10.0 else s[0] + 5000.0, -s[1])
    m = draw(st.integers(1, 6))
    theta_deg = math.degrees(math.atan2(t[1] - s[1], t[0] - s[0]))
    # Half the headings near ST, so the start-heading constraint is met often enough to matter.
    offset = draw(st.one_of(st.floats(-40.0, 40.0), st.floats(-180.0, 180.0)))
    n_threats = draw(st.integers(0, 3))
    threats = [
        (draw(st.floats(-12_000, 12_000)), draw(st.floats(-12_000, 12_000)), draw(st.floats(50.0, 4000.0)))
        for _ in range(n_threats)
    ]
    p = EqualStepProblem(s, t, theta_deg + offset, threats, m, kernel="numpy")
    # Y inside the box, often close to the straight line (where feasible plans live).
    spread = draw(st.one_of(st.floats(0.0, 0.05), st.floats(0.0, 1.0)))
    v = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(m)])
    y = spread * np.where(v > 0, v * p.upper, -v * p.lower)
    return (s, t, theta_deg + offset, threats, m), p, np.clip(y, p.lower, p.upper)


def independent(p, y):
    """Constraint margins and eq. 8 computed in the world frame, apart from the kernel."""
    w = p.waypoints(y)[0]
    seg = np.diff(w, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    turns = turn_angles_deg(w)
    start = abs(float(wrap_deg(segment_headings_deg(w)[0] - p.heading_deg)))
    margins = [30.0 - turns, lengths - 500.0, np.array([30.0 - start])]
    threat = 0.0
    min_d = math.inf
    for cx, cy, r in p.threats:
        d = point_segment_distance(np.array([cx, cy]), w[:-1], w[1:])
        margins.append(d - r)
        threat += float(np.sum(r / np.maximum(d, 1e-3)))
        min_d = min(min_d, float(d.min()))
    margins = np.concatenate(margins)
    value = 0.2 * turns.sum() + 0.3 * lengths.sum() + 0.5 * threat
    return margins, value, min_d


@settings(max_examples=200, deadline=None)
@given(case=instances())
def test_paper_cost_infinite_exactly_when_violated(case):
    _, p, y = case
    obj, vio, paper = one(p, y)
    assert vio >= 0.0
    assert np.isfinite(obj)
    assert (paper == math.inf) == (vio > 0.0)
    assert bool(p.evaluate(y[None]).feasible[0]) == (vio == 0.0)
    if vio == 0.0:
        assert paper == pytest.approx(obj, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(case=instances())
def test_violation_zero_exactly_when_feasible(case):
    _, p, y = case
    obj, vio, paper = one(p, y)
    margins, value, min_d = independent(p, y)
    # Skip only the knife-edge cases where frame and world rounding could disagree.
    if np.min(np.abs(margins)) > 1e-6:
        assert (vio == 0.0) == bool(np.all(margins > 0.0))
    if min_d > 1.0:
        assert obj == pytest.approx(value, rel=1e-9)
        if vio == 0.0:
            assert paper == pytest.approx(value, rel=1e-9)


@settings(max_examples=150, deadline=None)
@given(case=instances(), u=st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_waypoints_inside_square_start_at_s_end_at_t(case, u):
    (s, t, *_), p, y = case
    u = np.array(u[: p.dim])
    batch = np.stack([y, p.lower, p.upper, p.lower + u * (p.upper - p.lower)])
    w = p.waypoints(batch)
    assert w.shape == (4, p.dim + 2, 2)
    assert np.all(np.abs(w) <= HW + 1e-6)
    assert np.array_equal(w[:, 0], np.broadcast_to(np.asarray(s), (4, 2)))
    assert np.array_equal(w[:, -1], np.broadcast_to(np.asarray(t), (4, 2)))
    # Stations sit at equal steps along ST with the requested lateral offsets.
    e = (np.asarray(t) - np.asarray(s)) / p.length_m
    n = np.array([-e[1], e[0]])
    rel = w[:, 1:-1] - np.asarray(s)
    assert rel @ e == pytest.approx(np.broadcast_to(p.length_m * np.arange(1, p.dim + 1) / (p.dim + 1), (4, p.dim)), abs=1e-6)
    assert rel @ n == pytest.approx(batch, abs=1e-6)


@settings(max_examples=150, deadline=None)
@given(case=instances(), more=st.lists(st.floats(-1.0, 1.0), min_size=6 * 7, max_size=6 * 7))
def test_numba_and_numpy_kernels_agree(case, more):
    args, p, y = case
    m = p.dim
    v = np.array(more[: 7 * m]).reshape(7, m)
    batch = np.vstack([y, np.where(v > 0, v * p.upper, -v * p.lower)])
    results = {}
    for kernel in KERNELS:
        for heading_check in (True, False):
            q = EqualStepProblem(*args, kernel=kernel, start_heading_constraint=heading_check)
            ev = q.evaluate(batch)
            results[kernel, heading_check] = (ev.objective, ev.violation, q.paper_cost(batch))
    for heading_check in (True, False):
        a, b = results["numpy", heading_check], results["numba", heading_check]
        np.testing.assert_allclose(a[0], b[0], rtol=1e-9)
        np.testing.assert_array_equal(a[1] == 0.0, b[1] == 0.0)
        np.testing.assert_allclose(a[1], b[1], rtol=1e-9, atol=1e-300)
        np.testing.assert_array_equal(np.isinf(a[2]), np.isinf(b[2]))
        np.testing.assert_allclose(a[2], b[2], rtol=1e-9)
