"""metaopt.app.schema: every planning-model field and every registered problem's default is a typed key of
the composed config."""

from __future__ import annotations

import pytest
from app_configs import compose as _compose
from omegaconf import OmegaConf

import metaopt
from metaopt import registry
from metaopt.app.job import build_job
from metaopt.app.schema import register_configs


def test_every_planning_model_field_is_a_problem_key_with_the_models_default():
    """A field added to PlanningModel appears as problem.<field> with its default, in both presets."""
    import dataclasses

    from metaopt.problems.uav.options import PlanningModel

    for preset in ("paper", "paper_literal"):
        cfg = _compose(["+optimizer=de", f"problem={preset}"])
        for f in dataclasses.fields(PlanningModel):
            assert f.name in cfg.problem, (preset, f.name)
        mission = build_job(cfg).task.mission
        assert dataclasses.asdict(mission.planning) == {
            f.name: cfg.problem[f.name] for f in dataclasses.fields(PlanningModel)}


def test_every_problem_composes_to_its_registered_defaults():
    """problem=NAME, for every registered problem and preset, composes to the defaults the registry holds
    (one home for each default: the parameter dataclass, or the preset's values)."""
    register_configs()  # problems that other tests' plug-ins registered in this process too
    for name in metaopt.available_problems():
        cfg = _compose(["+optimizer=de", f"problem={name}"])
        got = OmegaConf.to_container(cfg.problem)
        assert got.pop("name") == name
        want = {k: list(v) if isinstance(v, tuple) else v for k, v in registry.problem_defaults(name).items()}
        assert got == want, name


def test_problem_schema_types_the_planning_fields():
    with pytest.raises(Exception, match="horizon_m"):
        _compose(["+optimizer=de", "problem.horizon_m=abc"])
    cfg = _compose(["+optimizer=de", "problem.horizon_m=null", "problem.warm_start=true"])
    assert cfg.problem.horizon_m is None and cfg.problem.warm_start is True
