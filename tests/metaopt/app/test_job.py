"""metaopt.app.job: a config's values (every planning, mission, plan, budget, seed, output, reference and
tuning key) refused by ``build_job`` with one-line ConfigError naming the key, as the command line prints
it (in process: compose + build_job)."""

from __future__ import annotations

import pytest
from app_configs import compose as _compose
from app_configs import one_line_error as _one_line_error

from metaopt.app.job import build_job

# --- faults: values of a config -----------------------------------------------------------------------------


BAD_VALUES = [
    # the mission's own parameters
    ("problem.max_time_s=inf", "problem.max_time_s=inf"),
    ("problem.max_time_s=nan", "problem.max_time_s=nan"),
    ("problem.max_time_s=-1", "problem.max_time_s=-1"),
    ("problem.max_time_s=0", "problem.max_time_s=0"),
    ("problem.max_time_s=2.5", "problem.max_time_s=2.5"),
    ("problem.control_period_s=0", "problem.control_period_s=0"),
    ("problem.control_period_s=inf", "problem.control_period_s=inf"),
    ("problem.control_period_s=nan", "problem.control_period_s=nan"),
    ("problem.control_period_s=0.5", "problem.control_period_s=0.5"),
    ("problem.n_points=0", "problem.n_points=0"),
    ("problem.n_points=-3", "problem.n_points=-3"),
    # the planning model
    ("problem.threat_margin_m=nan", "problem.threat_margin_m=nan"),
    ("problem.threat_margin_m=inf", "problem.threat_margin_m=inf"),
    ("problem.threat_margin_m=-1", "problem.threat_margin_m=-1"),
    ("problem.horizon_m=-1", "problem.horizon_m=-1"),
    ("problem.horizon_m=0", "problem.horizon_m=0"),
    ("problem.horizon_m=inf", "problem.horizon_m=inf"),
    ("problem.horizon_m=nan", "problem.horizon_m=nan"),
    ("problem.heading_step_m=0", "problem.heading_step_m=0"),
    ("problem.heading_step_m=inf", "problem.heading_step_m=inf"),
    ("problem.fallback_horizon_s=0", "problem.fallback_horizon_s=0"),
    ("problem.fallback_horizon_s=601", "problem.fallback_horizon_s=601"),
    ("problem.fallback_horizon_s=nan", "problem.fallback_horizon_s=nan"),
    ("problem.robust_horizon_s=0", "problem.robust_horizon_s=0"),
    ("problem.robust_horizon_s=inf", "problem.robust_horizon_s=inf"),
    ("problem.threat_model=moving", "problem.threat_model='moving'"),
    ("problem.target_model=x", "problem.target_model='x'"),
    ("problem.encoding=polar", "problem.encoding='polar'"),
    ("problem.fallback=panic", "problem.fallback='panic'"),
    ("problem.fallback_threat_model=x", "problem.fallback_threat_model='x'"),
    # the plan options of the mission
    ("problem.yaw_unit=grad", "problem.yaw_unit='grad'"),
    ("problem.max_turn_deg=0", "problem.max_turn_deg=0"),
    ("problem.max_turn_deg=inf", "problem.max_turn_deg=inf"),
    ("problem.max_turn_deg=nan", "problem.max_turn_deg=nan"),
    ("problem.min_segment_m=0", "problem.min_segment_m=0"),
    ("problem.min_segment_m=-5", "problem.min_segment_m=-5"),
    ("problem.distance_floor_m=0", "problem.distance_floor_m=0"),
    ("problem=paper_robust problem.distance_floor_m=5000", "problem.distance_floor_m=5000"),
    # budgets and the planner
    ("budget.evaluations_per_plan=-5", "budget.evaluations_per_plan=-5"),
    ("budget.evaluations_per_plan=0", "budget.evaluations_per_plan=0"),
    ("budget.max_evaluations=0", "budget.max_evaluations=0"),
    ("budget.max_evaluations=-1", "budget.max_evaluations=-1"),
    ("budget.max_iterations=0", "budget.max_iterations=0"),
    ("budget.max_seconds=inf", "budget.max_seconds=inf"),
    ("budget.max_seconds=nan", "budget.max_seconds=nan"),
    ("budget.max_seconds=0", "budget.max_seconds=0"),
    ("budget.max_seconds=-1", "budget.max_seconds=-1"),
    ("planner.deadline_s=0", "planner.deadline_s=0"),
    ("planner.deadline_s=inf", "planner.deadline_s=inf"),
    ("planner.deadline_s=nan", "planner.deadline_s=nan"),
    ("planner.deadline_s=-1", "planner.deadline_s=-1"),
    # seeds and output
    ("seed=-1", "seed=-1"),
    ("scenario_seed=-2", "scenario_seed=-2"),
    ("output.plans_shown=0", "output.plans_shown=0"),
    # the reference beside the optimizer: only where its bound is certified
    ("reference.lower_bound=true problem.threat_model=robust", "threat_model=static only"),
    ("reference.lower_bound=true problem.threat_model=predicted", "threat_model=static only"),
    ("reference.lower_bound=true problem.encoding=heading", "encoding=equal_step only"),
    ("reference.lower_bound=true problem=sphere", "problem=sphere: task 'static' has no reference"),
    ("reference.lower_bound=true problem=paper_t0", "problem=paper_t0: task 'static' has no reference"),
    # tuning
    ("tune.metric=nope", "tune.metric='nope'"),
    ("tune.metric=success problem=sphere", "tune.metric='success'"),
    ("tune.metric=gap_to_optimum", "tune.metric='gap_to_optimum'"),
    ("tune.metric=t0_gap problem=sphere", "needs a problem with a literal cost"),
    ("tune.metric=t0_gap problem=paper_t0", "needs tune.lower_bound=NUMBER"),
    ("tune.metric=t0_gap", "reference.lower_bound=true"),
    ("tune.metric=objective tune.lower_bound=nan", "tune.lower_bound=nan"),
    ("tune.metric=objective tune.lower_bound=-1", "tune.lower_bound=-1"),
    ("tune.metric=objective tune.lower_bound=inf", "tune.lower_bound=inf"),
    # static problems
    ("problem=paper_t0 problem.n_points=0", "problem.n_points=0"),
    ("problem=paper_t0 problem.max_turn_deg=nan", "problem.max_turn_deg=nan"),
    ("problem=paper_t0 problem.yaw_unit=x", "problem.yaw_unit='x'"),
    ("problem=sphere problem.dim=0", "problem.dim=0"),
    ("problem=rosenbrock problem.dim=1", "problem.dim=1"),
    ("problem=sphere problem.instance_seed=-1", "problem.instance_seed=-1"),
]


