"""The ``risk`` threat model (docs/problem.md sections 2 and 10): sampled futures, the hit check, both
kernels, its streams, the escape fallback and the calibration record."""

import math

import numpy as np
import pytest
from metaopt.problems.uav import PAPER_MODEL, Aircraft, Scenario, UavOnlinePathProblem, fallback, risk
from metaopt.problems.uav.controls import ControlsProblem
from metaopt.problems.uav.models import EnemyTurnRule, deviation_bound_m, turn_deviation_table
from metaopt.problems.uav.planning import EqualStepProblem, HeadingProblem
from metaopt.problems.uav.simulation import Track, closest_approach, move_reflecting
from scipy import stats

HW = 10_000.0
THREATS = np.array([(-7000.0, 7000.0, 3000.0), (0.0, 0.0, 3000.0), (7000.0, -7000.0, 3000.0)])
VEL = np.array([[-141.42, -141.42], [-141.42, -141.42], [-141.42, -141.42]])
RULE = EnemyTurnRule(time_to_turn_s=3.0)


def samples(n=48, duration=15.0, seed=0, pos=THREATS[:, :2], vel=VEL, radii=THREATS[:, 2], rule=RULE):
    return risk.sample_threats(pos, vel, radii, rule, n, duration, np.random.default_rng(seed))


def setting(bound=0.1, horizon=15.0, target=(9000.0, 9000.0), target_vel=(-282.8, -282.8)):
    return risk.RiskSetting(bound, horizon, target, target_vel, 5000.0, 200.0)


# ---------------------------------------------------------------- the samples


def test_samples_fly_straight_until_the_turn_then_within_the_turn_range():
    s = samples(n=200)
    pos = np.stack([s.x_m, s.y_m], axis=-1)  # (J, G + 1, S, 2)
    steps = np.diff(pos, axis=1)
    speed = float(np.hypot(*VEL[0]))
    assert np.hypot(*np.moveaxis(steps, -1, 0)) == pytest.approx(np.full(steps.shape[:-1], speed), rel=1e-9)
    # until the first turn at plan time 3 every sample is the prediction
    assert np.all(np.ptp(pos[:, :4], axis=2) < 1e-9)
    heading = np.degrees(np.arctan2(steps[..., 1], steps[..., 0]))
    change = (heading[:, 3] - heading[:, 2] + 180.0) % 360.0 - 180.0  # the turn at plan time 3
    assert np.all(np.abs(change) <= 30.0 + 1e-9) and np.all(np.abs(change).max(axis=1) > 25.0)
    # no other change before the next turn at 13
    later = (heading[:, 4:13] - heading[:, 3:12] + 180.0) % 360.0 - 180.0
    assert np.all(np.abs(later) < 1e-9)


def test_samples_stay_inside_and_within_the_robust_bound():
    pos = np.array([[9500.0, 0.0], [-9000.0, -9500.0]])
    vel = np.array([[200.0, 30.0], [-50.0, -190.0]])
    s = samples(n=300, duration=40.0, pos=pos, vel=vel, radii=[1000.0, 1000.0],
                rule=EnemyTurnRule(time_to_turn_s=0.0))
    assert np.all(np.abs(s.x_m) <= HW) and np.all(np.abs(s.y_m) <= HW)
    times = np.arange(s.cells + 1, dtype=float)
    for j in range(2):
        table = turn_deviation_table(float(np.hypot(*vel[j])), EnemyTurnRule(time_to_turn_s=0.0), 40.0)
        bound = deviation_bound_m(times, table, pos[j], vel[j], HW)
        gap = np.hypot(s.x_m[j] - (pos[j, 0] + vel[j, 0] * times)[:, None],
                       s.y_m[j] - (pos[j, 1] + vel[j, 1] * times)[:, None])
        assert np.all(gap <= bound[:, None] + 1e-6)
        # and the envelope holds every sample
        d = np.hypot(s.x_m[j] - s.centre_x_m[j][:, None], s.y_m[j] - s.centre_y_m[j][:, None]).max(axis=1)
        assert np.all(d[:-1] <= s.spread_m[j] + 1e-9) and np.all(d[1:] <= s.spread_m[j] + 1e-9)


