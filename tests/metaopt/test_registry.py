"""metaopt.registry's faults: registering what is not a parameter dataclass, a taken name, and the catalog
(``make_problem``) refusing unknown problems, unknown parameters and bad values with one line."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from fault_injection import one_line
from metaopt.problems.functions import FUNCTIONS

import metaopt
from metaopt import make_problem, registry

# --- registering --------------------------------------------------------------------------------------------


def test_register_problem_refuses_what_is_not_a_parameter_dataclass():
    with pytest.raises(TypeError, match="must be a dataclass"):
        metaopt.register_problem("not_a_dataclass")(type("X", (), {}))

    @dataclass
    class HasName:
        name: str = "x"

    with pytest.raises(TypeError, match="may not be called 'name'"):
        metaopt.register_problem("has_name")(HasName)
    with pytest.raises(ValueError, match="must be an identifier"):
        metaopt.register_problem("bad name")


def test_a_taken_name_is_refused_but_the_same_class_again_is_not():
    @dataclass
    class Other:
        dim: int = 1

    with pytest.raises(ValueError, match="'sphere' is already registered"):
        metaopt.register_problem("sphere")(Other)
    cls = metaopt.problem_class("sphere")
    assert metaopt.register_problem("sphere")(cls) is cls
    with pytest.raises(ValueError, match="'de' is already registered"):
        @metaopt.register("de")
        @dataclass(kw_only=True)
        class NotDE(metaopt.Optimizer):
            pass


# --- the catalog --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, params, needle", [
    ("nope", {}, "problem='nope': allowed:"),
    (3, {}, "problem=3"),
    ("paper", {"n_point": 9}, "n_point: not a parameter of problem 'paper'; allowed: control_period_s"),
    ("sphere", {"dim": 0}, "dim=0"),
])
def test_make_problem_refuses(name, params, needle):
    with pytest.raises(ValueError) as info:
        metaopt.make_problem(name, **params)
    assert needle in str(info.value)


@pytest.mark.parametrize("name, params, needle", [
    ("sphere", {"dimm": 3}, "dimm: not a parameter of problem 'sphere'; allowed: dim, shifted, rotated"),
    ("paper_t0", {"n_point": 9}, "n_point: not a parameter of problem 'paper_t0'; allowed: n_points"),
    ("paper_t0", {"threats": []}, "threats: not a parameter"),
    ("nope", {}, "problem='nope': allowed:"),
    (["sphere"], {}, "problem=['sphere']"),
])
def test_catalog_refuses_unknown_problems_and_parameters(name, params, needle):
    with pytest.raises(ValueError) as info:
        make_problem(name, **params)
    one_line(info, needle)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_catalog_functions_refuse_dim_zero(name):
    with pytest.raises(ValueError) as info:
        make_problem(name, dim=0)
    one_line(info, "dim=0")


def test_catalog_parameters_match_what_the_problems_take():
    assert registry.problem_parameters("sphere") == ("dim", "shifted", "rotated", "instance_seed")
    p = make_problem("paper_t0", **{"n_points": 5})
    assert p.dim == 5 and "kernel" in registry.problem_parameters("paper_t0")
