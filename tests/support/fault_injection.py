"""Fault injection for the optimizer core's tests (issue 13): a problem whose outputs are corrupted on
purpose, the documented ranking written out again independently of metaopt.Ranking, the bad numbers,
shapes and boxes injected, and the one-line check of an error message."""

from __future__ import annotations

import copy
import functools
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from metaopt.problems.uav import paper_t0
from toy_problems import split

import metaopt
from metaopt import ConfigError

NAMES = metaopt.available()  # collected once: optimizers added on other branches are covered too


PROPERTY = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])


BAD_NUMBERS = [math.nan, math.inf, -math.inf]


# --- problems -----------------------------------------------------------------------------------------------


class SphereLike:
    """|x - c|^2 on [-2, 2]^dim, optionally with the constraint sum(x) <= 1 (violation returned)."""

    def __init__(self, dim: int = 3, constrained: bool = True) -> None:
        self.dim = dim
        self.lower = np.full(dim, -2.0)
        self.upper = np.full(dim, 2.0)
        self.constrained = constrained

    def evaluate(self, X):
        X = np.asarray(X, dtype=float)
        f = ((X - 0.7) ** 2).sum(axis=1)
        if not self.constrained:
            return f
        return SimpleNamespace(objective=f, violation=np.maximum(0.0, X.sum(axis=1) - 1.0))


def faulty(base, corrupt=None, **overrides):
    """A copy of ``base`` whose class is a subclass of ``base``'s (so ``check_problem`` accepts it):
    ``evaluate`` returns ``corrupt(call, f, v)`` of the base's outputs (call counted from 0), and every
    batch with what was returned is logged in ``.log``; ``overrides`` replace ``dim``, ``lower`` or
    ``upper`` (as properties, which win over the instance's own attributes)."""
    cls = type(base)

    def evaluate(self, X):
        f, v = split(cls.evaluate(self, X), len(X))
        out = SimpleNamespace(objective=f, violation=v) if corrupt is None else corrupt(len(self.log), f, v)
        self.log.append((np.array(X, dtype=float), copy.deepcopy(out)))
        return out

    attrs = {"evaluate": evaluate, **{k: property(lambda self, v=v: v) for k, v in overrides.items()}}
    sub = type(f"Faulty{cls.__name__}", (cls,), attrs)
    p = copy.copy(base)
    p.__class__ = sub
    p.log = []
    return p


@functools.lru_cache(maxsize=1)
def _uav_plan():
    return paper_t0()


def base_problem(name: str):
    """A problem optimizer ``name`` accepts: the box problem above, or else the UAV plan at t = 0 (for
    optimizers that solve only those, as ``convex``)."""
    opt = metaopt.make(name)
    for candidate in (SphereLike(), _uav_plan()):
        try:
            opt.check_problem(candidate)
            return candidate
        except ConfigError:
            continue
    pytest.skip(f"{name} accepts neither a box problem nor a UAV plan")


# --- the documented ranking and messages --------------------------------------------------------------------


def reference_key(f: float, v: float, rule: str) -> tuple:
    """The documented ranking, written out again independently of metaopt.Ranking: smaller is better;
    a non-finite objective comes after every finite one, whatever the violations."""
    if rule == "feasibility":
        return (0, v, f) if math.isfinite(f) else (1, v, 0.0)
    if not math.isfinite(f):
        return (2, 0.0)
    return (0, f) if v == 0.0 else (1, 0.0)


def reference_best(log, rule: str):
    """``(x, f, v)`` of the best row ever evaluated (the first among equals), from a ``faulty`` log."""
    best, best_key = None, None
    for X, out in log:
        f, v = split(out, len(X))
        for i in range(len(X)):
            key = reference_key(float(f[i]), float(v[i]), rule)
            if best is None or key < best_key:
                best, best_key = (X[i], float(f[i]), float(v[i])), key
    return best


def same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def one_line(exc_info, *needles: str) -> str:
    msg = str(exc_info.value)
    assert "\n" not in msg, msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    return msg


# --- what is injected ---------------------------------------------------------------------------------------


SHAPES = {
    "column": lambda a: a[:, None],
    "short": lambda a: a[:-1],
    "long": lambda a: np.append(a, 1.0),
    "scalar": lambda a: a[0],
    "pair": lambda a: np.vstack([a, a]),
    "empty": lambda a: a[:0],
}


BAD_BOXES = {
    "dim_0": dict(dim=0),
    "dim_negative": dict(dim=-2),
    "dim_fraction": dict(dim=2.5),
    "dim_nan": dict(dim=math.nan),
    "dim_inf": dict(dim=math.inf),
    "dim_string": dict(dim="3"),
    "dim_none": dict(dim=None),
    "dim_bool": dict(dim=True),
    "lower_above_upper": dict(lower=np.array([0.0, 1.0, 0.0]), upper=np.array([1.0, 0.0, 1.0])),
    "lower_nan": dict(lower=np.array([0.0, np.nan, 0.0])),
    "upper_inf": dict(upper=np.inf),
    "lower_minus_inf": dict(lower=-np.inf),
    "lower_wrong_length": dict(lower=np.zeros(2)),
    "upper_2d": dict(upper=np.ones((3, 3))),
    "lower_strings": dict(lower=["a", "b", "c"]),
    "upper_none": dict(upper=None),
}


NEEDLES = {"dim": ".dim=", "lower": "lower", "upper": "upper"}