def _simulated(pos, vel, rule, turns, duration):
    """The mission's own enemy motion (docs/problem.md section 2): turn, then reflect at the walls."""
    p, v, t = np.array(pos, float), np.array(vel, float), 0.0
    for k, turn in enumerate(turns):
        when = rule.time_to_turn_s + k * rule.turn_interval_s
        if when >= duration:
            break
        if when > t:
            tr, v = move_reflecting(p, v, when - t, HW)
            p, t = tr.points_m[-1], when
        a = math.radians(turn)
        v = np.array([math.cos(a) * v[0] - math.sin(a) * v[1], math.sin(a) * v[0] + math.cos(a) * v[1]])
    tr, v = move_reflecting(p, v, duration - t, HW)
    return tr.points_m[-1]


def test_folded_samples_have_the_distribution_of_reflecting_enemies():
    # an enemy heading into a corner: folding must give the same spread of positions as reflecting
    pos, vel = np.array([8000.0, 7500.0]), np.array([150.0, 130.0])
    rule = EnemyTurnRule(time_to_turn_s=2.0)
    s = samples(n=3000, duration=25.0, pos=pos[None], vel=vel[None], radii=[1.0], rule=rule, seed=5)
    rng = np.random.default_rng(6)
    direct = np.array([_simulated(pos, vel, rule, rng.uniform(-30, 30, 4), 25.0) for _ in range(3000)])
    for c, folded in ((0, s.x_m[0, -1]), (1, s.y_m[0, -1])):
        assert stats.ks_2samp(folded, direct[:, c]).pvalue > 1e-3
    assert abs(np.mean(s.x_m[0, -1]) - direct[:, 0].mean()) < 60.0


def test_the_same_generator_draws_the_same_samples():
    a, b = samples(seed=3), samples(seed=3)
    assert np.array_equal(a.x_m, b.x_m) and np.array_equal(a.spread_m, b.spread_m)
    assert not np.array_equal(a.x_m, samples(seed=4).x_m)


# ---------------------------------------------------------------- the hit check


def _brute_probability(ux, uy, s, cells, radius):
    """Fraction of the S^J joint samples (every combination of one sample per threat) in which some
    threat hits, from the closest approach of Tracks (the simulator's function), counted one by one."""
    hit = np.zeros((len(radius), s.n_samples), dtype=bool)
    for j in range(len(radius)):
        for k in range(s.n_samples):
            for c in range(cells):
                uav = Track(np.array([0.0, 1.0]), np.array([[ux[c], uy[c]], [ux[c + 1], uy[c + 1]]]))
                thr = Track(np.array([0.0, 1.0]), np.array([[s.x_m[j, c, k], s.y_m[j, c, k]],
                                                            [s.x_m[j, c + 1, k], s.y_m[j, c + 1, k]]]))
                hit[j, k] = hit[j, k] or closest_approach(uav, thr, radius[j])[1] is not None
    combos = np.stack(np.meshgrid(*hit, indexing="ij"), axis=0).any(axis=0)
    return combos.mean()


