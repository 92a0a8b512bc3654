"""Fixtures shared by every test folder: ready instances of the toy problems of tests/support/
toy_problems.py and a factory of recording proxies. A test that needs a class itself (a parametrize
list, a subclass, a class attribute) imports it from ``toy_problems``.

Tests that start subprocesses or build a wheel are marked ``slow`` (``pytest -m "not slow"`` skips
them; plain ``pytest`` runs everything).
"""

from __future__ import annotations

import pytest
from toy_problems import ConstrainedSphere, Downhill, RecordingProxy, Sphere, Trap


@pytest.fixture
def sphere() -> Sphere:
    """The shifted sphere in 3 dimensions on [-5, 5]^3 (optimum 0 inside the box)."""
    return Sphere(3)


@pytest.fixture
def constrained_sphere() -> ConstrainedSphere:
    """The 2-dimensional constrained sphere (its unconstrained optimum is infeasible)."""
    return ConstrainedSphere(2)


@pytest.fixture
def downhill() -> Downhill:
    return Downhill()


@pytest.fixture
def trap() -> Trap:
    return Trap()


@pytest.fixture
def record():
    """``record(problem, **kw)``: a :class:`RecordingProxy` around ``problem`` (``rule``, ``delay_s``,
    ``strict_box`` as the proxy takes them)."""
    return RecordingProxy
