"""The convex reference (issue 5): a certified lower bound and a truly feasible path for every plan.

What makes the bound valid is checked three ways: against feasible paths found by an optimizer on random
instances; at random truly feasible paths, where the relaxation of the path's own class must hold and
cost no more than the path (:func:`relaxation_at`); and on the paper's t = 0 plan. The restricted path
must be feasible under the problem's own evaluation (violation exactly 0).
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from metaopt.problems.uav import PAPER_MODEL, EqualStepProblem, Scenario, UavOnlinePathProblem, paper_t0
from metaopt.problems.uav import convex as cvx
from metaopt.problems.uav.convex import ConvexReference, lower_bound_reference, relaxation_at
from metaopt.problems.uav.geometry import to_world

import metaopt
from metaopt import Budget, ConfigError

REF = ConvexReference()
HW = 10_000.0
SLOW = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def cost(problem, y):
    """Objective and violation of one path."""
    ev = problem.evaluate(np.atleast_2d(y))
    return float(ev.objective[0]), float(ev.violation[0])


def at_most(a, b, rel=1e-9):
    return a <= b + rel * max(1.0, abs(b))


# ---------------------------------------------------------------- random instances

OPTIONS = st.fixed_dictionaries({
    "yaw_unit": st.sampled_from(["deg", "rad"]),
    "normalized": st.booleans(),
    "start_heading_constraint": st.booleans(),
    "weights": st.sampled_from([(0.2, 0.3, 0.5), (1.0, 0.1, 2.0), (0.0, 1.0, 0.0)]),
})
COORD = st.floats(-9500.0, 9500.0)


@st.composite
def instances(draw):
    """A random plan: anywhere in the airspace, 0 to 4 threats anywhere, any objective variant."""
    s = np.array([draw(COORD), draw(COORD)])
    t = np.array([draw(COORD), draw(COORD)])
    assume(np.hypot(*(t - s)) > 3000.0)
    theta = math.degrees(math.atan2(t[1] - s[1], t[0] - s[0]))
    threats = draw(st.lists(st.tuples(st.floats(-HW, HW), st.floats(-HW, HW), st.floats(300.0, 4000.0)),
                            max_size=4))
    return EqualStepProblem(s, t, theta + draw(st.floats(-60.0, 60.0)), threats,
                            draw(st.integers(2, 9)), **draw(OPTIONS))


@st.composite
def instances_with_path(draw):
    """A plan built around a random path that is feasible by construction (threats shrunk off it)."""
    s = np.array([draw(st.floats(-8000.0, 8000.0)), draw(st.floats(-8000.0, 8000.0))])
    t = np.array([draw(st.floats(-8000.0, 8000.0)), draw(st.floats(-8000.0, 8000.0))])
    length = float(np.hypot(*(t - s)))
    m = draw(st.integers(2, 9))
    assume(length / (m + 1) > 600.0)
    k = np.arange(1, m + 1) / (m + 1)
    y = length * (draw(st.floats(-0.25, 0.25)) * np.sin(np.pi * k) + draw(st.floats(-0.1, 0.1))
                  * np.sin(2 * np.pi * k))
    probe = EqualStepProblem(s, t, 0.0, (), m)
    y = np.clip(y, 0.9 * probe.lower, 0.9 * probe.upper)
    yp = np.concatenate([[0.0], y, [0.0]])
    heading = np.degrees(np.arctan2(np.diff(yp), probe.seg_dx_m))
    assume(np.abs(np.diff(heading)).max() < 29.0)
    phi0 = math.degrees(probe.theta_rad) + heading[0] + draw(st.floats(-25.0, 25.0))
    pts = np.stack([np.concatenate([[0.0], probe.stations_m, [length]]), yp], axis=1)
    threats = []
    for _ in range(draw(st.integers(0, 4))):
        c = np.array([draw(st.floats(-0.2, 1.2)) * length, draw(st.floats(-0.5, 0.5)) * length])
        a, b = pts[:-1], pts[1:]
        tt = np.clip(np.sum((c - a) * (b - a), 1) / np.sum((b - a) ** 2, 1), 0.0, 1.0)
        d = np.hypot(*(a + tt[:, None] * (b - a) - c).T).min()
        r = min(draw(st.floats(300.0, 4000.0)), 0.97 * d)
        if r > 50.0:
            threats.append((*to_world(c, s, probe.theta_rad), r))
    p = EqualStepProblem(s, t, phi0, threats, m, **draw(OPTIONS))
    assume(cost(p, y)[1] == 0.0)
    return p, y


@SLOW
@given(instances())
def test_bound_below_every_path_found_and_restricted_path_feasible(p):
    rep = REF.solve(p)
    assert rep.restriction_violations == 0
    found = []
    for seed in range(2):
        r = metaopt.make("iwpa", pack_size=30, max_iterations=40).minimize(p, Budget(max_evaluations=3000), seed)
        if r.feasible:
            found.append(r.objective)
    if rep.x is not None and math.isfinite(rep.upper_bound):
        f, v = cost(p, rep.x)
        assert v == 0.0 and f == rep.upper_bound
        found.append(f)
    for f in found:
        assert at_most(rep.lower_bound_raw, f)
    if found:
        assert rep.status == "ok"
    if rep.status == "infeasible":
        assert rep.reason and math.isinf(rep.lower_bound)


@SLOW
@given(instances_with_path())
def test_relaxation_holds_at_feasible_paths(case):
    p, y = case
    f, _ = cost(p, y)
    for ub in (math.inf, f * (1 + 1e-9)):  # without and with the upper bound's region
        value, violation = relaxation_at(p, y, ub)
        assert violation <= 1e-8
        assert at_most(value, f, 1e-12)
    rep = REF.solve(p)
    assert at_most(rep.lower_bound_raw, f)
    assert rep.status == "ok" or rep.reason.startswith("segment")
    if math.isfinite(rep.upper_bound):
        assert cost(p, rep.x) == (rep.upper_bound, 0.0)


@settings(max_examples=30, deadline=None)
@given(COORD, COORD, COORD, COORD, st.floats(-29.0, 29.0), st.integers(1, 9))
def test_bound_is_tight_without_threats(xs, ys, xt, yt, offset, m):
    assume(math.hypot(xt - xs, yt - ys) > 2000.0 * (m + 1) / 4)
    theta = math.degrees(math.atan2(yt - ys, xt - xs))
    p = EqualStepProblem((xs, ys), (xt, yt), theta + offset, (), m)
    rep = REF.solve(p)
    straight = 0.3 * p.length_m
    assert rep.upper_bound == pytest.approx(straight, rel=1e-9)
    assert straight * (1 - 2e-6) <= rep.lower_bound <= straight
    assert np.abs(rep.x).max() < 1e-3


# ---------------------------------------------------------------- the paper's t = 0 plan


def test_paper_t0_bounds():
    p = paper_t0()
    rep = REF.solve(p)
    assert rep.status == "ok" and rep.restriction_violations == 0 and rep.solver_failures == 0
    f, v = cost(p, rep.x)
    assert v == 0.0 and f == rep.upper_bound == float(p.paper_cost(rep.x[None])[0])
    # docs/problem.md, section 11: any feasible plan costs at least 0.3 x the shortest path around the disk, about 7850.
    assert 7850.0 < rep.lower_bound <= rep.upper_bound < 7868.0
    assert rep.gap < 5e-4
    # Threats 1 and 3 lie outside the ellipse of paths cheaper than the upper bound: two classes remain.
    assert rep.relaxation_classes == 2 and rep.pruned_classes >= 4
    for name in ("iwpa", "de"):
        r = metaopt.make(name).minimize(p, Budget(max_evaluations=20_000), 0)
        if r.feasible:
            assert rep.lower_bound_raw <= r.objective


def test_the_program_is_dpp_and_built_once():
    rep1 = REF.solve(paper_t0())
    fam = cvx._family(9, 3, 2 * REF.check_points, 3 * REF.minorant_slopes)
    assert fam.problem.is_dcp(dpp=True)
    n = len(cvx._FAMILIES)
    rep2 = REF.solve(paper_t0())
    assert len(cvx._FAMILIES) == n  # re-solved with new parameter values, nothing rebuilt
    assert rep2.lower_bound == pytest.approx(rep1.lower_bound, rel=1e-9)


# ---------------------------------------------------------------- classes by hand


def line(threats, m=9, heading=0.0, **kw):
    """S = (-9000, 0) to T = (9000, 0): the plan frame is the world frame shifted by 9000 along x."""
    return EqualStepProblem((-9000.0, 0.0), (9000.0, 0.0), heading, threats, m, **kw)


def signatures(rep, role):
    return {c.signature: c for c in rep.classes if c.role == role}


def test_one_threat_on_the_line_two_symmetric_classes():
    rep = REF.solve(line([(0.0, 0.0, 2000.0)]))
    restricted = signatures(rep, "restriction")
    assert set(restricted) == {"+", "-"}
    assert restricted["+"].value == pytest.approx(restricted["-"].value, rel=1e-7)
    assert set(signatures(rep, "relaxation")) == {"+", "-"}
    assert rep.lower_bound <= rep.upper_bound <= restricted["+"].value  # the sequential steps only improve


@pytest.mark.parametrize("threat", [(0.0, 11_000.0, 500.0),  # outside the airspace (the box)
                                    (-9800.0, 0.0, 500.0),  # behind the start: x' < 0 all over
                                    (0.0, 9000.0, 400.0)])  # in the box, far from every cheap path
def test_threats_no_cheap_path_can_reach_are_not_branched(threat):
    rep = REF.solve(line([threat]))
    assert set(signatures(rep, "relaxation")) == {"."}
    assert rep.upper_bound == pytest.approx(0.3 * 18_000.0 + 0.5 * sum(
        threat[2] / np.hypot(*(np.clip(threat[0], x, x + 1800.0) - threat[0], threat[1]))
        for x in np.arange(-9000.0, 9000.0, 1800.0)), rel=1e-6)
    assert rep.lower_bound == pytest.approx(rep.upper_bound, rel=1e-4)


def test_overlapping_threats_leave_the_gap_between_them_empty():
    # A above the line, B below, overlapping: "below A and above B" is empty, and so is "above A and
    # below B"; passing above both or below both is possible.
    rep = REF.solve(line([(0.0, 1500.0, 2000.0), (0.0, -1500.0, 2000.0)]))
    relaxed = signatures(rep, "relaxation")
    assert set(relaxed) == {"++", "+-", "-+", "--"}
    assert relaxed["-+"].status == "infeasible" and relaxed["+-"].status == "infeasible"
    assert rep.empty_classes == 2
    restricted = signatures(rep, "restriction")
    assert "infeasible" in restricted["-+"].status
    assert math.isfinite(restricted["++"].value) and math.isfinite(restricted["--"].value)
    assert rep.status == "ok"


# ---------------------------------------------------------------- what can go wrong


@pytest.mark.parametrize("problem, start", [
    (line([(9000.0, 1000.0, 2000.0)]), "threat clearance: the target"),
    (line([(-8000.0, 0.0, 2000.0)]), "threat clearance: the start"),
    (line([], heading=180.0), "start heading"),
    (line([(0.0, 6000.0, 6500.0), (0.0, -6000.0, 6500.0)]), "threat clearance: every homotopy class"),
    (line([(-6000.0, 0.0, 2500.0)]), "start heading: every path that clears"),
    (line([(0.0, 0.0, 6000.0)], m=1, start_heading_constraint=False), "turn limit"),
])
def test_infeasible_instances_are_certified_and_named(problem, start):
    rep = REF.solve(problem)
    assert rep.status == "infeasible" and rep.reason.startswith(start)
    assert math.isinf(rep.lower_bound) and math.isinf(rep.upper_bound)
    assert rep.x is not None and rep.x_violation > 0  # the least violating candidate
    res = metaopt.make("convex").minimize(problem, Budget(max_evaluations=1000), 0)
    assert not res.feasible and res.extra["status"] == 2.0 and math.isinf(res.extra["lower_bound"])


def test_solver_failure_falls_back_to_a_valid_bound(monkeypatch):
    p = paper_t0()
    optimum = REF.solve(p).upper_bound

    def fail(self, *a, **k):
        raise cvx.cp.error.SolverError("injected")

    monkeypatch.setattr(cvx.cp.Problem, "solve", fail)
    rep = REF.solve(p)
    assert rep.solver_failures > 0 and rep.status == "no_feasible_found"
    assert rep.lower_bound == pytest.approx(0.3 * p.length_m) and rep.lower_bound <= optimum
    assert rep.x is not None  # the straight line, least violating


def test_clarabel_failure_uses_scs_for_the_path_and_no_scs_bound(monkeypatch):
    p = paper_t0()
    real = cvx.cp.Problem.solve

    def only_scs(self, *a, solver=None, **k):
        if solver == cvx.cp.CLARABEL:
            raise cvx.cp.error.SolverError("injected")
        return real(self, *a, solver=solver, **k)

    monkeypatch.setattr(cvx.cp.Problem, "solve", only_scs)
    rep = ConvexReference(scp_iterations=0).solve(p)
    assert rep.solver_failures > 0 and rep.restriction_violations == 0
    assert rep.lower_bound == pytest.approx(0.3 * p.length_m)  # SCS's answer is not trusted for it
    if math.isfinite(rep.upper_bound):
        assert cost(p, rep.x) == (rep.upper_bound, 0.0)


def test_segment_limit_the_restriction_cannot_model():
    p = line([(0.0, 0.0, 1000.0)], m=60)  # dx = 295 m < 500 m: the relaxation still bounds
    rep = REF.solve(p)
    assert rep.status == "no_feasible_found" and rep.reason.startswith("segment length")
    assert 0.3 * 18_000.0 <= rep.lower_bound < math.inf


@pytest.mark.parametrize("kw, match", [({"max_turn_deg": 95.0}, "max_turn_deg"),
                                       ({"weights": (0.2, -0.3, 0.5)}, "weight_length")])
def test_unsupported_options_are_one_line_errors(kw, match):
    with pytest.raises(ConfigError, match=match):
        metaopt.make("convex").minimize(line([], **kw), Budget(max_evaluations=10), 0)
    with pytest.raises(ValueError, match=match):
        REF.solve(line([], **kw))


def test_only_plans_of_the_uav_problem():
    class Sphere:
        dim, lower, upper = 2, np.full(2, -1.0), np.full(2, 1.0)

        def evaluate(self, X):
            return (X**2).sum(1)

    with pytest.raises(ConfigError, match="EqualStepProblem"):
        metaopt.make("convex").minimize(Sphere(), None, 0)
    with pytest.raises(ConfigError, match="check_points"):
        metaopt.make("convex", check_points=2)


# ---------------------------------------------------------------- the registered optimizer


def test_optimizer_counts_evaluations_and_reports_bounds():
    p = paper_t0()
    res = metaopt.make("convex").minimize(p, Budget(max_evaluations=100), np.random.default_rng(0))
    assert res.feasible and res.stop_reason == "completed"
    assert res.objective == res.extra["upper_bound"] == cost(p, res.x)[0]
    assert res.extra["lower_bound"] <= res.objective and res.extra["status"] == 0.0
    assert 1 <= res.evaluations <= 100 and res.history.evaluations[-1] == res.evaluations
    for key in ("solve_s_median", "reference_s", "classes_restriction", "classes_relaxation"):
        assert key in res.extra


def test_optimizer_under_a_tiny_budget_still_bounds():
    p = paper_t0()
    res = metaopt.make("convex").minimize(p, Budget(max_evaluations=1), 0)
    assert res.evaluations == 1 and res.stop_reason == "max_evaluations"
    full = REF.solve(p)
    assert res.extra["lower_bound"] <= full.upper_bound  # computed without the ellipse: weaker, valid


# ---------------------------------------------------------------- beside a mission


def test_mission_reference_gives_every_plan_a_bound(tmp_path):
    from metaopt.uav.run_files import write_mission

    mission = UavOnlinePathProblem(Scenario.paper(), max_time_s=3.0, planning=PAPER_MODEL)
    res = mission.run(metaopt.make("wpa", pack_size=10, max_iterations=3), seed=0,
                      reference=lower_bound_reference())
    assert len(res.plans) == 3
    for plan in res.plans:
        assert plan.extra["lower_bound"] <= plan.extra["upper_bound"]
        if plan.feasible:
            assert plan.extra["lower_bound"] <= plan.paper_cost
    write_mission(tmp_path, res, mission.scenario, {"optimizer": "wpa"})
    header = (tmp_path / "plans.csv").read_text().splitlines()[0].split(",")
    assert "lower_bound" in header


def test_convex_flies_the_mission():
    mission = UavOnlinePathProblem(Scenario.paper(), max_time_s=5.0, planning=PAPER_MODEL)
    res = mission.run(metaopt.make("convex"), Budget(max_evaluations=1000), seed=0)
    for plan in res.plans:
        assert plan.feasible and plan.extra["lower_bound"] <= plan.objective
        assert plan.objective == plan.extra["upper_bound"]
