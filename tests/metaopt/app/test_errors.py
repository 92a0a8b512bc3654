"""metaopt.app.errors: what Hydra refuses while composing (a group without +, an unknown key) as one line
with a hint, unknown names with the closest match, and one-line reasons of any exception."""

from __future__ import annotations

import pytest
from app_configs import compose as _compose

import metaopt
from metaopt.app import errors

# --- faults: what composition refuses -----------------------------------------------------------------------


@pytest.mark.parametrize("argv, needles", [
    (["optimizer=iwpa"], ["optimizer=iwpa", "write +optimizer=iwpa"]),
    (["optimizer=de", "seed=1"], ["write +optimizer=de"]),
    (["+optimizer=de", "problem=sphere", "problem.dimm=3"], ["problem.dimm", "allowed: dim, shifted"]),
    (["+optimizer=de", "problem.max_time=3"], ["problem.max_time", "allowed: control_period_s"]),
    (["+optimizer=de", "problem=nope"], ["problem/nope", "available:", "paper_t0", "METAOPT_PLUGINS"]),
    (["+optimizer=de", "problem=spher"], ["problem/spher", "(did you mean 'sphere'?)"]),
    (["+optimizer=de", "optimizer.mutaton=0.5"],
     ["optimizer.mutaton: not a parameter of optimizer 'de' (did you mean 'mutation'?)",
      "allowed: population_size, max_iterations"]),
    (["+optimizer=pso", "optimizer.inertya=0.5"], ["optimizer 'pso' (did you mean 'inertia'?)"]),
    (["+optimizer=de", "problem=sphere", "problem.dimm=3"], ["problem.dimm", "(did you mean 'dim'?)"]),
    (["+optimizer=de", "seed=abc"], ["seed", "abc"]),
    (["+optimizer=de", "problem.horizon_m=abc"], ["horizon_m", "abc"]),
])
def test_composition_errors_are_one_line_with_a_hint(argv, needles):
    from metaopt.app.errors import hydra_message as one_line

    with pytest.raises(Exception) as info:
        _compose(argv)
    line = one_line(info.value, argv)
    assert "\n" not in line
    for n in needles:
        assert n in line, line


def test_unknown_names_name_the_closest_and_the_plugin_variable():
    msg = errors.unknown_name("optimizer", "psoo", metaopt.available())
    assert "optimizer='psoo' is not registered (did you mean 'pso'?)" in msg
    assert "available: cmaes" in msg and "METAOPT_PLUGINS" in msg
    assert "did you mean" not in errors.unknown_name("problem", "zzzz", metaopt.available_problems())


def test_a_master_config_without_the_swept_problems_says_how_to_set_their_keys():
    # An experiment may sweep problems in its sweeper's params: the master config has the default one.
    with pytest.raises(Exception) as info:
        _compose(["+optimizer=de", "problem.dim=3"])
    line = errors.hydra_message(info.value, ["+optimizer=de", "problem.dim=3"], multirun=True)
    assert "problem.dim: not a parameter of problem 'paper'" in line and "++problem.dim=VALUE" in line
    chosen = errors.hydra_message(info.value, ["problem=paper", "problem.dim=3"], multirun=True)
    assert "++problem" not in chosen  # the command line chose the problem: the key is wrong for it


# --- one-line reasons ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("exc, needle", [
    (IsADirectoryError(21, "Is a directory", "/x/result.json"), "IsADirectoryError"),
    (RuntimeError(""), "RuntimeError"),
    (RuntimeError("two\nlines"), "RuntimeError: two"),
])
def test_one_line_reasons(exc, needle):
    line = errors.one_line(exc, typed=True)
    assert "\n" not in line and line.startswith(needle)


def test_one_line_reason_names_the_cause_of_a_wrapped_error():
    try:
        try:
            raise IsADirectoryError(21, "Is a directory", "/s/1/metaopt.log")
        except OSError as e:
            raise ValueError("Unable to configure handler 'file'") from e
    except ValueError as e:
        assert "IsADirectoryError" in errors.one_line(e, typed=True) and "metaopt.log" in errors.one_line(e, typed=True)
