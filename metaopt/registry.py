"""The registries: a new optimizer, or a new problem, is one decorated dataclass.

>>> @register("my_opt")
... @dataclass(kw_only=True)
... class MyOpt(Optimizer):
...     pack_size: int = 50
...     def _search(self, ev, rng): ...

Problems: :func:`register_problem` on a dataclass of the problem's parameters (see there).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from metaopt.core import ConfigError, Optimizer

_REGISTRY: dict[str, type[Optimizer]] = {}


def register(name: str):  # type: ignore[no-untyped-def]
    """Class decorator: make ``cls`` buildable as ``make(name, **params)`` and ``+optimizer=name``.

    Registering the same class again, or a class of the same module and name (a plugin module executed
    twice), is allowed; another class under a taken name is not.
    """

    def deco(cls: type[Optimizer]) -> type[Optimizer]:
        if not (isinstance(cls, type) and issubclass(cls, Optimizer) and dataclasses.is_dataclass(cls)):
            raise TypeError(f"{cls!r} must be a dataclass subclassing metaopt.Optimizer")
        _check_new(_REGISTRY, "optimizer", name, cls)
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def _load_builtins() -> None:
    import metaopt.optimizers  # noqa: F401  (registers the built-in optimizers)


def available() -> list[str]:
    """Names of the registered optimizers, sorted."""
    _load_builtins()
    return sorted(_REGISTRY)


def optimizer_class(name: str) -> type[Optimizer]:
    _load_builtins()
    if name not in _REGISTRY:
        raise ConfigError(f"optimizer {name!r} is not registered; available: {', '.join(available())}")
    return _REGISTRY[name]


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


# --- problems ------------------------------------------------------------------------------------------

_PROBLEMS: dict[str, type] = {}


def register_problem(name: str):  # type: ignore[no-untyped-def]
    """Class decorator on a dataclass of a problem's parameters: makes it buildable as
    ``make_problem(name, **params)`` and selectable as ``problem=name`` (its Hydra schema is generated
    from the fields, whose defaults are the config's).

    The instance is the problem itself (it has ``dim``, ``lower``, ``upper`` and ``evaluate``), or it has a
    ``build()`` method that returns the problem (a static problem or a mission). Invalid parameters
    should raise ``ValueError`` naming the parameter (the command line shows it as one line).

    Registering the same class again, or a class of the same module and name (a plugin module executed
    twice, as in a reused worker process), is allowed; another class under a taken name is not.

    >>> @register_problem("my_function")
    ... @dataclass
    ... class MyFunction:
    ...     dim: int = 10
    ...     def __post_init__(self):
    ...         self.lower, self.upper = np.full(self.dim, -5.0), np.full(self.dim, 5.0)
    ...     def evaluate(self, X):
    ...         return (X ** 2).sum(axis=1)
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"problem name {name!r}: must be an identifier (letters, digits, underscores)")

    def deco(cls: type) -> type:
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            raise TypeError(f"{cls!r} must be a dataclass of the problem's parameters")
        if "name" in {f.name for f in dataclasses.fields(cls)}:
            raise TypeError(f"{cls.__qualname__}: a problem parameter may not be called 'name' (the config "
                            "uses problem.name for the selection)")
        _check_new(_PROBLEMS, "problem", name, cls)
        _PROBLEMS[name] = cls
        return cls

    return deco


def _check_new(registry: dict[str, type], what: str, name: str, cls: type) -> None:
    old = registry.get(name)
    if old is None or old is cls:
        return
    if (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ValueError(f"{what} name {name!r} is already registered by {old!r}")


def _load_builtin_problems() -> None:
    import metaopt.bbob  # noqa: F401  (COCO's bbob functions; cocoex is imported only when one is built)
    import metaopt.catalog  # noqa: F401  (registers the benchmark functions and the UAV problems)


def available_problems() -> list[str]:
    """Names of the registered problems, sorted."""
    _load_builtin_problems()
    return sorted(_PROBLEMS)


def problem_class(name: str) -> type:
    """The parameter dataclass registered as ``name``; :class:`ConfigError` listing the names if none."""
    _load_builtin_problems()
    if not isinstance(name, str) or name not in _PROBLEMS:
        raise ConfigError(f"problem={name!r}: allowed: {', '.join(available_problems())}")
    return _PROBLEMS[name]


def problem_parameters(name: str) -> tuple[str, ...]:
    """The parameters ``make_problem(name, ...)`` accepts, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(problem_class(name)) if f.init)


def make_problem(name: str, **params: Any) -> Any:
    """Build the problem ``name`` with the given parameters (the others keep their defaults).

    An unknown name or parameter is a :class:`ConfigError` listing what is allowed; the problem's own
    checks raise ``ValueError``.
    """
    cls = problem_class(name)
    allowed = problem_parameters(name)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ConfigError(f"{unknown[0]}: not a parameter of problem {name!r}; allowed: {', '.join(allowed)}")
    instance = cls(**params)
    build = getattr(instance, "build", None)
    return build() if callable(build) else instance
