"""The clairvoyant ceiling (issue 10, section 1): the search, its replay, and ``python -m metaopt.uav.ceiling``."""

import json
import math

import numpy as np
import pytest
from metaopt.problems.uav import Aircraft, Scenario, UavOnlinePathProblem
from metaopt.problems.uav.ceiling import (
    CeilingReplayError,
    CeilingSettings,
    _leg_clear,
    _threat_pieces,
    ceiling,
    check_replay,
    replay,
    search,
)
from metaopt.problems.uav.geometry import wrap_deg
from metaopt.problems.uav.simulation import Track, closest_approach, fly_straight, move_reflecting

import metaopt
from metaopt.uav import ceiling as cli

COARSE = CeilingSettings(cell_m=200.0)


def scenario(threats=(), target=(1730.0, 45.0, 0.0, 0.0), uav_range_m=300.0, half_width_m=10_000.0,
             uav=(0.0, 0.0, 0.0)):
    """UAV0 at ``uav`` (x, y, heading) at 200 m/s; target and threats as (x, y, heading, speed[, radius])."""
    return Scenario(
        uav=Aircraft("uav0", *uav, 200.0, uav_range_m),
        target=Aircraft("target", *target, 100.0),
        threats=tuple(Aircraft(f"threat{i + 1}", *t) for i, t in enumerate(threats)),
        half_width_m=half_width_m,
    )


def mission(sc, max_time_s=30.0):
    return UavOnlinePathProblem(sc, max_time_s=max_time_s)


def brute_force_first_success(m, scenario_seed, turns_deg, margin_m, depth):
    """The first step <= depth at which some sequence of ``turns_deg`` succeeds, or None: a depth-first
    enumeration of every sequence with the simulator's own kinematics (fly_straight, closest_approach),
    with the search's margin semantics (threat radius + margin, range - margin, the band in between
    the range +- margin discarded)."""
    sc = m.scenario
    future = m.enemy_future(scenario_seed, depth)
    pos0, _ = m.initial_state()
    target = [pos0[1]] + [tracks[0].points_m[-1] for tracks in future]
    radii = [a.radius_m + margin_m for a in sc.threats]
    best = [None]

    def visit(pos, heading, t):
        if best[0] is not None and t + 1 >= best[0]:
            return
        for turn in turns_deg:
            h = float(wrap_deg(heading + turn))
            leg = fly_straight(pos, h, sc.uav.speed_m_s, 1.0)
            if any(closest_approach(leg, future[t][1 + j], r)[1] is not None for j, r in enumerate(radii)):
                continue
            end = leg.points_m[-1]
            d = float(np.hypot(*(end - target[t + 1])))
            if d <= sc.uav.radius_m - margin_m:
                best[0] = t + 1
            elif d > sc.uav.radius_m + margin_m and t + 1 < depth:
                visit(end, h, t + 1)

    visit(pos0[0], sc.uav.heading_deg, 0)
    return best[0]


def uav_rows(flown):
    return np.array([(t, x, y) for t, name, x, y, *_ in flown.trajectory if name == "uav0"])


# ------------------------------------------------------------------------------------------ search


def test_straight_pursuit_of_a_static_target_is_found_at_the_closed_form_time():
    # 10 100 m ahead, range 3000 m (1 m margin): the first whole second with 10100 - 200 t <= 2999 is 36
    m = mission(scenario(threats=[(0.0, 9000.0, 0.0, 0.0, 500.0)], target=(5100.0, 0.0, 0.0, 0.0),
                         uav_range_m=3000.0, uav=(-5000.0, 0.0, 0.0)), max_time_s=60.0)
    res, flown = ceiling(m, 0)
    assert res.found and res.time_s == 36.0 and res.lower_bound_s == 36.0 and res.proven_earliest
    assert np.allclose(res.headings_deg, 0.0)
    assert flown.outcome == "success" and flown.terminal_time_s == 36.0


def test_a_target_behind_needs_a_turn_and_the_replay_flies_it_exactly():
    m = mission(scenario(target=(-2500.0, 300.0, 0.0, 0.0), uav_range_m=500.0), max_time_s=60.0)
    res, flown = ceiling(m, 0)
    assert res.found and res.time_s > res.lower_bound_s  # the turn costs time over the straight bound
    assert np.max(np.abs(wrap_deg(np.diff(np.concatenate([[0.0], res.headings_deg]))))) <= 30.0 + 1e-9
    rows = uav_rows(flown)
    assert flown.outcome == "success" and flown.terminal_time_s == res.time_s
    assert np.allclose(rows[:, 1:], res.path_m, atol=1e-6)
    assert flown.turn_violations == 0 and flown.max_plan_deviation_m < 1e-6


