"""The benchmark functions: textbook values, known optima (also shifted and rotated), instances from
their seed, the Schwefel continuation, and selection as ``problem=NAME`` through the catalog and Hydra; then bad arguments and batches (one line)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fault_injection import one_line
from metaopt.problems.functions import (
    FUNCTIONS,
    SCHWEFEL_C,
    SCHWEFEL_Z,
    BenchmarkFunction,
    random_rotation,
    schwefel,
)

import metaopt
from metaopt import make_problem

NAMES = list(FUNCTIONS)
FORMS = [(False, False), (True, False), (False, True), (True, True)]
FORM_IDS = ["plain", "shifted", "rotated", "shifted-rotated"]

BOXES = {"sphere": 100.0, "rastrigin": 5.12, "rosenbrock": 30.0, "ackley": 32.0, "griewank": 600.0,
         "schwefel": 500.0, "step": 100.0}


def test_the_seven_functions_and_their_boxes():
    assert set(NAMES) == set(BOXES)
    for name, half in BOXES.items():
        f = BenchmarkFunction(name, 4)
        assert np.all(f.lower == -half) and np.all(f.upper == half) and f.dim == 4
        assert isinstance(f, metaopt.Problem)


@pytest.mark.parametrize("dim", [2, 7])
def test_textbook_values(dim):
    one, zero = np.ones((1, dim)), np.zeros((1, dim))
    ev = lambda name, x: BenchmarkFunction(name, dim).evaluate(x)[0]  # noqa: E731
    assert ev("sphere", 2 * one) == 4 * dim
    assert ev("rastrigin", one) == pytest.approx(dim)  # 1 - 10 cos(2 pi) + 10
    assert ev("rastrigin", 0.5 * one) == pytest.approx(dim * (0.25 + 20))
    assert ev("rosenbrock", zero) == dim - 1
    assert ev("rosenbrock", one) == 0.0
    assert ev("ackley", zero) == pytest.approx(0.0, abs=1e-12)
    assert ev("ackley", one) == pytest.approx(-20 * math.exp(-0.2) - math.e + 20 + math.e)
    assert ev("griewank", zero) == 0.0
    assert ev("griewank", np.full((1, dim), math.pi)) == pytest.approx(
        dim * math.pi**2 / 4000 - np.prod(np.cos(math.pi / np.sqrt(np.arange(1, dim + 1)))) + 1)
    assert ev("schwefel", zero) == pytest.approx(SCHWEFEL_C * dim)
    assert ev("step", 0.49 * one) == 0.0 and ev("step", 0.5 * one) == dim and ev("step", -1.6 * one) == 4 * dim


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shifted,rotated", FORMS, ids=FORM_IDS)
def test_known_optimum(name, shifted, rotated):
    """f(optimum_x) = optimum_value = 0 (to rounding), optimum_x in the box, and no point of the box
    (random, or near the optimum) does better."""
    f = BenchmarkFunction(name, 6, shifted=shifted, rotated=rotated, instance_seed=4)
    assert f.optimum_value == pytest.approx(0.0, abs=1e-9)
    assert f(f.optimum_x) == f.optimum_value
    assert np.all(f.optimum_x >= f.lower) and np.all(f.optimum_x <= f.upper)
    rng = np.random.default_rng(0)
    X = f.lower + rng.random((4000, 6)) * (f.upper - f.lower)
    assert np.all(f.evaluate(X) >= f.optimum_value)
    span = f.upper - f.lower
    near = np.clip(f.optimum_x + rng.normal(0, 1e-3, (2000, 6)) * span, f.lower, f.upper)
    assert np.all(f.evaluate(near) >= f.optimum_value)


@pytest.mark.parametrize("name", NAMES)
def test_plain_form_optimum_is_the_textbook_one(name):
    f = BenchmarkFunction(name, 3)
    expected = {"rosenbrock": 1.0, "schwefel": SCHWEFEL_Z}.get(name, 0.0)
    np.testing.assert_array_equal(f.optimum_x, np.full(3, expected))
    assert f.rotation is None and not f.shifted


@pytest.mark.parametrize("name", NAMES)
def test_shift_is_random_inside_the_central_part_of_the_box(name):
    shifts = np.array([BenchmarkFunction(name, 5, shifted=True, instance_seed=s).optimum_x
                       for s in range(40)])
    f = BenchmarkFunction(name, 5)
    lo, hi = f.lower + 0.1 * (f.upper - f.lower), f.upper - 0.1 * (f.upper - f.lower)
    assert np.all(shifts >= lo) and np.all(shifts <= hi)
    assert len(np.unique(shifts.round(9), axis=0)) == 40
    # not on a diagonal: the coordinates of one shift differ
    assert np.all(np.ptp(shifts, axis=1) > 0)


def test_instances_depend_on_the_seed_only():
    a = BenchmarkFunction("rastrigin", 5, shifted=True, rotated=True, instance_seed=3)
    b = BenchmarkFunction("rastrigin", 5, shifted=True, rotated=True, instance_seed=3)
    c = BenchmarkFunction("rastrigin", 5, shifted=True, rotated=True, instance_seed=4)
    assert np.array_equal(a.optimum_x, b.optimum_x) and np.array_equal(a.rotation, b.rotation)
    assert not np.array_equal(a.optimum_x, c.optimum_x) and not np.array_equal(a.rotation, c.rotation)
    # rotating does not move the shift, shifting does not change the rotation
    s = BenchmarkFunction("rastrigin", 5, shifted=True, instance_seed=3)
    r = BenchmarkFunction("rastrigin", 5, rotated=True, instance_seed=3)
    assert np.array_equal(s.optimum_x, a.optimum_x) and np.array_equal(r.rotation, a.rotation)


@pytest.mark.parametrize("dim", [1, 2, 3, 10, 30])
def test_rotation_is_a_proper_rotation(dim):
    R = random_rotation(dim, np.random.default_rng(dim))
    np.testing.assert_allclose(R @ R.T, np.eye(dim), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_rotations_are_uniform():
    """Haar measure: the first column of R is uniform on the sphere, so its mean is 0 and each squared
    component has mean 1/D (a QR without the sign fix fails this)."""
    cols = np.array([random_rotation(3, np.random.default_rng(s))[:, 0] for s in range(4000)])
    np.testing.assert_allclose(cols.mean(axis=0), 0.0, atol=0.05)
    np.testing.assert_allclose((cols**2).mean(axis=0), 1 / 3, atol=0.03)


def test_transform_definition():
    """F(x) = f(R (x - o) + z*): an offset d from the optimum is seen as R d from z*."""
    f = BenchmarkFunction("rosenbrock", 4, shifted=True, rotated=True, instance_seed=1)
    plain = BenchmarkFunction("rosenbrock", 4)
    d = np.array([0.3, -0.2, 0.1, 0.05])
    assert f(f.optimum_x + d) == pytest.approx(plain(np.ones(4) + f.rotation @ d))
    assert not np.allclose(f.rotation, np.eye(4))


def test_rotation_makes_rastrigin_non_separable():
    """Plain rastrigin: coordinate 0 alone can be optimised; rotated, the best x_0 depends on x_1."""
    f = BenchmarkFunction("rastrigin", 2, rotated=True, instance_seed=0)
    grid = np.linspace(-5.12, 5.12, 2049)
    best = [grid[np.argmin(f.evaluate(np.column_stack([grid, np.full_like(grid, y)])))] for y in (-2.0, 2.0)]
    assert abs(best[0] - best[1]) > 0.01
    g = BenchmarkFunction("rastrigin", 2)
    best = [grid[np.argmin(g.evaluate(np.column_stack([grid, np.full_like(grid, y)])))] for y in (-2.0, 2.0)]
    assert best[0] == best[1]


def test_schwefel_continuation_is_continuous_and_keeps_the_minimum():
    z = np.array([[500.0 - 1e-9], [500.0 + 1e-9], [-500.0 + 1e-9], [-500.0 - 1e-9]])
    g = schwefel(z)
    assert g[0] == pytest.approx(g[1], abs=1e-5) and g[2] == pytest.approx(g[3], abs=1e-5)
    far = np.random.default_rng(0).uniform(-5000, 5000, (20000, 3))
    assert np.all(schwefel(far) > 0.0)
    assert schwefel(np.full((1, 3), SCHWEFEL_Z))[0] == pytest.approx(0.0, abs=1e-9)


def test_vectorised_and_pointwise_agree():
    f = BenchmarkFunction("griewank", 5, shifted=True, rotated=True, instance_seed=2)
    X = np.random.default_rng(1).uniform(-600, 600, (7, 5))
    np.testing.assert_allclose(f.evaluate(X), [f(x) for x in X], rtol=1e-13)


@pytest.mark.parametrize("kwargs,needle", [
    ({"name": "sphere", "dim": 0}, "dim=0"),
    ({"name": "sphere", "dim": 2.5}, "dim=2.5"),
    ({"name": "rosenbrock", "dim": 1}, "dim=1"),
    ({"name": "sphere", "instance_seed": -1}, "instance_seed=-1"),
    ({"name": "nope"}, "name='nope'"),
])
def test_bad_parameters(kwargs, needle):
    with pytest.raises(ValueError, match=needle.replace(".", r"\.").replace("(", r"\(")):
        BenchmarkFunction(**kwargs)


def test_wrong_shape_is_an_error():
    with pytest.raises(ValueError, match="shape"):
        BenchmarkFunction("sphere", 3).evaluate(np.zeros((2, 4)))


@pytest.mark.parametrize("name", NAMES)
def test_catalog_entries(name):
    p = make_problem(name, dim=3, shifted=True, rotated=True, instance_seed=5)
    assert isinstance(p, BenchmarkFunction) and p.name == name and p.dim == 3 and p.rotated
    assert "paper_t0" in metaopt.available_problems()


@pytest.mark.parametrize("name", NAMES)
def test_hydra_problem_configs(name):
    """``problem=NAME problem.dim=...`` composes against the function schema and builds the problem."""
    from hydra import compose, initialize_config_module

    from metaopt.app.job import build_job
    from metaopt.app.schema import register_configs

    register_configs()
    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "+optimizer=de", f"problem={name}", "problem.dim=4", "problem.shifted=true",
            "problem.instance_seed=2"])
        with pytest.raises(Exception, match="dim"):
            compose(config_name="config", overrides=["+optimizer=de", f"problem={name}", "problem.dim=x"])
    job = build_job(cfg)
    problem = job.task.probe()
    assert job.task.name == "static" and isinstance(problem, BenchmarkFunction)
    assert problem.dim == 4 and problem.shifted and not problem.rotated
    expected = BenchmarkFunction(name, 4, shifted=True, instance_seed=2)
    np.testing.assert_array_equal(problem.optimum_x, expected.optimum_x)


# --- faults: bad arguments and batches ----------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, needle", [
    ({"dim": math.nan}, "dim=nan"),
    ({"dim": math.inf}, "dim=inf"),
    ({"dim": "3"}, "dim='3'"),
    ({"dim": None}, "dim=None"),
    ({"dim": True}, "dim=True"),
    ({"dim": -1}, "dim=-1"),
    ({"dim": [3]}, "dim=[3]"),
    ({"instance_seed": math.nan}, "instance_seed=nan"),
    ({"instance_seed": 1.5}, "instance_seed=1.5"),
    ({"instance_seed": "0"}, "instance_seed='0'"),
    ({"instance_seed": True}, "instance_seed=True"),
    ({"shifted": "no"}, "shifted='no'"),
    ({"shifted": 1}, "shifted=1"),
    ({"shifted": None}, "shifted=None"),
    ({"rotated": "yes"}, "rotated='yes'"),
], ids=repr)
@pytest.mark.parametrize("name", ["sphere", "schwefel"])
def test_bad_benchmark_function_arguments(name, kwargs, needle):
    with pytest.raises(ValueError) as info:
        BenchmarkFunction(name, **{"dim": 3, **kwargs})
    one_line(info, needle)


@pytest.mark.parametrize("name", [3, None, ["sphere"], "Sphere", ""], ids=repr)
def test_bad_benchmark_function_name(name):
    with pytest.raises(ValueError) as info:
        BenchmarkFunction(name)
    one_line(info, f"name={name!r}", "sphere")


def test_benchmark_function_accepts_numpy_and_integral_values():
    f = BenchmarkFunction("rosenbrock", np.int64(4), shifted=np.bool_(True), instance_seed=2.0)
    assert f.dim == 4 and type(f.dim) is int and f.shifted is True and f.instance_seed == 2
    assert BenchmarkFunction("sphere", 3.0).dim == 3


@pytest.mark.parametrize("X", [np.zeros((2, 4)), np.zeros((2, 2)), np.zeros((2, 3, 1)), np.zeros(4)],
                         ids=["wide", "narrow", "3d", "flat_wrong_length"])
def test_benchmark_function_refuses_wrong_batches(X):
    with pytest.raises(ValueError) as info:
        BenchmarkFunction("ackley", 3).evaluate(X)
    one_line(info, "shape (N, 3)")


def test_benchmark_function_nan_point_gives_nan_in_its_row_only():
    f = BenchmarkFunction("griewank", 3, rotated=True)
    out = f.evaluate(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.0, 2.0, 3.0]]))
    assert math.isfinite(out[0]) and math.isnan(out[1]) and math.isfinite(out[2])