def _paths(n, seed=0):
    """Straight and turning paths of 200 m a second from points around the threats' futures."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(-6000, 6000, (n, 2))
    heading = rng.uniform(-np.pi, np.pi, n)[:, None] + np.cumsum(rng.uniform(-0.5, 0.5, (n, 15)), axis=1)
    ux = np.concatenate([start[:, :1], start[:, :1] + np.cumsum(200 * np.cos(heading), axis=1)], axis=1)
    uy = np.concatenate([start[:, 1:], start[:, 1:] + np.cumsum(200 * np.sin(heading), axis=1)], axis=1)
    return ux, uy


def test_hit_probability_is_the_fraction_of_joint_samples_hit():
    # two threats side by side coming at the paths, so that a path can meet samples of both
    pos = np.array([[1000.0, 1300.0], [1000.0, -1300.0]])
    vel = np.array([[-150.0, 0.0], [-150.0, 0.0]])
    s = samples(n=12, pos=pos, vel=vel, radii=[1000.0, 1000.0], rule=EnemyTurnRule(time_to_turn_s=1.0))
    packed = risk.pack(s, setting(target=(9000.0, -9900.0), target_vel=(0.0, 0.0)), HW)
    rng = np.random.default_rng(1)
    start = rng.uniform(-3000, -1500, (25, 1))
    ux = start + 200.0 * np.arange(16)[None]
    uy = np.tile(rng.uniform(-2500, 2500, (25, 1)), (1, 16))
    p, v = risk.evaluate_numpy(ux, uy, packed, 15)
    expect = [_brute_probability(ux[i], uy[i], s, 15, [1000.0, 1000.0]) for i in range(25)]
    assert p == pytest.approx(expect, abs=1e-12)
    assert 0 < np.mean(p) < 1 and len(set(np.round(p, 9))) > 5  # the paths meet some samples, not all
    assert np.array_equal(v == 0.0, p <= 0.1)


def test_the_order_of_a_threats_samples_changes_no_estimate():
    s = samples(n=40)
    ux, uy = _paths(400, seed=4)
    base = risk.evaluate_numpy(ux, uy, risk.pack(s, setting(), HW), 15)
    perm = np.random.default_rng(0).permutation(40)
    x, y = s.x_m.copy(), s.y_m.copy()
    x[1], y[1] = x[1][:, perm], y[1][:, perm]
    shuffled = risk.ThreatSamples(x, y, *list(vars(s).values())[2:])
    again = risk.evaluate_numpy(ux, uy, risk.pack(shuffled, setting(), HW), 15)
    assert np.array_equal(base[0], again[0]) and np.array_equal(base[1], again[1])


def test_violation_grows_as_the_path_goes_deeper():
    # straight east at y = offset past a threat at rest (every sample identical: spread 0)
    s = risk.sample_threats([[0.0, 0.0]], [[0.0, 0.0]], [3000.0], RULE, 8, 15.0, np.random.default_rng(0))
    packed = risk.pack(s, setting(target=(9000.0, -9900.0), target_vel=(0.0, 0.0)), HW)
    offsets = np.array([4000.0, 2900.0, 2000.0, 500.0, 0.0])
    ux = np.tile(-1500.0 + 200.0 * np.arange(16), (5, 1))
    uy = np.repeat(offsets[:, None], 16, axis=1)
    p, v = risk.evaluate_numpy(ux, uy, packed, 15)
    assert p.tolist() == [0.0, 1.0, 1.0, 1.0, 1.0]
    assert v[0] == 0.0 and np.all(np.diff(v[1:]) > 0)  # deeper: worse, even where every sample hits


def test_counting_stops_when_the_target_comes_in_range():
    s = risk.sample_threats([[2000.0, 0.0]], [[0.0, 0.0]], [1000.0], RULE, 8, 15.0, np.random.default_rng(0))
    ux, uy = -1000.0 + 200.0 * np.arange(16)[None], np.zeros((1, 16))
    # the target waits at (9000, 0): in range (5000 m) at x = 4000, t = 25 s: the threat is met first
    far = risk.pack(s, setting(target=(9000.0, 0.0), target_vel=(0.0, 0.0)), HW)
    assert risk.evaluate_numpy(ux, uy, far, 15)[0][0] == 1.0
    # the target at (5500, 0): in range from x = 500, t = 7.5 s, so at the grid instant 8 (x = 600),
    # before the disk at [1000, 3000] is reached
    near = risk.pack(s, setting(target=(5500.0, 0.0), target_vel=(0.0, 0.0)), HW)
    assert risk.count_window(ux, uy, near[-2], 5000.0, 15)[0] == 8
    assert risk.evaluate_numpy(ux, uy, near, 15)[0][0] == 0.0


@pytest.mark.parametrize("n_samples", [1, 48, 130])
def test_compiled_risk_pass_equals_the_brute_force_twin(n_samples):
    kr = pytest.importorskip("metaopt.problems.uav.kernel_risk")
    s = samples(n=n_samples, duration=20.0)
    packed = risk.pack(s, setting(horizon=15.0, target=(2000.0, -3000.0), target_vel=(100.0, 0.0)), HW)
    ux, uy = _paths(3000, seed=2)
    ux, uy = np.concatenate([ux, ux[:, -1:] + 1.0], axis=1), np.concatenate([uy, uy[:, -1:]], axis=1)
    pa, va = risk.evaluate_numpy(ux, uy, packed, 15)
    pb, vb = risk.check(ux, uy, packed, 15, kr)
    assert np.array_equal(pa, pb)
    np.testing.assert_allclose(vb, va, rtol=1e-9, atol=1e-12)
    assert 0.05 < np.mean(pa > 0) < 0.95  # near passes and clear paths both


def _mission_problem(encoding, kernel, model="risk", t_s=3.0, nearer_m=3000.0, **model_kw):
    m = UavOnlinePathProblem(Scenario.paper(), threat_model=model, encoding=encoding, kernel=kernel,
                             fallback="none", **model_kw)
    pos, vel = m.initial_state()
    pos = pos + np.array([[nearer_m, nearer_m], [0, 0], [0, 0], [0, 0], [0, 0]])  # UAV0 nearer the threats
    return m.instance(pos, vel, 45.0, t_s, samples=m.sample_threats(pos, vel, t_s, np.random.default_rng(9)))


@pytest.mark.parametrize(("encoding", "detour"), [("equal_step", 0.0), ("heading", 0.0), ("controls", 0.0),
                                                  ("controls", 1.0)])
def test_numba_and_numpy_agree_for_every_encoding_under_risk(encoding, detour):
    pytest.importorskip("numba")
    # equal steps from the start: the straight line meets the centre threat beyond the risk horizon
    nearer = 0.0 if encoding == "equal_step" else 3000.0
    kw = {"nearer_m": nearer, "tail_detour_weight": detour}
    a, b = _mission_problem(encoding, "numpy", **kw), _mission_problem(encoding, "numba", **kw)
    rng = np.random.default_rng(1)
    if encoding == "equal_step":  # near the straight line, where the turn and segment rules can hold
        Y = np.clip(rng.normal(0.0, 120.0, (2000, a.dim)), a.lower, a.upper)
    else:
        Y = a.lower + rng.random((2000, a.dim)) * (a.upper - a.lower)
    ea, eb = a.evaluate(Y), b.evaluate(Y)
    np.testing.assert_allclose(eb.objective, ea.objective, rtol=1e-9)
    np.testing.assert_allclose(eb.violation, ea.violation, rtol=1e-9, atol=1e-12)
    assert np.array_equal(ea.feasible, eb.feasible) and 0 < ea.feasible.mean() < 1
    assert np.array_equal(a.hit_probability(Y), b.hit_probability(Y))
    pa, pb = a.paper_cost(Y), b.paper_cost(Y)
    assert np.array_equal(np.isfinite(pa), ea.feasible)
    np.testing.assert_allclose(pb[np.isfinite(pb)], pa[np.isfinite(pa)], rtol=1e-9)


@pytest.mark.parametrize("encoding", ["equal_step", "controls"])
def test_common_random_numbers_a_candidate_scores_the_same_in_any_batch(encoding):
    p = _mission_problem(encoding, "auto")
    Y = p.lower + np.random.default_rng(2).random((300, p.dim)) * (p.upper - p.lower)
    whole = p.evaluate(Y)
    for k in (0, 17, 299):
        one = p.evaluate(Y[k:k + 1])
        assert one.objective[0] == whole.objective[k] and one.violation[0] == whole.violation[k]


def test_risk_objective_is_the_predicted_models_and_only_the_constraint_changes():
    a = _mission_problem("equal_step", "numpy", "risk")
    b = _mission_problem("equal_step", "numpy", "predicted")
    Y = a.lower + np.random.default_rng(3).random((400, a.dim)) * (a.upper - a.lower)
    assert np.array_equal(a.evaluate(Y).objective, b.evaluate(Y).objective)
    assert np.all(np.isnan(b.hit_probability(Y))) and np.all(a.hit_probability(Y) >= 0)


# ---------------------------------------------------------------- the mission's streams


class Recorder:
    """Records the first draw of each replan's generator and the problem; flies the straight line."""

    def __init__(self):
        self.draws, self.problems = [], []

    def minimize(self, problem, budget, rng, callback=None):
        self.draws.append(float(rng.random()))
        self.problems.append(problem)
        x = np.zeros(problem.dim)
        ev = problem.evaluate(x[None])
        return type("R", (), {"x": x, "objective": float(ev.objective[0]), "violation": float(ev.violation[0]),
                              "feasible": bool(ev.feasible[0]), "evaluations": 1, "iterations": 1})()