# A static disk on the straight line and a threat crossing it: the earliest success is later than the
# straight-line bound.
BLOCKED = [(900.0, 30.0, 0.0, 0.0, 300.0), (1100.0, -1500.0, 90.0, 200.0, 250.0)]


def test_exhaustive_search_finds_the_brute_force_earliest_success():
    m = mission(scenario(BLOCKED))
    turns = [-30.0, 0.0, 30.0]
    res, flown = ceiling(m, 0, CeilingSettings(turn_step_deg=30.0, cell_m=None))
    assert list(res.turns_deg) == turns
    assert res.found and res.time_s == 9.0 and res.lower_bound_s == 8.0
    # no sequence of the same controls succeeds earlier; the one found succeeds when claimed, when flown
    assert brute_force_first_success(m, 0, turns, 1.0, int(res.time_s) - 1) is None
    assert flown.outcome == "success" and flown.terminal_time_s == res.time_s
    assert flown.min_threat_clearance_m > 0.99  # never inside a disk (the 1 m margin, flown)


@pytest.mark.parametrize("seed", [0, 3])
def test_replay_of_paper_seeds_succeeds_when_claimed_and_never_enters_a_disk(seed):
    m = UavOnlinePathProblem(Scenario.paper())
    res, flown = ceiling(m, seed, COARSE)
    assert res.found and flown.outcome == "success" and flown.terminal_time_s == res.time_s
    assert flown.min_threat_clearance_m > 0.99 and flown.turn_violations == 0
    assert np.allclose(uav_rows(flown)[:, 1:], res.path_m, atol=1e-6)
    assert np.all(np.abs(res.path_m) <= m.scenario.half_width_m)  # stay_inside
    # the straight-line bound holds and the search found no success before its claim at a finer cell
    assert res.lower_bound_s <= res.time_s
    assert search(m, seed, CeilingSettings(cell_m=100.0)).time_s <= res.time_s


def test_impossible_by_construction_is_not_found():
    # a static threat on the static target, its disk wider than UAV0's missile range: every point from
    # which the target is in range lies inside the disk
    m = mission(scenario(threats=[(3000.0, 0.0, 0.0, 0.0, 400.0)], target=(3000.0, 0.0, 0.0, 0.0)),
                max_time_s=20.0)
    res, flown = ceiling(m, 0, COARSE)
    assert not res.found and res.time_s is None and res.stop_reason in ("max_time", "exhausted")
    assert res.rejected_threat > 0 and res.states_explored > 1
    # the partial path is flown (and audited) up to its end: never hit, never a success
    assert flown.outcome == "timeout" and flown.terminal_time_s == len(res.path_m) - 1
    assert flown.min_threat_clearance_m > 0


def test_a_start_inside_a_threat_disk_is_exhausted_at_once():
    m = mission(scenario(threats=[(100.0, 0.0, 0.0, 0.0, 500.0)]))
    res, flown = ceiling(m, 0, COARSE)
    assert not res.found and res.stop_reason == "exhausted" and res.layers == 1
    assert flown.outcome == "shot_down"


def test_out_of_reach_target_is_not_searched():
    # the target flies away at 400 m/s: it is never in range of a 200 m/s UAV0 within 30 s
    m = mission(scenario(target=(5000.0, 0.0, 0.0, 400.0), half_width_m=30_000.0))
    res, _ = ceiling(m, 0, COARSE)
    assert not res.found and res.lower_bound_s is None and res.layers == 0 and res.candidates == 0


def test_resolution_changes_how_thorough_the_search_is():
    m = UavOnlinePathProblem(Scenario.paper())
    coarse = search(m, 2, CeilingSettings(cell_m=400.0))
    fine = search(m, 2, CeilingSettings(cell_m=200.0))
    fewer_turns = search(m, 2, CeilingSettings(cell_m=200.0, turn_step_deg=10.0))
    assert len(coarse.turns_deg) == 13 and len(fewer_turns.turns_deg) == 7
    assert coarse.states_explored < fine.states_explored
    assert fewer_turns.candidates < fine.candidates
    assert fine.candidates == sum(p["candidates"] for p in fine.passes)
    beam = search(m, 2, CeilingSettings(cell_m=200.0, max_states=50))
    assert beam.truncated_layers > 0 and beam.states_per_layer.max() <= 50
    t = fine.thoroughness()
    assert t["states_explored"] == fine.states_explored and t["settings"]["cell_m"] == 200.0
    json.dumps(t)  # plain values only


