"""The ceiling's search fed an enemies' future other than the scenario seed's (the seam an online use of
the search needs): the same search, driven only by the future it is given."""

import numpy as np
import pytest
from metaopt.problems.uav import Aircraft, Scenario, UavOnlinePathProblem
from metaopt.problems.uav.ceiling import CeilingSettings, EnemyFuture, enemy_future, search
from metaopt.problems.uav.simulation import Track

COARSE = CeilingSettings(cell_m=200.0)


def same(a, b):
    return (a.found, a.time_s, a.stop_reason, a.passes) == (b.found, b.time_s, b.stop_reason, b.passes) \
        and np.array_equal(a.path_m, b.path_m) and np.array_equal(a.headings_deg, b.headings_deg)


def test_the_true_future_given_explicitly_is_the_search_of_its_seed():
    m = UavOnlinePathProblem(Scenario.paper())
    assert same(search(m, 3, COARSE, future=enemy_future(m, 3)), search(m, 3, COARSE))


def test_the_future_given_overrides_the_scenario_seed():
    m = UavOnlinePathProblem(Scenario.paper())
    fed = search(m, 0, COARSE, future=enemy_future(m, 3))
    assert same(fed, search(m, 3, COARSE))
    assert not same(fed, search(m, 0, COARSE))  # the seeds' searches differ, so the future decided


def _line_scenario(threat_xy):
    return Scenario(uav=Aircraft("uav0", 0.0, 0.0, 0.0, 200.0, 300.0),
                    target=Aircraft("target", 3000.0, 0.0, 0.0, 0.0, 100.0),
                    threats=(Aircraft("threat1", *threat_xy, 0.0, 0.0, 400.0),), half_width_m=10_000.0)


def _parked(sc, threat_xy, steps):
    """A future with the target and the threat parked: the target where the scenario has it, the threat
    at ``threat_xy`` (not where the scenario puts it)."""
    def still(p):
        return Track(np.array([0.0, 1.0]), np.array([p, p], dtype=float))
    return EnemyFuture.from_tracks([[still((sc.target.x_m, sc.target.y_m)), still(threat_xy)]] * steps)


def test_a_threat_that_exists_only_in_the_future_given_is_avoided():
    sc = _line_scenario((0.0, 9000.0))  # in the scenario the threat is far off the straight line
    m = UavOnlinePathProblem(sc, max_time_s=40.0)
    free = search(m, 0, COARSE)
    blocked = search(m, 0, COARSE, future=_parked(sc, (1500.0, 0.0), 40))
    assert free.found and free.time_s == 14.0  # 3000 m at 200 m/s, in range (299 m) after 14 s
    assert blocked.found and blocked.time_s > free.time_s
    d = np.hypot(blocked.path_m[:, 0] - 1500.0, blocked.path_m[:, 1])
    assert d.min() > 400.0  # every whole-step position outside the fed threat's disk
    assert blocked.rejected_threat > 0 and free.rejected_threat == 0


def test_a_short_future_bounds_the_search_and_a_bad_one_is_refused():
    sc = _line_scenario((0.0, 9000.0))
    m = UavOnlinePathProblem(sc, max_time_s=40.0)
    short = search(m, 0, COARSE, future=_parked(sc, (0.0, 9000.0), 10))
    assert not short.found and short.stop_reason == "max_time" and short.lower_bound_s is None
    with pytest.raises(ValueError, match="future: 41 steps"):
        search(m, 0, COARSE, future=_parked(sc, (0.0, 9000.0), 41))
    two = EnemyFuture(np.zeros((5, 2, 1, 6)), np.zeros((5, 2), dtype=np.int64), np.zeros((6, 2)))
    with pytest.raises(ValueError, match="of 2 threats"):
        search(m, 0, COARSE, future=two)
    with pytest.raises(ValueError, match="tracks"):
        EnemyFuture.from_tracks([])