def test_the_risk_samples_do_not_disturb_the_optimizers_streams():
    runs = {}
    for model in ("robust", "risk"):
        rec = Recorder()
        UavOnlinePathProblem(Scenario.paper(), max_time_s=4, threat_model=model).run(rec, seed=11, scenario_seed=3)
        runs[model] = rec
    expect = [float(np.random.default_rng(np.random.SeedSequence(11).spawn(4)[k]).random()) for k in range(4)]
    assert runs["robust"].draws == runs["risk"].draws == expect


def test_the_samples_follow_the_runs_seed_not_the_enemies():
    def first_samples(seed, scenario_seed):
        rec = Recorder()
        UavOnlinePathProblem(Scenario.paper(), max_time_s=1, threat_model="risk").run(
            rec, seed=seed, scenario_seed=scenario_seed)
        return rec.problems[0].risk[0].x_m

    a = first_samples(5, 1)
    assert np.array_equal(a, first_samples(5, 2))  # the enemies' seed does not enter
    assert not np.array_equal(a, first_samples(6, 1))


def test_the_default_plans_with_a_margin_and_the_hit_check_does_not():
    # problem=paper plans 100 m clear of every disk; the samples carry the margin, the true radius stays
    rec = Recorder()
    default = UavOnlinePathProblem(Scenario.paper(), max_time_s=1)
    default.run(rec, seed=5)
    assert default.planning.threat_margin_m == 100.0
    assert np.array_equal(rec.problems[0].risk[0].radius_m, [3100.0] * 3)
    rec = Recorder()
    UavOnlinePathProblem(Scenario.paper(), max_time_s=1, threat_margin_m=0.0).run(rec, seed=5)
    assert np.array_equal(rec.problems[0].risk[0].radius_m, [3000.0] * 3)
    assert [a.radius_m for a in Scenario.paper().threats] == [3000.0] * 3