def test_numba_and_numpy_kernels_give_the_same_search():
    m = UavOnlinePathProblem(Scenario.paper())
    a = search(m, 2, COARSE)
    b = search(m, 2, CeilingSettings(cell_m=200.0, kernel="numpy"))
    assert a.time_s == b.time_s and a.passes == b.passes
    np.testing.assert_array_equal(a.states_per_layer, b.states_per_layer)
    np.testing.assert_array_equal(a.path_m, b.path_m)
    m2 = mission(scenario(BLOCKED))
    for cell in (None, 50.0):
        a = search(m2, 0, CeilingSettings(cell_m=cell, turn_step_deg=15.0))
        b = search(m2, 0, CeilingSettings(cell_m=cell, turn_step_deg=15.0, kernel="numpy"))
        assert a.time_s == b.time_s and a.states_explored == b.states_explored and a.merged == b.merged


def test_leg_check_agrees_with_closest_approach_on_reflecting_tracks():
    rng = np.random.default_rng(5)
    hw, radius = 2000.0, 300.0
    disagreements = checked = 0
    for _ in range(400):
        q = rng.uniform(-hw, hw, 2)
        v = rng.uniform(-300.0, 300.0, 2)
        track, _ = move_reflecting(q, v, 1.0, hw)
        p = q + rng.uniform(-700.0, 700.0, 2)
        leg = fly_straight(p, rng.uniform(-180, 180), 200.0, 1.0)
        d, contact = closest_approach(leg, track, radius)
        if abs(d - radius) < 1e-6:
            continue  # the two closed forms may round either way at the very edge
        still = Track(np.array([0.0, 1.0]), np.array([[9e9, 9e9], [9e9, 9e9]]))
        pieces, counts = _threat_pieces([[still, track]], 1)
        w = leg.points_m[-1] - leg.points_m[0]
        clear = _leg_clear(p[0], p[1], w[0], w[1], pieces, counts, 0, np.array([radius * radius]))
        checked += 1
        disagreements += clear != (contact is None)
    assert checked > 300 and disagreements == 0


def test_a_replay_that_disagrees_is_refused():
    m = mission(scenario(BLOCKED))
    res = search(m, 0, COARSE)
    flown = replay(m, res, 0)
    check_replay(res, flown)
    res.time_s = res.time_s - 1.0
    with pytest.raises(CeilingReplayError, match="replay gave success"):
        check_replay(res, flown)


@pytest.mark.parametrize("kwargs, match", [
    ({"turn_step_deg": 0.0}, "turn_step_deg"), ({"cell_m": -1.0}, "cell_m"), ({"margin_m": math.nan}, "margin_m"),
    ({"max_states": 0}, "max_states"), ({"kernel": "cuda"}, "kernel"), ({"heading_cell_deg": 400.0}, "heading"),
])
def test_bad_settings_are_refused_in_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as e:
        CeilingSettings(**kwargs)
    assert "\n" not in str(e.value)


def test_turn_set_includes_the_limit():
    assert list(CeilingSettings(turn_step_deg=12.0).turns_deg(30.0)) == [-30, -24, -12, 0, 12, 24, 30]
    assert list(CeilingSettings(turn_step_deg=30.0).turns_deg(30.0)) == [-30, 0, 30]


# ---------------------------------------------------------------------------- against the planners


def _planner_check(seeds, models, budget):
    """Every seed a planner wins, the ceiling wins no later (a ceiling beaten is a bug in the ceiling)."""
    compared = 0
    for model in models:
        m = UavOnlinePathProblem(Scenario.paper(), **model)
        for seed in seeds:
            planner = m.run(metaopt.make("de"), metaopt.Budget(max_evaluations=budget), seed=0,
                            scenario_seed=seed)
            if planner.outcome != "success":
                continue
            inside = bool(np.all(np.abs(uav_rows(planner)[:, 1:]) <= m.scenario.half_width_m))
            res, flown = ceiling(m, seed, CeilingSettings(stay_inside=inside))
            assert flown.outcome == "success", (model, seed)
            assert flown.terminal_time_s <= planner.terminal_time_s, (model, seed, planner.terminal_time_s)
            compared += 1
    return compared


def test_the_ceiling_is_no_later_than_a_planner():
    assert _planner_check([0, 2], [{"threat_model": "predicted", "fallback": "evasive"}], 2000) == 2


@pytest.mark.slow
def test_the_ceiling_is_no_later_than_any_planner_on_more_seeds():
    models = [{"threat_model": "predicted", "fallback": "evasive"},
              {"threat_model": "robust", "fallback": "evasive", "encoding": "heading", "horizon_m": 8000.0,
               "target_model": "predicted"}]
    assert _planner_check(range(6), models, 2000) >= 8


# ------------------------------------------------------------------------------------------- the CLI


