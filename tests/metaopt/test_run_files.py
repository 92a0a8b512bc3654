"""metaopt.run_files (the run files' one owner: a writer and a reader for each) and metaopt.run_figures
(a run's figures, drawn from those files): round trips at full precision, readers that accept newer and
older files, the series the figures draw checked by hand, and the app writing then drawing; then the
readers given malformed tables."""

from __future__ import annotations

import csv
import io
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from metaopt.problems.uav import MissionResult, PlanRecord, Scenario
from metaopt.problems.uav.scenario import Aircraft
from PIL import Image
from repo_paths import ROOT

from metaopt import run_files
from metaopt.core import History
from metaopt.uav import figures as run_figures
from metaopt.uav import run_files as mission_files
from metaopt.uav.task import MissionTask

SCENARIO = Scenario(uav=Aircraft("uav0", 0.0, 0.0, 0.0, 200.0, 5000.0),
                    target=Aircraft("target", 9000.0, 0.0, 180.0, 100.0, 4000.0),
                    threats=(Aircraft("threat1", 1000.0, 500.0, 90.0, 0.0, 300.0),))


def _plan(t, extra=None, feasible=True):
    wp = np.array([[200.0 * t, 0.0], [4000.0, 100.0 * t], [9000.0 - 100 * t, 0.0]])
    return PlanRecord(t_s=float(t), waypoints_m=wp, objective=1234.5678901234567 + t, violation=0.0 if feasible else 2.5,
                      paper_cost=1234.5678901234567 + t if feasible else math.inf, feasible=feasible,
                      evaluations=100 + t, iterations=3, wall_s=0.0123456789, distance_to_target_m=9000.0,
                      stop_reason="max_iterations", extra=dict(extra or {}))


def mission(outcome="shot_down", terminal=2.5):
    """UAV0 flies east at 200 m/s, turning by 0, 30 and 60 degrees at t = 0, 1, 2; a threat sits still at
    (1000, 500) with radius 300; the target flies west."""
    headings = [0.0, 0.0, 30.0, 90.0]
    traj = []
    for t in range(4):
        traj += [(float(t), "uav0", 200.0 * t, 0.0, headings[t], 10.0 * t),
                 (float(t), "target", 9000.0 - 100 * t, 0.0, 180.0, math.nan),
                 (float(t), "threat1", 1000.0, 500.0, 90.0, math.nan)]
    h = History(np.array([0, 1, 2]), np.array([10, 20, 30]), np.array([5.0, 1 / 3, 0.1]), np.array([1.0, 0.0, 0.0]))
    fp = SimpleNamespace(x=np.array([0.25, -0.5]), objective=0.1, feasible=True, evaluations=30, iterations=2,
                         history=h)
    problem = SimpleNamespace(paper_cost=lambda X: np.full(len(X), 0.2), options={"max_turn_deg": 30.0})
    plans = [_plan(0, {"lower_bound": 1000.25, "upper_bound": 1300.0}), _plan(1, {"lower_bound": 1001.0}),
             _plan(2, feasible=False)]
    return MissionResult(outcome=outcome, terminal_time_s=terminal, trajectory=traj, plans=plans,
                         min_threat_clearance_m=-12.5, max_turn_deg=60.0, turn_violations=1, flown_length_m=600.0,
                         first_plan=fp, first_problem=problem)


@pytest.fixture
def run_dir(tmp_path):
    mission_files.write_mission(tmp_path, mission(), SCENARIO, {"optimizer": "wpa", "seed": 3, "scenario_seed": 1,
                                                            "problem": "toy"})
    return tmp_path


# --- writers and readers ---------------------------------------------------------------------------------


def test_mission_files_round_trip_at_full_precision(run_dir):
    run = MissionTask.read_run(run_dir)
    r = run.result
    assert (r["optimizer"], r["outcome"], r["terminal_time_s"], r["replans"]) == ("wpa", "shot_down", 2.5, 3)
    assert r["first_plan"]["x"] == [0.25, -0.5] and r["first_plan"]["paper_cost"] == 0.2
    assert r["scenario"] == {"half_width_m": 10000.0, "threat_radius_m": {"threat1": 300.0}, "uav": "uav0",
                             "target": "target", "uav_range_m": 5000.0, "max_turn_deg": 30.0}
    assert r["infeasible_plans"] == 1 and r["evaluations"] == 303
    assert run.aircraft == ["uav0", "target", "threat1"] and run.uav == "uav0" and run.target == "target"
    tr = run.tracks()
    assert tr["uav0"][:, 1].tolist() == [0.0, 200.0, 400.0, 600.0] and tr["uav0"][:, 3].tolist() == [0, 0, 30, 90]
    plans = run.plan_list()
    assert [p.t_s for p in plans] == [0.0, 1.0, 2.0] and [p.feasible for p in plans] == [True, True, False]
    np.testing.assert_array_equal(plans[1].waypoints_m, _plan(1).waypoints_m)
    rp = run.replans()
    assert rp["objective"].tolist() == [1234.5678901234567, 1235.5678901234567, 1236.5678901234567]
    assert rp["paper_cost"].iloc[2] == math.inf
    np.testing.assert_array_equal(run.convergence.best_objective, [5.0, 1 / 3, 0.1])  # every digit kept
    assert run.convergence.feasible_objective().tolist() == [math.inf, 1 / 3, 0.1]