@pytest.mark.parametrize("choice", ["same", "fresh"])
def test_the_fallback_checks_on_the_planning_samples_or_on_a_fresh_draw(monkeypatch, choice):
    seen = []
    real = fallback.escape

    def spy(check, *args, **kwargs):
        seen.append(check.risk[0].x_m)
        return real(check, *args, **kwargs)

    monkeypatch.setattr(fallback, "escape", spy)

    def fly():
        seen.clear()
        rec = Recorder()
        UavOnlinePathProblem(Scenario.paper(), max_time_s=2, fallback_samples=choice).run(rec, seed=5)
        return [pr.risk[0].x_m for pr in rec.problems], list(seen)

    planned, checked = fly()
    assert len(planned) == len(checked) == 2
    for a, b in zip(planned, checked, strict=True):
        assert a.shape == b.shape and np.array_equal(a, b) == (choice == "same")
    again, checked_again = fly()
    assert all(np.array_equal(a, b) for a, b in zip(checked, checked_again, strict=True))  # reproducible
    assert all(np.array_equal(a, b) for a, b in zip(planned, again, strict=True))  # the plans' own unchanged


def test_an_unknown_fallback_sample_choice_is_refused():
    with pytest.raises(ValueError, match="fallback_samples='new': allowed values are same, fresh"):
        UavOnlinePathProblem(Scenario.paper(), fallback_samples="new")


def test_hit_probability_and_realised_hit_are_recorded():
    res = UavOnlinePathProblem(Scenario.paper(), max_time_s=6, threat_model="risk").run(Recorder(), seed=1)
    assert all(0.0 <= p.hit_probability <= 1.0 for p in res.plans)
    assert all(p.realised_hit in (0.0, 1.0) and p.check_horizon_s == 15.0 for p in res.plans)
    other = UavOnlinePathProblem(Scenario.paper(), max_time_s=3, planning=PAPER_MODEL).run(Recorder())
    assert all(math.isnan(p.hit_probability) for p in other.plans)
    assert all(p.realised_hit in (0.0, 1.0) for p in other.plans)


def test_realised_hit_replays_the_true_enemies():
    # the straight line runs into the centre threat after about 24 s: a plan made at t = 15 s meets it
    # within its 15 s, one made at t = 0 does not
    res = UavOnlinePathProblem(Scenario.paper(), max_time_s=16, planning=PAPER_MODEL).run(Recorder(),
                                                                                          scenario_seed=5)
    hits = [p.realised_hit for p in res.plans]
    assert hits[0] == 0.0 and hits[-1] == 1.0


# ---------------------------------------------------------------- the escape fallback


def _head_on(threat_x=-5800.0):
    """UAV0 flies east; a threat comes head on along its line, closing at 400 m/s."""
    return Scenario(uav=Aircraft("uav0", -9000.0, 0.0, 0.0, 200.0, 5000.0),
                    target=Aircraft("target", 9000.0, 0.0, 180.0, 0.0, 4000.0),
                    threats=(Aircraft("t", threat_x, 0.0, 180.0, 200.0, 2500.0),))


