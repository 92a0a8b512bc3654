"""Structured configs: the schema Hydra validates every config and override against.

The optimizer and problem schemas are derived from their own parameter dataclasses (see
:mod:`metaopt.registry`), so a newly registered optimizer or problem gets a validated ``+optimizer=NAME``
or ``problem=NAME`` group entry (from its YAML file if it has one, or from its defaults alone) without
writing a schema by hand.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from metaopt.registry import available, available_problems, optimizer_class, problem_class, problem_defaults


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
    """Figures of a run: ``plots`` (the task's figures: convergence.png, a mission's mission.png; null
    draws them in a single run and not in a sweep's jobs), ``plans_shown`` (map panels of mission.png),
    ``animation`` (mission.gif)."""

    plots: Optional[bool] = None  # noqa: UP045
    plans_shown: int = 3
    animation: bool = False


@dataclass
class TuneConfig:
    """``metric: NAME`` makes a job return that number (a float) instead of its result dict, so that a
    tuning sweeper (``hydra/sweeper=tune``) can use it; see :mod:`metaopt.app.tune` for the names.
    ``lower_bound`` is the reference of ``t0_gap`` when the run does not compute its own. ``seeds``: jobs
    per trial of ``hydra/sweeper=tune`` (seeds ``seed, seed + 1, ...``), whose ``aggregate`` (``mean`` or
    ``median``) of the metric is the trial's value (:mod:`metaopt.app.tuner`)."""

    metric: Optional[str] = None  # noqa: UP045
    lower_bound: Optional[float] = None  # noqa: UP045
    seeds: int = 1
    aggregate: str = "mean"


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
    tune: TuneConfig = field(default_factory=TuneConfig)


def _schema(cls: type, name: str, skip: tuple[str, ...] = (), resolve: bool = True,
            schema_name: str | None = None, defaults: dict[str, Any] | None = None) -> type:
    """A dataclass with a ``name`` field (default ``name``) and every init field of ``cls`` but ``skip``,
    typed as OmegaConf can check (``X | None`` becomes ``Optional[X]``, a tuple of scalars a typed tuple,
    unknown types ``Any``), its defaults those of ``cls`` or ``defaults`` (a preset's values).
    ``resolve=False`` types only the plain ``int``, ``float``, ``bool`` and ``str`` fields and leaves the
    others to the class's own checks."""
    hints = _hints(cls) if resolve else {}
    fields: list[tuple[str, Any, Any]] = [("name", str, field(default=name))]
    for f in dataclasses.fields(cls):
        if not f.init or f.name in skip:
            continue
        if defaults is not None and f.name in defaults:
            default = field(default=defaults[f.name])
        elif f.default is not dataclasses.MISSING:
            default = field(default=f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = field(default_factory=f.default_factory)
        else:
            default = field(default=MISSING)  # a mandatory value: Hydra names it when absent
        fields.append((f.name, _omegaconf_type(hints.get(f.name, f.type)), default))
    schema = dataclasses.make_dataclass(schema_name or f"{cls.__name__}Config", fields)
    schema.__module__ = __name__
    return schema


def optimizer_schema(name: str) -> type:
    """A dataclass with a ``name`` field and every parameter of optimizer ``name`` except the shared
    ``constraint_rule`` (set once at the top level, for every optimizer alike)."""
    # The optimizers check their optional parameters themselves, with messages naming the range.
    return _schema(optimizer_class(name), name, skip=("constraint_rule",), resolve=False)


def problem_schema(name: str) -> type:
    """A dataclass with a ``name`` field and every parameter of the registered problem ``name``."""
    return _schema(problem_class(name), name, schema_name=f"problem_{name}", defaults=problem_defaults(name))


def _hints(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a user's annotation that cannot be resolved: fall back to the plain names
        return {}


_SIMPLE = {"int": int, "float": float, "bool": bool, "str": str}


def _omegaconf_type(annotation: Any) -> Any:
    if isinstance(annotation, str):
        return _SIMPLE.get(annotation, Any)
    if annotation in (int, float, bool, str):
        return annotation
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is tuple and args and all(a in (int, float, bool, str, Ellipsis)
                                                                for a in args):
        return typing.Tuple[args]  # noqa: UP006  (OmegaConf checks each element's type)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1 and rest[0] in (int, float, bool, str):
            return Optional[rest[0]]  # noqa: UP045
    return Any


def _shipped(group: str) -> set[str]:
    folder = resources.files("metaopt.conf") / group
    if not folder.is_dir():
        return set()
    return {p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml")}


# Schema names the problem presets of earlier versions referred to (kept for presets written for them).
_PROBLEM_ALIASES = {"mission": "paper", "plan": "paper_t0", "function": "sphere"}


def ray_address() -> str:
    """The Ray cluster a sweep on ``hydra/launcher=ray_cluster`` joins (``${metaopt_ray_address:}``):
    ``RAY_ADDRESS`` if set, else the cluster that ``ray start`` left running on this machine if it answers,
    else ``local`` (Ray starts one for the sweep). Ray itself would try the address a stopped cluster left
    in its temporary folder, and wait for it for minutes."""
    import os
    import socket
    import tempfile

    if os.environ.get("RAY_ADDRESS"):
        return os.environ["RAY_ADDRESS"]
    try:
        text = (Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster").read_text().strip()
        host, port = text.rsplit(":", 1)
        with socket.create_connection((host, int(port)), timeout=1.0):
            return text
    except (OSError, ValueError):
        return "local"


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore and the app's resolvers (idempotent)."""
    from omegaconf import OmegaConf

    from metaopt.app import tuner

    if not OmegaConf.has_resolver("metaopt_ray_address"):
        OmegaConf.register_new_resolver("metaopt_ray_address", ray_address)
    cs = ConfigStore.instance()
    cs.store(name="metaopt_schema", node=MetaoptConfig)
    tuner.register()
    shipped = _shipped("optimizer")
    for name in available():
        schema = optimizer_schema(name)
        cs.store(group="schema/optimizer", name=name, node=schema)
        if name not in shipped:  # no YAML file: its defaults are its config
            cs.store(group="optimizer", name=name, node=schema)
    shipped = _shipped("problem")
    for name in available_problems():
        schema = problem_schema(name)
        cs.store(group="schema/problem", name=name, node=schema)
        if name not in shipped:  # no YAML file: its defaults are its config
            cs.store(group="problem", name=name, node=schema)
    for alias, name in _PROBLEM_ALIASES.items():
        cs.store(group="schema/problem", name=alias, node=problem_schema(name))
