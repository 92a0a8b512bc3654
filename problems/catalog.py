"""Named single-shot problems for ``problem=NAME`` (everything that is not a mission).

Each entry builds a problem from keyword parameters; the Hydra app looks names up here and knows
nothing of what the problems compute.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from functools import partial
from typing import Any

from problems.functions import FUNCTIONS, BenchmarkFunction, make_function
from problems.uav import EqualStepProblem, Scenario


def paper_t0(**options: Any) -> EqualStepProblem:
    """The plan at t = 0 of the paper's mission: a static 9-dimensional problem (the paper's fig. 6)."""
    sc = Scenario.paper()
    threats = [(a.x_m, a.y_m, a.radius_m) for a in sc.threats]
    return EqualStepProblem(
        (sc.uav.x_m, sc.uav.y_m), (sc.target.x_m, sc.target.y_m), sc.uav.heading_deg, threats,
        half_width_m=sc.half_width_m, **options,
    )


STATIC: dict[str, Callable[..., Any]] = {"paper_t0": paper_t0}
# The benchmark functions, each with the parameters dim, shifted, rotated and instance_seed.
FUNCTION_PROBLEMS: dict[str, Callable[..., BenchmarkFunction]] = {
    name: partial(make_function, name) for name in FUNCTIONS
}
STATIC.update(FUNCTION_PROBLEMS)


def parameters(name: str) -> tuple[str, ...]:
    """The keyword parameters the static problem ``name`` accepts."""
    if name == "paper_t0":  # every option of a plan but what the scenario fixes
        fixed = {"self", "start", "target", "heading_deg", "threats", "half_width_m"}
        return tuple(k for k in inspect.signature(EqualStepProblem).parameters if k not in fixed)
    return tuple(k for k in inspect.signature(make_function).parameters if k != "name")


def make_static(name: str, **params: Any) -> Any:
    """Build the static problem ``name``; raises ``ValueError`` naming an unknown name or parameter and
    what is allowed (the problem's own constructor checks the values)."""
    if not (isinstance(name, str) and name in STATIC):
        raise ValueError(f"problem={name!r}: allowed: {', '.join(sorted(STATIC))}")
    allowed = parameters(name)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"{unknown[0]}: not a parameter of problem {name!r}; allowed: {', '.join(allowed)}")
    return STATIC[name](**params)