@pytest.mark.parametrize("model", ["risk", "robust"])
def test_escape_rejects_a_plan_with_no_escape_and_flies_the_least_risky_manoeuvre(model):
    for threat_x, trapped in ((-5800.0, True), (0.0, False)):
        m = UavOnlinePathProblem(_head_on(threat_x), max_time_s=2, threat_model=model, encoding="controls",
                                 fallback="escape", fallback_horizon_s=8.0, robust_horizon_s=None)
        pos, vel = m.initial_state()
        problem = m.instance(pos, vel, 0.0, 0.0)
        straight = problem.waypoints(np.zeros((1, problem.dim)))[0]
        name, path, passed = fallback.escape(problem, straight, pos[0], 0.0, 200.0, 30.0, 8.0, 1.0)
        if trapped:
            # 2.8 km apart after the control period, closing at 400 m/s: no turn clears 2.5 km
            assert not passed and name != "plan"
            assert name.startswith(("left_", "right_")) and float(name.split("_")[1]) >= 90
        else:
            # 9 km apart: a turn away is clear after the control period, so the plan is flown
            assert passed and name == "plan" and path is straight


def test_escape_shares_are_recorded_in_the_mission_result():
    m = UavOnlinePathProblem(_head_on(-4500.0), max_time_s=20, threat_model="risk", encoding="controls",
                             fallback="escape", fallback_horizon_s=8.0)
    res = m.run(Recorder())
    assert res.escape_checks == res.replans and 0 <= res.escape_passes < res.replans
    assert res.fallbacks > 0 and res.outcome != "shot_down"
    assert all(p.escape_checked for p in res.plans)


def test_fallback_manoeuvres_that_leave_the_airspace_are_infeasible():
    p = EqualStepProblem((9000.0, 0.0), (0.0, 0.0), 0.0, [], 9, kernel="numpy")
    out = np.array([[9000.0, 0.0], [9800.0, 0.0], [10800.0, 0.0]])
    inside = np.array([[9000.0, 0.0], [8000.0, 0.0]])
    v = fallback.path_violation(p, [out, inside], 5.0)
    assert v[0] > 0.0 and v[1] == 0.0
    # inside for its window, but ending where no turn keeps it in: not clear either
    late = np.array([[9000.0, -5000.0], [9000.0 + 800.0, -5000.0]])
    assert fallback.path_violation(p, [late], 4.0)[0] > 0.0


def test_heading_and_controls_risk_problems_refuse_a_missing_sample_set():
    with pytest.raises(ValueError, match="needs the threats' samples"):
        HeadingProblem((0, 0), (5000, 0), 0.0, THREATS, 9, threat_velocities_m_s=VEL, threat_model="risk")
    with pytest.raises(ValueError, match="needs the threats' samples"):
        ControlsProblem((0, 0), 0.0, (5000, 0), (0, 0), THREATS, threat_velocities_m_s=VEL, threat_model="risk")


def test_the_risk_weight_adds_seconds_per_unit_of_hit_probability():
    problems = []
    for weight in (0.0, 30.0):
        m = UavOnlinePathProblem(Scenario.paper(), threat_model="risk", encoding="controls", kernel="numpy",
                                 fallback="none", risk_weight_s=weight)
        pos, vel = m.initial_state()
        pos[0] += 3000.0
        problems.append(m.instance(pos, vel, 45.0, 3.0,
                                   samples=m.sample_threats(pos, vel, 3.0, np.random.default_rng(9))))
    a, b = problems
    Y = a.lower + np.random.default_rng(5).random((200, a.dim)) * (a.upper - a.lower)
    p = a.hit_probability(Y)
    assert 0 < np.mean(p > 0) < 1
    np.testing.assert_allclose(b.evaluate(Y).objective, a.evaluate(Y).objective + 30.0 * p, rtol=1e-12)
    assert np.array_equal(b.evaluate(Y).violation, a.evaluate(Y).violation)