@pytest.mark.parametrize("overrides, needle", BAD_VALUES, ids=[c[0] for c in BAD_VALUES])
def test_bad_value_is_one_line_naming_the_key(overrides, needle):
    msg = _one_line_error(["+optimizer=de", *overrides.split()])
    assert needle in msg, msg


@pytest.mark.parametrize("overrides, needle", [
    ("+optimizer=convex problem=sphere", "convex solves plans of the UAV problem only"),
    ("+optimizer=convex problem.threat_model=robust", "threat_model=static only"),
    ("+optimizer=pso optimizer.inertia=inf", "optimizer.inertia=inf"),
    ("+optimizer=de optimizer.mutation=1.5", "mutation_max"),
    ("+optimizer=de budget.evaluations_per_plan=5 budget.max_evaluations=6", "set only one"),
])
def test_optimizer_and_budget_mismatches(overrides, needle):
    assert needle in _one_line_error(overrides.split())


def test_good_values_build():
    job = build_job(_compose(["+optimizer=de", "budget.evaluations_per_plan=50", "problem.max_time_s=3",
                              "problem.threat_model=robust", "problem.horizon_m=4000"]))
    assert job.budget.max_evaluations == 50 and job.meta["budget"]["max_evaluations"] == 50
    assert job.task.mission.planning.threat_model == "robust" and job.task.mission.planning.horizon_m == 4000.0


def test_keys_a_sweep_adds_are_refused_by_the_job_with_the_closest_match():
    """In a sweep, ``++optimizer.KEY`` / ``++problem.KEY`` reach the job's config unchecked by the schema:
    the job names the key, the closest allowed one and every allowed one."""
    msg = _one_line_error(["+optimizer=de", "++optimizer.recombnation=0.5"])
    assert msg.startswith("optimizer.recombnation: not a parameter of optimizer 'de' (did you mean "
                          "'recombination'?); allowed: population_size"), msg
    msg = _one_line_error(["+optimizer=de", "problem=paper_t0", "++problem.dim=3"])
    assert msg.startswith("problem.dim: not a parameter of problem 'paper_t0'; allowed: n_points"), msg