def run_cli(capsys, *args):
    code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_writes_a_mission_run_per_seed_and_a_summary(tmp_path, capsys):
    out = tmp_path / "ceil"
    code, stdout, _ = run_cli(capsys, "--scenario-seeds", "0", "6", "--out", out, "--cell-m", "200")
    assert code == 0
    lines = stdout.strip().splitlines()
    assert lines[0].startswith("seed 0: found: success at 37 s") and lines[1].startswith("seed 6: found")
    for seed in (0, 6):
        d = out / f"seed_{seed}"
        result = json.loads((d / "result.json").read_text())
        assert result["optimizer"] == "ceiling" and result["scenario_seed"] == seed and result["seed"] == seed
        assert result["outcome"] == "success" and result["found"] is True
        assert result["terminal_time_s"] == result["ceiling_time_s"]
        assert result["ceiling"]["settings"]["cell_m"] == 200.0 and result["ceiling"]["states_explored"] > 0
        header = (d / "trajectory.csv").read_text().splitlines()[0]
        assert header == "t,aircraft,x,y,heading_deg,plan_deviation_m"
        rows = (d / "trajectory.csv").read_text().splitlines()[1:]
        assert len(rows) == 5 * (int(result["terminal_time_s"]) + 1)
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("scenario_seed,found,ceiling_time_s") and len(summary) == 3
    md = (out / "summary.md").read_text()
    assert "not that none exists" in md and "Totals: 2 seeds, 2 found, 0 not found" in md


def test_cli_resumes_finished_seeds_and_redoes_changed_settings(tmp_path, capsys, monkeypatch):
    out = tmp_path / "ceil"
    run_cli(capsys, "--scenario-seeds", "0", "--out", out, "--cell-m", "200")
    first = (out / "seed_0" / "result.json").read_text()
    code, stdout, _ = run_cli(capsys, "--scenario-seeds", "0-1", "--out", out, "--cell-m", "200")
    assert code == 0 and stdout.startswith("seed 0: resumed, found") and "seed 1: found" in stdout
    assert (out / "seed_0" / "result.json").read_text() == first
    code, stdout, _ = run_cli(capsys, "--scenario-seeds", "0", "--out", out, "--cell-m", "400")
    assert "resumed" not in stdout
    assert json.loads((out / "seed_0" / "result.json").read_text())["ceiling"]["settings"]["cell_m"] == 400.0

    # an interrupted run keeps the seeds it finished; the same command resumes them
    real = cli.ceiling
    calls = []

    def interrupted(m, seed, settings):
        calls.append(seed)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(m, seed, settings)

    monkeypatch.setattr(cli, "ceiling", interrupted)
    fresh = tmp_path / "fresh"
    code, _, stderr = run_cli(capsys, "--scenario-seeds", "2", "6", "--out", fresh, "--cell-m", "200")
    assert code == 130 and "interrupted after 1 of 2 seeds" in stderr
    assert (fresh / "seed_2" / "result.json").exists() and not (fresh / "seed_6" / "result.json").exists()
    monkeypatch.setattr(cli, "ceiling", real)
    code, stdout, _ = run_cli(capsys, "--scenario-seeds", "2", "6", "--out", fresh, "--cell-m", "200")
    assert code == 0 and stdout.startswith("seed 2: resumed") and "seed 6: found" in stdout


@pytest.mark.parametrize("tokens, seeds", [
    (["0", "1", "2"], [0, 1, 2]), (["0-3"], [0, 1, 2, 3]), (["range(3)"], [0, 1, 2]),
    (["range(2,", "8,", "3)"], [2, 5]), (["4,1", "1", "0-1"], [4, 1, 0]), (["range(5, 7)", "9"], [5, 6, 9]),
])
def test_seed_syntax(tokens, seeds):
    assert cli.parse_seeds(tokens) == seeds


@pytest.mark.parametrize("args, match", [
    (["--scenario-seeds", "abc"], "'abc' is not a seed"),
    (["--scenario-seeds", "-3"], "--scenario-seeds"),
    (["--scenario-seeds", "1.5"], "'1.5' is not a seed"),
    (["--scenario-seeds", "range(0)"], "no seeds"),
    (["--scenario-seeds", "5-2"], "'5-2' is empty"),
    (["--scenario-seeds", "0", "--cell-m", "-5"], "--cell-m=-5.0"),
    (["--scenario-seeds", "0", "--max-time-s", "0"], "--max-time-s=0.0"),
    (["--scenario-seeds", "0", "--turn-step-deg", "x"], "--turn-step-deg"),
])
def test_cli_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, args, match):
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as e:
        cli.main([*args, "--out", str(out)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.startswith("metaopt.uav.ceiling: error: ") and match in err
    assert err.count("\n") == 1
    assert not out.exists()


def test_cli_unwritable_out_exits_2_with_one_line(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        with pytest.raises(SystemExit) as e:
            cli.main(["--scenario-seeds", "0", "--out", str(out)])
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.startswith("metaopt.uav.ceiling: error: --out") and err.count("\n") == 1
    assert blocker.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
