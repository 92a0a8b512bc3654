"""The registries: a new optimizer, problem or task is one decorated class.

>>> @register("my_opt")
... @dataclass(kw_only=True)
... class MyOpt(Optimizer):
...     pack_size: int = 50
...     def _search(self, ev, rng): ...

Problems: :func:`register_problem` on a dataclass of the problem's parameters, :func:`register_preset`
for a registered problem with other defaults; tasks (what a job runs, see :mod:`metaopt.task`):
:func:`register_task`.

The built-in optimizers, problems and tasks are plug-ins too: the modules of :data:`BUILTIN_PLUGINS` are
imported by name the first time a registry is asked, exactly as the modules of ``METAOPT_PLUGINS`` are
(:mod:`metaopt.app.plugins`), so that no module of the toolkit imports the applications it ships with.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Mapping
from typing import Any

from metaopt.core import ConfigError, Optimizer
from metaopt.task import StaticTask, Task

#: Modules that register the built-in optimizers, problems and tasks, imported on first use.
BUILTIN_PLUGINS = ("metaopt.optimizers", "metaopt.functions", "metaopt.bbob", "metaopt.uav")

_OPTIMIZERS: dict[str, type[Optimizer]] = {}
_PROBLEMS: dict[str, type] = {}
_PRESETS: dict[str, tuple[str, dict[str, Any], str]] = {}  # name -> (problem, values, description)
_TASKS: dict[str, type[Task]] = {}
_loaded = False


def load_builtins() -> None:
    """Import the built-in plug-ins (once per process)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for module in BUILTIN_PLUGINS:
        importlib.import_module(module)


def _check_new(registry: Mapping[str, Any], what: str, name: str, cls: type) -> None:
    """Registering the same class again, or a class of the same module and name (a plugin module executed
    twice, as in a reused worker process), is allowed; another class under a taken name is not."""
    old = registry.get(name)
    if old is None or old is cls:
        return
    if (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ConfigError(f"{what} name {name!r} is already registered by {old.__module__}."
                          f"{old.__qualname__}; choose another name for {cls.__module__}.{cls.__qualname__}")


def _check_name(what: str, name: Any) -> None:
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(f"{what} name {name!r}: must be an identifier (letters, digits, underscores)")


# --- optimizers ---------------------------------------------------------------------------------------


def register(name: str):  # type: ignore[no-untyped-def]
    """Class decorator: make ``cls`` buildable as ``make(name, **params)`` and ``+optimizer=name``."""
    _check_name("optimizer", name)

    def deco(cls: type[Optimizer]) -> type[Optimizer]:
        if not (isinstance(cls, type) and issubclass(cls, Optimizer) and dataclasses.is_dataclass(cls)):
            raise TypeError(f"{cls!r} must be a dataclass subclassing metaopt.Optimizer")
        _check_new(_OPTIMIZERS, "optimizer", name, cls)
        cls.name = name
        _OPTIMIZERS[name] = cls
        return cls

    return deco


def available() -> list[str]:
    """Names of the registered optimizers, sorted."""
    load_builtins()
    return sorted(_OPTIMIZERS)


def optimizer_class(name: str) -> type[Optimizer]:
    load_builtins()
    if name not in _OPTIMIZERS:
        raise ConfigError(f"optimizer {name!r} is not registered; available: {', '.join(available())}")
    return _OPTIMIZERS[name]


def make(name: str, **params: Any) -> Optimizer:
    """Build the optimizer ``name`` with the given parameters (the others keep their defaults)."""
    cls = optimizer_class(name)
    allowed = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ConfigError(
            f"unknown parameter {unknown[0]!r} for optimizer {name!r}; allowed: {', '.join(allowed)}"
        )
    return cls(**params)


# --- problems -----------------------------------------------------------------------------------------


def register_problem(name: str):  # type: ignore[no-untyped-def]
    """Class decorator on a dataclass of a problem's parameters: makes it buildable as
    ``make_problem(name, **params)`` and selectable as ``problem=name`` (its Hydra schema is generated
    from the fields, whose defaults are the config's).

    The instance is the problem itself (it has ``dim``, ``lower``, ``upper`` and ``evaluate``), or it has a
    ``build()`` method that returns the problem, or a :class:`~metaopt.task.Task` (a mission, say).
    Invalid parameters should raise ``ValueError`` naming the parameter (the command line shows it as one
    line).

    >>> @register_problem("my_function")
    ... @dataclass
    ... class MyFunction:
    ...     dim: int = 10
    ...     def __post_init__(self):
    ...         self.lower, self.upper = np.full(self.dim, -5.0), np.full(self.dim, 5.0)
    ...     def evaluate(self, X):
    ...         return (X ** 2).sum(axis=1)
    """
    _check_name("problem", name)

    def deco(cls: type) -> type:
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            raise TypeError(f"{cls!r} must be a dataclass of the problem's parameters")
        if "name" in {f.name for f in dataclasses.fields(cls)}:
            raise TypeError(f"{cls.__qualname__}: a problem parameter may not be called 'name' (the config "
                            "uses problem.name for the selection)")
        if name in _PRESETS:
            raise ConfigError(f"problem name {name!r} is already registered as a preset of "
                              f"{_PRESETS[name][0]!r}")
        _check_new(_PROBLEMS, "problem", name, cls)
        _PROBLEMS[name] = cls
        return cls

    return deco


def register_preset(name: str, of: str, values: Mapping[str, Any], description: str = "") -> None:
    """Make ``problem=name`` the registered problem ``of`` with other default ``values`` (a subset of its
    parameters): a preset is a set of values, not a class of its own. Registering the same preset again
    is allowed."""
    _check_name("problem", name)
    cls = _PROBLEMS.get(of)
    if cls is None:
        raise ConfigError(f"preset {name!r}: problem {of!r} is not registered")
    allowed = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(values) - allowed)
    if unknown:
        raise ConfigError(f"preset {name!r}: {unknown[0]!r} is not a parameter of problem {of!r}")
    entry = (of, dict(values), description)
    if name in _PROBLEMS or (name in _PRESETS and _PRESETS[name][:2] != entry[:2]):
        raise ConfigError(f"problem name {name!r} is already registered")
    _PRESETS[name] = entry


