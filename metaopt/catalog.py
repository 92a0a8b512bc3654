"""The built-in problems of ``problem=NAME``, registered with :func:`metaopt.register_problem`.

- the benchmark functions (:mod:`metaopt.problems.functions`): ``dim``, ``shifted``, ``rotated``,
  ``instance_seed``;
- ``paper_t0``: the plan at t = 0 of the paper's mission, a static problem;
- ``paper`` and ``paper_literal``: the paper's mission under receding horizon control. Their parameters
  are the mission's own (``control_period_s``, ``max_time_s``, ``n_points``), every field of the planning
  model (:class:`metaopt.problems.uav.mission.PlanningModel`) and the plan options: a field added to the
  planning model is a parameter here, with its default, without editing this file. The values each
  preset uses live in ``conf/problem/*.yaml``, not here.

The parameter dataclasses are generated from the signatures and fields they expose, so that the defaults
have one home: the problem classes. The Hydra app knows nothing of what the problems compute.
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from collections.abc import Callable, Iterable
from functools import partial
from typing import Any

from metaopt.problems.functions import FUNCTIONS, BenchmarkFunction, make_function
from metaopt.problems.uav import EqualStepProblem, Scenario, UavOnlinePathProblem, paper_t0
from metaopt.problems.uav.options import PlanningModel
from metaopt.registry import make_problem, problem_parameters, register_problem

_SCALARS = (bool, int, float, str)
# What the scenario or the mission sets in every plan, so it is not a plan option of the config.
_FIXED_BY_MISSION = {"self", "start", "target", "heading_deg", "threats", "n_points", "half_width_m",
                     "threat_velocities_m_s", "threat_model", "speed_m_s", "enemy_turns", "robust_horizon_s",
                     "risk"}


def _hints(obj: Any) -> dict[str, Any]:
    try:
        return typing.get_type_hints(obj)
    except Exception:  # an annotation that cannot be resolved: the field is then untyped
        return {}


def _signature_fields(func: Callable[..., Any], skip: Iterable[str]) -> list[tuple[str, Any, Any]]:
    """``(name, type, field)`` of the keyword parameters of ``func`` whose default is a plain scalar or
    ``None`` (what a config can hold), except ``skip``."""
    hints = _hints(func.__init__ if isinstance(func, type) else func)
    out = []
    for p in inspect.signature(func).parameters.values():
        if p.name in skip or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.default is p.empty:
            continue
        if p.default is not None and not isinstance(p.default, _SCALARS):
            continue
        out.append((p.name, hints.get(p.name, Any), dataclasses.field(default=p.default)))
    return out


def _model_fields(cls: type) -> list[tuple[str, Any, Any]]:
    hints = _hints(cls)
    return [(f.name, hints.get(f.name, Any), dataclasses.field(default=f.default))
            for f in dataclasses.fields(cls) if f.init]


def _unique(fields: Iterable[tuple[str, Any, Any]]) -> list[tuple[str, Any, Any]]:
    seen: dict[str, tuple[str, Any, Any]] = {}
    for f in fields:
        seen.setdefault(f[0], f)  # the first owner of a name wins (the planning model over the plan)
    return list(seen.values())


def _parameters(cls_name: str, fields: list[tuple[str, Any, Any]], build: Callable[..., Any],
                doc: str) -> type:
    """A dataclass of ``fields`` whose ``build()`` calls ``build(**fields)``."""
    cls = dataclasses.make_dataclass(
        cls_name, _unique(fields),
        namespace={"build": lambda self: build(**dataclasses.asdict(self)), "__doc__": doc},
    )
    cls.__module__ = __name__
    return cls


def _mission(scenario: Callable[[], Scenario]) -> Callable[..., UavOnlinePathProblem]:
    return lambda **params: UavOnlinePathProblem(scenario(), **params)


MISSION_FIELDS = [*_signature_fields(UavOnlinePathProblem, {"scenario", "planning"}),
                  *_model_fields(PlanningModel), *_signature_fields(EqualStepProblem, _FIXED_BY_MISSION)]
PaperT0 = register_problem("paper_t0")(_parameters(
    "PaperT0", _signature_fields(EqualStepProblem, _FIXED_BY_MISSION - {"n_points"}), paper_t0,
    "The plan at t = 0 of the paper's mission (a static problem): the plan options."))
Paper = register_problem("paper")(_parameters(
    "Paper", MISSION_FIELDS, _mission(Scenario.paper),
    "The paper's mission under receding horizon control: mission, planning model and plan options."))
PaperLiteral = register_problem("paper_literal")(_parameters(
    "PaperLiteral", MISSION_FIELDS, _mission(Scenario.paper),
    "The paper's mission under the paper's planning model (the values are conf/problem/paper_literal.yaml)."))
FUNCTION_PARAMETERS = {
    name: register_problem(name)(_parameters(
        f"Function_{name}", _signature_fields(make_function, {"name"}), partial(make_function, name),
        f"The benchmark function {name} (metaopt.problems.functions)."))
    for name in FUNCTIONS
}

MISSIONS = ("paper", "paper_literal")
STATIC: dict[str, Callable[..., Any]] = {"paper_t0": paper_t0}
# The benchmark functions, each with the parameters dim, shifted, rotated and instance_seed.
FUNCTION_PROBLEMS: dict[str, Callable[..., BenchmarkFunction]] = {
    name: partial(make_function, name) for name in FUNCTIONS
}
STATIC.update(FUNCTION_PROBLEMS)


def parameters(name: str) -> tuple[str, ...]:
    """The keyword parameters the built-in static problem ``name`` accepts."""
    return problem_parameters(name)


def make_static(name: str, **params: Any) -> Any:
    """Build the built-in static problem ``name``; raises ``ValueError`` naming an unknown name or
    parameter and what is allowed (the problem's own constructor checks the values)."""
    if not (isinstance(name, str) and name in STATIC):
        raise ValueError(f"problem={name!r}: allowed: {', '.join(sorted(STATIC))}")
    return make_problem(name, **params)
