"""The optimizer registry: a new optimizer is one decorated dataclass.

>>> @register("my_opt")
... @dataclass(kw_only=True)
... class MyOpt(Optimizer):
...     pack_size: int = 50
...     def _search(self, ev, rng): ...
"""

from __future__ import annotations

import dataclasses
from typing import Any

from metaopt.core import ConfigError, Optimizer

_REGISTRY: dict[str, type[Optimizer]] = {}


def register(name: str):  # type: ignore[no-untyped-def]
    """Class decorator: make ``cls`` buildable as ``make(name, **params)`` and ``+optimizer=name``."""

    def deco(cls: type[Optimizer]) -> type[Optimizer]:
        if not (isinstance(cls, type) and issubclass(cls, Optimizer) and dataclasses.is_dataclass(cls)):
            raise TypeError(f"{cls!r} must be a dataclass subclassing metaopt.Optimizer")
        if name in _REGISTRY and _REGISTRY[name] is not cls:
            raise ValueError(f"optimizer name {name!r} is already registered by {_REGISTRY[name]!r}")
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
