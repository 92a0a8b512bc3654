"""COCO's bbob functions (metaopt.problems.bbob) and ``problem=bbob`` (metaopt.bbob): identity, box, the
optimum COCO defines, batched evaluation against cocoex's own, the observer, bad values, and cocoex
imported only when a bbob problem is built."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from repo_paths import ROOT

import metaopt
from metaopt import Budget

cocoex = pytest.importorskip("cocoex")
from metaopt.problems.bbob import DIMENSIONS, FUNCTION_NAMES, BbobFunction  # noqa: E402


def test_identity_box_and_name():
    p = metaopt.make_problem("bbob", function=8, instance=3, dim=5)
    assert isinstance(p, BbobFunction) and p.identity == {"function": 8, "instance": 3, "dim": 5}
    assert p.dim == 5 and p.name == "bbob_f008_i03_d05" and p.function_name == "Rosenbrock original"
    assert np.array_equal(p.lower, np.full(5, -5.0)) and np.array_equal(p.upper, np.full(5, 5.0))
    assert len(FUNCTION_NAMES) == 24


@pytest.mark.parametrize("function", [1, 2, 8, 15, 21, 24])
def test_values_are_cocoex_own(function):
    """evaluate(X) row by row equals a separate cocoex suite problem, and COCO's best parameter gives
    the optimum it declares."""
    p = BbobFunction(function, 2, 3)
    X = np.random.default_rng(function).uniform(-5, 5, (7, 3))
    suite = cocoex.Suite("bbob", "instances: 2", f"function_indices: {function} dimensions: 3")
    ref = suite.get_problem(0)
    assert np.array_equal(p.evaluate(X), np.array([ref(x) for x in X]))
    assert p(p.optimum_x) == pytest.approx(p.optimum_value, abs=1e-12)
    assert np.all(p.evaluate(X) > p.optimum_value)


def test_optimum_value_is_the_minimum_cmaes_finds_on_the_sphere():
    """f1 (the sphere) is solved to machine precision: the best value found matches optimum_value and
    never falls below it; instances have different optima."""
    p = BbobFunction(1, 4, 5)
    res = metaopt.make("cmaes").minimize(p, Budget(max_evaluations=6000), 0)
    assert 0 <= res.objective - p.optimum_value < 1e-10
    assert np.max(np.abs(res.x - p.optimum_x)) < 1e-5
    assert BbobFunction(1, 1, 5).optimum_value != p.optimum_value


def test_every_function_builds_at_every_dimension_quickly():
    for f in range(1, 25):
        for d in DIMENSIONS[:3]:
            p = BbobFunction(f, 1, d)
            assert np.isfinite(p.optimum_value) and p.evaluate(np.zeros((2, d))).shape == (2,)


def test_observer_sees_every_evaluation(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # COCO writes under ./exdata
    cocoex.log_level("warning")
    observer = cocoex.Observer("bbob", "result_folder: obs algorithm_name: probe")
    p = BbobFunction(3, 1, 2)
    p.observe(observer)
    res = metaopt.make("de").minimize(p, Budget(max_evaluations=333), 0)
    assert p.coco_evaluations == res.evaluations == 333
    p.free()
    dat = list((tmp_path / "exdata" / "obs").rglob("*.dat"))
    assert len(dat) == 1
    last = [line for line in dat[0].read_text().splitlines() if line and not line.startswith("%")][-1]
    assert int(last.split()[0]) == 333


@pytest.mark.parametrize("params,needle", [
    ({"function": 0}, "function=0"), ({"function": 25}, "function=25"), ({"function": 1.5}, "function=1.5"),
    ({"instance": 0}, "instance=0"), ({"dim": 4}, "dim=4"), ({"dim": True}, "dim=True"),
])
def test_bad_values_name_the_parameter(params, needle):
    with pytest.raises(ValueError) as e:
        metaopt.make_problem("bbob", **params)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_cocoex_is_imported_only_when_a_bbob_problem_is_built():
    code = ("import sys, metaopt; names = metaopt.available_problems(); "
            "metaopt.problem_class('bbob'); print('bbob' in names, 'cocoex' in sys.modules); "
            "metaopt.make_problem('bbob'); print('cocoex' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "False", "True"]


def test_without_cocoex_building_says_what_to_install():
    code = ("import sys; sys.modules['cocoex'] = None; import metaopt\n"
            "try:\n    metaopt.make_problem('bbob')\nexcept metaopt.ConfigError as e:\n    print(e)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "metaopt[coco]" in out.stdout and len(out.stdout.splitlines()) == 1