def available_problems() -> list[str]:
    """Names of the registered problems and presets, sorted."""
    load_builtins()
    return sorted({*_PROBLEMS, *_PRESETS})


def problem_class(name: str) -> type:
    """The parameter dataclass of problem (or preset) ``name``; :class:`ConfigError` listing the names."""
    load_builtins()
    if isinstance(name, str) and name in _PRESETS:
        return _PROBLEMS[_PRESETS[name][0]]
    if not isinstance(name, str) or name not in _PROBLEMS:
        raise ConfigError(f"problem={name!r}: allowed: {', '.join(available_problems())}")
    return _PROBLEMS[name]


def problem_defaults(name: str) -> dict[str, Any]:
    """Every parameter of problem (or preset) ``name`` with its default value, in declaration order; a
    parameter without a default is left out."""
    cls = problem_class(name)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    if name in _PRESETS:
        out.update(_PRESETS[name][1])
    return out


def problem_description(name: str) -> str:
    """The first line of the problem's docstring, or the preset's description."""
    cls = problem_class(name)
    if name in _PRESETS and _PRESETS[name][2]:
        return _PRESETS[name][2]
    return ((cls.__doc__ or "").strip().splitlines() or [""])[0]


def problem_parameters(name: str) -> tuple[str, ...]:
    """The parameters ``make_problem(name, ...)`` accepts, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(problem_class(name)) if f.init)


def make_problem(name: str, **params: Any) -> Any:
    """Build the problem ``name`` with the given parameters (the others keep their defaults, a preset's
    values where ``name`` is a preset): a static problem or a :class:`~metaopt.task.Task`.

    An unknown name or parameter is a :class:`ConfigError` listing what is allowed; the problem's own
    checks raise ``ValueError``.
    """
    cls = problem_class(name)
    allowed = problem_parameters(name)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ConfigError(f"{unknown[0]}: not a parameter of problem {name!r}; allowed: {', '.join(allowed)}")
    values = {**(_PRESETS[name][1] if name in _PRESETS else {}), **params}
    instance = cls(**values)
    build = getattr(instance, "build", None)
    return build() if callable(build) else instance


# --- tasks --------------------------------------------------------------------------------------------


def register_task(name: str):  # type: ignore[no-untyped-def]
    """Class decorator on a :class:`~metaopt.task.Task` subclass: result.json files with ``"task": name``
    are read, derived and reported through it."""
    _check_name("task", name)

    def deco(cls: type[Task]) -> type[Task]:
        if not (isinstance(cls, type) and issubclass(cls, Task)):
            raise TypeError(f"{cls!r} must subclass metaopt.task.Task")
        _check_new(_TASKS, "task", name, cls)
        cls.name = name
        _TASKS[name] = cls
        return cls

    return deco


register_task("static")(StaticTask)


def task_classes() -> dict[str, type[Task]]:
    """The registered tasks by name."""
    load_builtins()
    return dict(_TASKS)


def task_class(name: str) -> type[Task]:
    load_builtins()
    if name not in _TASKS:
        raise ConfigError(f"task {name!r} is not registered; available: {', '.join(sorted(_TASKS))}")
    return _TASKS[name]


def task_for(result: Mapping[str, Any]) -> type[Task]:
    """The task a result.json belongs to: the one it names, else the first that recognises it (runs
    written before results named their task), else the static task."""
    load_builtins()
    named = result.get("task")
    if isinstance(named, str) and named in _TASKS:
        return _TASKS[named]
    for cls in _TASKS.values():
        if cls is not StaticTask and cls.matches(result):
            return cls
    return StaticTask