def test_plan_extras_are_columns_of_their_own(run_dir):
    header = next(csv.reader((run_dir / "plans.csv").open()))
    assert header == [*mission_files.PLANS.names, "lower_bound", "upper_bound"]
    rp = MissionTask.read_run(run_dir).replans()
    assert rp["lower_bound"].tolist() == [1000.25, 1001.0, pytest.approx(math.nan, nan_ok=True)]
    assert rp["upper_bound"].iloc[0] == 1300.0 and math.isnan(rp["upper_bound"].iloc[1])


def test_readers_accept_newer_columns_and_older_files(run_dir):
    # a newer mission: trajectory.csv with a column this code does not know, empty for most aircraft
    rows = list(csv.reader((run_dir / "trajectory.csv").open()))
    rows[0].append("bank_angle_deg")
    for r in rows[1:]:
        r.append("12.5" if r[1] == "uav0" else "")
    with (run_dir / "trajectory.csv").open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    # an older one: result.json without the scenario's roles, plans.csv without extras
    r = json.loads((run_dir / "result.json").read_text())
    del r["scenario"]["uav"], r["scenario"]["target"], r["scenario"]["max_turn_deg"]
    r["planning"] = {"threat_model": "static"}  # and a newer key
    (run_dir / "result.json").write_text(json.dumps(r))
    rows = list(csv.reader((run_dir / "plans.csv").open()))
    with (run_dir / "plans.csv").open("w", newline="") as fh:
        csv.writer(fh).writerows([row[:12] for row in rows])
    run = MissionTask.read_run(run_dir)
    dev = run.trajectory["bank_angle_deg"]
    assert dev[run.trajectory["aircraft"] == "uav0"].tolist() == [12.5] * 4 and dev.isna().sum() == 8
    assert run.uav == "uav0" and run.target == "target"  # the first two aircraft of the file
    assert run.result["planning"] == {"threat_model": "static"}
    fig = run_figures.mission_figure(run)  # draws without the turn limit
    run_figures.plt.close(fig)


def test_static_files_round_trip(tmp_path):
    h = History(np.array([0, 1]), np.array([7, 14]), np.array([2.0, 0.5]), np.array([0.0, 0.0]))
    res = SimpleNamespace(objective=0.5, violation=0.0, feasible=True, evaluations=14, iterations=1,
                          stop_reason="max_evaluations", wall_time_s=0.01, x=np.array([1.0, 2.0]), history=h,
                          extra={"lower_bound": -math.inf})
    problem = SimpleNamespace(optimum_value=0.0)
    run_files.write_static(tmp_path, res, problem, {"optimizer": "de", "seed": 0, "scenario_seed": 0,
                                                    "problem": "sphere"})
    run = run_files.read_run(tmp_path)
    assert not run.tables and run.result["optimum_value"] == 0.0 and run.result["lower_bound"] is None
    assert run.convergence.evaluations.tolist() == [7, 14]


# --- what the figures draw -------------------------------------------------------------------------------


def test_clearance_turns_and_positions_at_the_end_by_hand(run_dir):
    run = MissionTask.read_run(run_dir)
    t, c = run_figures.clearance_series(run)
    assert t.tolist() == [0.0, 1.0, 2.0, 2.5]  # the recorded instants, then the end itself
    expect = [math.hypot(1000 - 200 * s, 500) - 300 for s in (0, 1, 2, 2.5)]
    np.testing.assert_allclose(c, expect)
    t, turn = run_figures.turn_series(run)
    assert t.tolist() == [0.0, 1.0, 2.0] and turn.tolist() == [0.0, 30.0, 60.0]  # t = 3 is after the end
    np.testing.assert_allclose(run_figures.position_at(run.tracks()["uav0"], 2.5), [500.0, 0.0])
    pts = run_figures.track_until(run.tracks()["uav0"], 2.5)
    assert pts[:, 0].tolist() == [0.0, 200.0, 400.0, 500.0]  # never past the hit