def test_wall_cost_grows_to_one_at_the_wall():
    from metaopt.problems.uav.controls import wall_cost

    x = np.array([[0.0, 7000.0, 8500.0, 10_000.0]])
    y = np.array([[0.0, 0.0, -2000.0, 9999.0]])
    # distances to the nearest wall 10 000, 3000, 1500, 0 m, against a 3000 m clearance
    np.testing.assert_allclose(wall_cost(x, y, 10_000.0, 3000.0), [(0 + 0 + 0.25 + 1.0) / 4])


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_the_wall_weight_adds_seconds_for_hugging_the_walls(kernel):
    from metaopt.problems.uav.controls import wall_cost

    problems = []
    for weight in (0.0, 30.0):
        m = UavOnlinePathProblem(Scenario.paper(), threat_model="risk", encoding="controls", kernel=kernel,
                                 fallback="none", wall_clearance_m=3000.0, wall_weight_s=weight)
        pos, vel = m.initial_state()  # from a corner: some candidates keep to the walls, others leave them
        problems.append(m.instance(pos, vel, 45.0, 0.0,
                                   samples=m.sample_threats(pos, vel, 0.0, np.random.default_rng(9))))
    a, b = problems
    Y = a.lower + np.random.default_rng(5).random((200, a.dim)) * (a.upper - a.lower)
    path = a.waypoints(Y)[:, 1:]
    hugging = wall_cost(path[..., 0], path[..., 1], 10_000.0, 3000.0)
    assert hugging.min() < hugging.max() and hugging.max() > 0
    np.testing.assert_allclose(b.evaluate(Y).objective, a.evaluate(Y).objective + 30.0 * hugging, rtol=1e-12)
    assert np.array_equal(b.evaluate(Y).violation, a.evaluate(Y).violation)


@pytest.mark.parametrize(("field", "value"), [("wall_clearance_m", -1.0), ("wall_weight_s", math.inf)])
def test_wall_settings_refuse_bad_values(field, value):
    with pytest.raises(ValueError, match=f"{field}={value!r}: must be a finite number"):
        UavOnlinePathProblem(Scenario.paper(), **{field: value})


@pytest.mark.parametrize("wall_weight_s", [0.0, 60.0])
@pytest.mark.parametrize("risk_weight_s", [0.0, 25.0])
def test_the_compiled_finish_rounds_exactly_as_the_numpy_lines(wall_weight_s, risk_weight_s):
    # kernel_risk.finish replaces risk.combine and controls.wall_cost on the compiled path; the missions
    # stay the same only if every bit does (numpy sums pairwise, so the order is copied)
    pytest.importorskip("numba")
    from metaopt.problems.uav import risk
    from metaopt.problems.uav.controls import wall_cost

    m = UavOnlinePathProblem(Scenario.paper(), threat_model="risk", encoding="controls", kernel="numba",
                             fallback="none", wall_clearance_m=4000.0, wall_weight_s=wall_weight_s,
                             risk_weight_s=risk_weight_s)
    pos, vel = m.initial_state()
    for shift_m, t_s in ((0.0, 0.0), (3000.0, 13.0)):  # the corner, then amid the threats
        at = pos + np.array([[shift_m, shift_m], [0, 0], [0, 0], [0, 0], [0, 0]])
        p = m.instance(at, vel, 45.0, t_s, samples=m.sample_threats(at, vel, t_s, np.random.default_rng(3)))
        rng = np.random.default_rng(4)
        for n in (1, 7, 300):
            Y = p.lower + rng.random((n, p.dim)) * (p.upper - p.lower)
            ux, uy, out = np.empty((n, p.grid)), np.empty((n, p.grid)), np.empty((2, n))
            p._compiled.controls_cost(Y, p.threats, p._threat_vel, p.deviation, p.target_track, p.images,
                                      p.params, ux, uy, out)
            prob, extra = risk.check(ux, uy, p.risk_packed, p.risk_cells, p._compiled)
            objective = out[0] + risk_weight_s * prob if risk_weight_s else out[0]
            if wall_weight_s:
                objective = objective + wall_weight_s * wall_cost(ux[:, 1:p.legs + 1], uy[:, 1:p.legs + 1],
                                                                  p.half_width_m, 4000.0)
            got = p._run(Y)
            assert np.array_equal(got[0], objective) and np.array_equal(got[1], out[1] + extra)
            assert np.array_equal(got[2], prob)


def test_the_compiled_pairwise_sum_is_numpys():
    pytest.importorskip("numba")
    from metaopt.problems.uav.kernel_risk import _pairwise_sum

    rng = np.random.default_rng(6)
    for n in (1, 7, 8, 9, 17, 18, 40, 128, 129, 300, 1000):
        for _ in range(20):
            a = rng.random(n) ** 3
            assert _pairwise_sum(a, 0, n) + 0.0 == np.add.reduce(a[None, :], axis=1)[0]
