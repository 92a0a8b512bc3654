"""Structured configs: the schema Hydra validates every config and override against.

The optimizer schemas are derived from the optimizers' own parameter dataclasses, so a newly registered
optimizer gets a validated ``+optimizer=NAME`` group entry (from its YAML file if it has one, or from its
defaults alone) without writing a schema by hand.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Optional

from hydra.core.config_store import ConfigStore

from metaopt.registry import available, optimizer_class


@dataclass
class BudgetConfig:
    """Per replan (or per static solve). ``evaluations_per_plan`` is the name the comparison sweeps use
    for ``max_evaluations``; set one or the other."""

    max_evaluations: Optional[int] = None  # noqa: UP045  (OmegaConf needs Optional, not "X | None")
    max_iterations: Optional[int] = None  # noqa: UP045
    max_seconds: Optional[float] = None  # noqa: UP045
    evaluations_per_plan: Optional[int] = None  # noqa: UP045


@dataclass
class PlannerConfig:
    deadline_s: Optional[float] = None  # noqa: UP045


@dataclass
class ReferenceConfig:
    """``lower_bound: true`` runs the convex reference beside the optimizer at every replan."""

    lower_bound: bool = False


@dataclass
class OutputConfig:
    """Figures of a run: ``plots`` (mission.png, convergence.png), ``plans_shown`` (map panels of
    mission.png), ``animation`` (mission.gif)."""

    plots: bool = True
    plans_shown: int = 3
    animation: bool = False


@dataclass
class PlanProblemConfig:
    """One static plan of the UAV problem (``problem=paper_t0``): the options of every plan."""

    name: str = "paper_t0"
    n_points: int = 9
    yaw_unit: str = "deg"
    start_heading_constraint: bool = True
    normalized: bool = False
    kernel: str = "auto"


@dataclass
class MissionProblemConfig(PlanProblemConfig):
    """A receding-horizon mission (``problem=paper``): the plan options plus the mission's own."""

    name: str = "paper"
    control_period_s: float = 1.0
    max_time_s: float = 300.0
    # The planning model (problems.uav.PlanningModel); these defaults are the paper's, the presets
    # conf/problem/paper.yaml and paper_literal.yaml set their own.
    threat_model: str = "static"
    target_model: str = "current"
    horizon_m: Optional[float] = None  # noqa: UP045
    encoding: str = "equal_step"
    heading_step_m: float = 1000.0
    fallback: str = "none"
    fallback_horizon_s: float = 10.0
    fallback_threat_model: Optional[str] = None  # noqa: UP045
    robust_horizon_s: Optional[float] = None  # noqa: UP045
    threat_margin_m: float = 0.0
    warm_start: bool = False


@dataclass
class FunctionProblemConfig:
    """A benchmark function (``problem=sphere``, ``rastrigin``, ...; see :mod:`problems.functions`)."""

    name: str = "sphere"
    dim: int = 10
    shifted: bool = False
    rotated: bool = False
    instance_seed: int = 0


@dataclass
class MetaoptConfig:
    optimizer: Any = None
    problem: Any = None
    seed: int = 0
    scenario_seed: int = 0
    constraint_rule: str = "feasibility"
    resume: bool = False
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    output: OutputConfig = field(default_factory=OutputConfig)


def optimizer_schema(name: str) -> type:
    """A dataclass with a ``name`` field and every parameter of optimizer ``name`` except the shared
    ``constraint_rule`` (set once at the top level, for every optimizer alike)."""
    cls = optimizer_class(name)
    fields: list[tuple[str, Any, Any]] = [("name", str, field(default=name))]
    for f in dataclasses.fields(cls):
        if f.init and f.name != "constraint_rule":
            fields.append((f.name, f.type if not isinstance(f.type, str) else _resolve(f.type),
                           field(default=f.default)))
    return dataclasses.make_dataclass(f"{cls.__name__}Config", fields)


def _resolve(annotation: str) -> Any:
    return {"int": int, "float": float, "bool": bool, "str": str}.get(annotation, Any)


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="metaopt_schema", node=MetaoptConfig)
    cs.store(group="schema/problem", name="mission", node=MissionProblemConfig)
    cs.store(group="schema/problem", name="plan", node=PlanProblemConfig)
    cs.store(group="schema/problem", name="function", node=FunctionProblemConfig)
    shipped = {p.name[:-5] for p in (resources.files("conf") / "optimizer").iterdir()
               if p.name.endswith(".yaml")}
    for name in available():
        schema = optimizer_schema(name)
        cs.store(group="schema/optimizer", name=name, node=schema)
        if name not in shipped:  # a user's optimizer without a YAML file: its defaults are its config
            cs.store(group="optimizer", name=name, node=schema)