def test_mission_figure_has_units_a_legend_per_aircraft_and_the_hit(run_dir):
    run = MissionTask.read_run(run_dir)
    fig = run_figures.mission_figure(run, panels=3)
    maps, (ax_c, ax_h) = fig.axes[:3], fig.axes[3:5]
    assert all(ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)" for ax in maps)
    assert maps[-1].get_title() == "end, t = 2.50 s (last plan at t = 2 s)"
    assert "hit at t = 2.50 s" in [t.get_text() for t in maps[-1].texts]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["uav0 (UAV0)", "target", "threat1, disk r = 300 m"]
    assert any("hit" in x for x in legend)
    assert ax_c.get_ylabel() == "clearance to nearest threat disk (m)" and ax_h.get_xlabel() == "t (s)"
    h_labels = ax_h.get_legend_handles_labels()[1]
    assert "turn limit 30 deg" in h_labels and "over the limit (1)" in h_labels
    assert "continuous-time minimum -12.5 m" in ax_c.get_legend_handles_labels()[1]
    run_figures.plt.close(fig)


def test_draw_run_writes_the_figures_and_the_animation(run_dir):
    written = run_figures.draw_mission(MissionTask.read_run(run_dir), panels=2, animation=True)
    assert [p.name for p in written] == ["mission.png", "mission.gif", "convergence.png"]
    gif = Image.open(run_dir / "mission.gif")
    assert gif.n_frames == 4  # t = 0, 1, 2 and the end at 2.5 s
    for name in ("mission.png", "convergence.png"):
        assert (run_dir / name).read_bytes().startswith(b"\x89PNG")


def test_the_app_writes_its_files_then_draws_from_them(tmp_path):
    from hydra import compose, initialize_config_module

    from metaopt.app.job import build_job, run_job
    from metaopt.app.schema import register_configs

    register_configs()
    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "+optimizer=wpa", "optimizer.pack_size=10", "budget.max_iterations=1", "problem.max_time_s=3",
            "output.animation=true", "output.plans_shown=2"])
    job = build_job(cfg)
    assert job.output.animation and job.output.plans_shown == 2
    summary = run_job(job, tmp_path)
    assert run_files.read_result(tmp_path / "result.json") == json.loads(json.dumps(summary))
    for name in ("trajectory.csv", "plans.csv", "convergence.csv", "mission.png", "convergence.png", "mission.gif"):
        assert (tmp_path / name).is_file(), name
    assert not list(tmp_path.glob("*.tmp"))


def test_docs_list_the_declared_columns():
    from metaopt import docblocks

    page = ROOT / "docs" / "files.md"
    for fmt in (mission_files.TRAJECTORY, mission_files.PLANS, run_files.CONVERGENCE):
        block = docblocks.read_block(page, f"columns:{fmt.file_name}")
        assert block.strip() == fmt.describe(), fmt.file_name


# --- faults: the readers given malformed tables -------------------------------------------------------------


@pytest.mark.parametrize("text, needle", [
    ("t,aircraft,x,y,heading_deg\n0,uav0,1,2\n", "line 2 has 4 cells"),
    ("t,aircraft,x,y\n0,uav0,1,2\n", "misses column(s) heading_deg"),
    ("t,aircraft,x,y,heading_deg\n0,uav0,1,2,1e999x\n", "'1e999x' is not a number"),
    ('t,aircraft,x,y,heading_deg\n0,"uav0,1,2,3\n', "line 2 has 2 cells"),  # an unclosed quote
])
def test_read_table_names_the_line_and_column(tmp_path, text, needle):
    p = tmp_path / "trajectory.csv"
    p.write_text(text)
    with pytest.raises(run_files.RunFileError) as e:
        mission_files.read_trajectory(p)
    assert str(e.value).startswith(str(p)) and needle in str(e.value)


def test_read_table_keeps_values_exactly(tmp_path):
    p = tmp_path / "convergence.csv"
    buf = io.StringIO()
    csv.writer(buf).writerows([["iteration", "evaluations", "best_objective", "best_violation", "new"],
                               [0, 10, repr(0.1 + 0.2), "inf", ""], [1, 20.0, "-inf", "0", "7"]])
    p.write_text(buf.getvalue())
    df = run_files.read_table(p, run_files.CONVERGENCE)
    assert df["best_objective"].tolist() == [0.1 + 0.2, -math.inf] and df["evaluations"].tolist() == [10, 20]
    assert df["best_violation"].tolist() == [math.inf, 0.0] and df["new"].isna().tolist() == [True, False]
