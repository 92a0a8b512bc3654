"""A mission's bits depend on its seeds and the package versions, not on the CPU (docs/reproducibility.md).

What guards it: numba's target is pinned to the baseline before anything compiles, the compiled kernels
give stored bit patterns on fixed inputs (any FMA contraction or other target-dependent code changes
them), the deterministic functions of :mod:`metaopt.problems.uav.numerics` are accurate and give the
same bits on scalars and arrays, and short missions on emulated CPUs write the same files.

If a stored digest below changes after a numba, llvmlite or numpy upgrade, the results changed with it:
check that the pin still holds (the first test), then update the digest knowingly.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from metaopt.problems.uav import kernel_numba, numerics
from metaopt.problems.uav.kernel_numpy import EQUAL_STEP, HEADING, ROBUST, CostParams
from repo_paths import ROOT

X86 = platform.machine().lower() in ("x86_64", "amd64")

# sha256 (first 16 hex digits) of the kernels' outputs on the inputs of _kernel_digest, compiled for the
# baseline target (numba 0.68, llvmlite 0.50 / LLVM 22 on x86-64).
KERNEL_DIGESTS = {"equal_step": "3f394fd200cef2d7", "heading": "3125146525a0578a"}
FUNCTION_DIGEST = "1bd02d9ce20b98f3"


def _params(encoding: int) -> CostParams:
    """A robust plan with round numbers (nothing computed by a CPU-dependent function)."""
    return CostParams(
        encoding=encoding, threat_mode=ROBUST, seg_dx_m=1200.0, end_x_m=12000.0, step_m=1000.0,
        start_heading_rad=0.0,  # cos 0 and sin 0 are exact in every libm the heading kernel may call
        threats=np.array([[3000.0, 250.0, 800.0], [6000.0, -400.0, 600.0], [9000.0, 100.0, 700.0]]),
        threat_velocity=np.array([[-100.0, 50.0], [80.0, -60.0], [0.0, 120.0]]),
        deviation=np.repeat(np.minimum(np.arange(60.0) * 35.0, 700.0)[None, :], 3, axis=0),
        uav_speed_m_s=200.0, frame=np.array([-9000.0, -9000.0, 0.6, 0.8]), half_width_m=10000.0,
        start_offset_deg=0.0, check_start_heading=True, max_turn_deg=30.0, min_segment_m=100.0,
        weight_turn=0.2, weight_length=0.3, weight_threat=0.5, turn_scale=1.0, length_scale=1.0,
        distance_floor_m=1.0,
    )


def _kernel_digest(name: str) -> str:
    encoding, scale = {"equal_step": (EQUAL_STEP, 3000.0), "heading": (HEADING, 30.0)}[name]
    Y = np.random.default_rng(2024).uniform(-scale, scale, (256, 9))
    out = kernel_numba.evaluate(Y, kernel_numba.prepare(_params(encoding)))
    return hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in out)).hexdigest()[:16]


def _function_inputs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    return rng.uniform(-7.0, 7.0, 4096), rng.uniform(-720.0, 720.0, 4096), rng.normal(size=(2, 4096))


def _function_digest() -> str:
    rad, deg, (y, x) = _function_inputs()
    parts = [*numerics.cos_sin(rad), *numerics.cos_sin_deg(deg), numerics.atan2(y, x)]
    return hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in parts)).hexdigest()[:16]


def _ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.asarray(a, float).view(np.int64) - np.asarray(b, float).view(np.int64))


# -- the pin -----------------------------------------------------------------------------------------------
def test_numba_compiles_for_the_baseline_cpu_without_fma():
    nb = numerics.numeric_settings()["numba"]
    assert nb["pinned"], nb["not_pinned_because"]
    assert nb["target_cpu"] == numerics.BASELINE_CPU
    assert nb["target_features"] == []
    assert nb["fma_contraction"] is False
    if X86:
        assert nb["vector_bits"] == 128


def test_the_report_is_json_and_names_every_layer():
    s = json.loads(json.dumps(numerics.numeric_settings(probe=False)))
    assert set(s) == {"numba", "numpy", "blas", "libm"}
    assert "fma_contraction" not in s["numba"]  # the probe was not asked for
    assert s["numpy"]["version"] == np.__version__
    assert not set(s["numpy"]["dispatch_in_use"]) & set(s["numpy"]["dispatch_off"])
    assert isinstance(s["libm"]["fma_variants"], bool)


@pytest.mark.parametrize("name", sorted(KERNEL_DIGESTS))
def test_compiled_kernels_give_the_stored_bits(name):
    assert _kernel_digest(name) == KERNEL_DIGESTS[name]


def test_deterministic_functions_give_the_stored_bits():
    assert _function_digest() == FUNCTION_DIGEST


# -- the deterministic functions ---------------------------------------------------------------------------
@pytest.mark.parametrize("scale", [1.0, 10.0, 1e4])
def test_cos_sin_is_within_two_ulp_of_libm(scale):
    x = np.random.default_rng(1).uniform(-scale, scale, 5000)
    c, s = numerics.cos_sin(x)
    assert _ulps(c, [math.cos(v) for v in x]).max() <= 2
    assert _ulps(s, [math.sin(v) for v in x]).max() <= 2


def test_cos_sin_deg_reduces_exactly():
    d = np.random.default_rng(2).uniform(-1e5, 1e5, 5000)
    c, s = numerics.cos_sin_deg(d)
    # against libm on the exactly reduced angle, whose conversion to radians (|r| < 2 pi) rounds by up to
    # 4.4e-16: that error, plus one rounding of each result
    r = np.radians(np.fmod(d, 360.0))
    assert np.abs(c - [math.cos(v) for v in r]).max() <= 7e-16
    assert np.abs(s - [math.sin(v) for v in r]).max() <= 7e-16
    for angle, expected in ((0.0, (1.0, 0.0)), (90.0, (0.0, 1.0)), (180.0, (-1.0, 0.0)),
                            (-90.0, (0.0, -1.0)), (450.0, (0.0, 1.0)), (-720.0, (1.0, 0.0))):
        assert numerics.cos_sin_deg(angle) == expected
    assert math.copysign(1.0, numerics.cos_sin_deg(90.0)[0]) == 1.0  # +0, not -0


def test_atan2_is_within_one_ulp_of_libm_and_keeps_its_quadrants():
    rng = np.random.default_rng(3)
    y = rng.normal(size=5000) * 10.0 ** rng.integers(-6, 6, 5000)
    x = rng.normal(size=5000) * 10.0 ** rng.integers(-6, 6, 5000)
    assert _ulps(numerics.atan2(y, x), [math.atan2(a, b) for a, b in zip(y, x, strict=True)]).max() <= 1
    for yy, xx in ((0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (1.0, -1.0),
                   (-1.0, -1.0), (1e300, 1e-300), (3.0, -1e-300)):
        assert numerics.atan2(yy, xx) == math.atan2(yy, xx)
    assert numerics.atan2(0.0, 0.0) == 0.0


def test_scalars_and_arrays_give_the_same_bits():
    rad, deg, (y, x) = _function_inputs()
    c, s = numerics.cos_sin(rad)
    assert np.array_equal(np.array([numerics.cos_sin(float(v)) for v in rad]), np.stack([c, s], axis=1))
    c, s = numerics.cos_sin_deg(deg)
    assert np.array_equal(np.array([numerics.cos_sin_deg(float(v)) for v in deg]), np.stack([c, s], axis=1))
    a = numerics.atan2(y, x)
    assert np.array_equal([numerics.atan2(float(p), float(q)) for p, q in zip(y, x, strict=True)], a)
    assert isinstance(numerics.cos_sin(1.0)[0], float) and isinstance(numerics.atan2(1.0, 2.0), float)
    assert numerics.atan2(np.ones((2, 3)), 2.0).shape == (2, 3)


def test_dot2_is_the_plain_sum_of_products():
    a, b = np.array([0.1, 0.7]), np.array([-3.3, 1e-5])
    assert numerics.dot2(a, b) == 0.1 * -3.3 + 0.7 * 1e-5


def test_non_finite_angles_give_nan():
    assert all(math.isnan(v) for v in numerics.cos_sin(math.inf) + numerics.cos_sin_deg(math.nan))


# -- in fresh processes --------------------------------------------------------------------------------------
# A fresh interpreter's way to this module's _kernel_digest (run from the repository's root): the module by
# its path, its support imports from tests/support, as pytest's importlib mode finds them.
_DIGEST = ("import importlib.util as u, sys; sys.path.insert(0, 'tests/support'); "
           f"s = u.spec_from_file_location('repro', {str(Path(__file__).resolve())!r}); "
           "m = u.module_from_spec(s); s.loader.exec_module(m); d = m._kernel_digest; ")


def _python(code: str, env: dict[str, str], cwd: Path = ROOT) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CPU", "METAOPT_NUMBA"))}
    full.update(env)
    return subprocess.run([sys.executable, "-c", code], env=full, capture_output=True, text=True, cwd=cwd)


@pytest.mark.slow
def test_the_pin_overrides_numba_settings_in_the_environment(tmp_path):
    code = (_DIGEST + "import json; from metaopt.problems.uav import numerics as n; "
            "print(json.dumps([n.numeric_settings()['numba']['target_cpu'], d('equal_step'), d('heading')]))")
    r = _python(code, {"NUMBA_CPU_NAME": "skylake-avx512", "NUMBA_CACHE_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == [numerics.BASELINE_CPU, KERNEL_DIGESTS["equal_step"], KERNEL_DIGESTS["heading"]]


@pytest.mark.slow
def test_the_stored_bits_catch_a_lost_pin(tmp_path):
    """With the pin off, numba compiles for the host: on a CPU with FMA the kernels' bits change, which is
    what the stored digests are there to notice."""
    code = (_DIGEST + "import json; from metaopt.problems.uav import numerics as n; "
            "s = n.numeric_settings()['numba']; "
            "print(json.dumps([s['pinned'], s['fma_contraction'], d('equal_step'), d('heading')]))")
    r = _python(code, {"METAOPT_NUMBA_CPU": "host", "NUMBA_CACHE_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    pinned, fma, *digests = json.loads(r.stdout)
    assert pinned is False
    if not fma:
        pytest.skip("this CPU has no FMA: host code computes the baseline's bits")
    assert digests != [KERNEL_DIGESTS["equal_step"], KERNEL_DIGESTS["heading"]]


@pytest.mark.slow
def test_numba_code_compiled_before_the_package_is_reported_not_pinned(tmp_path):
    code = ("import numba; numba.njit(lambda x: x + 1)(1.0); "
            "from metaopt.problems.uav import numerics as n; "
            "print(n.numeric_settings(probe=False)['numba']['pinned'])")
    r = _python(code, {"NUMBA_CACHE_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


@pytest.mark.slow
def test_a_bad_switch_value_is_refused_in_one_line():
    r = _python("import metaopt.problems.uav", {"METAOPT_NUMBA_CPU": "native"})
    assert r.returncode != 0
    assert "METAOPT_NUMBA_CPU='native': allowed values are baseline, host" in r.stderr.strip().splitlines()[-1]


@pytest.mark.slow
def test_the_command_line_refuses_a_bad_switch_value_with_status_2(tmp_path):
    full = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CPU", "METAOPT_NUMBA"))}
    full["METAOPT_NUMBA_CPU"] = "native"
    r = subprocess.run([sys.executable, "-m", "metaopt", "+optimizer=iwpa", "problem=paper",
                        f"hydra.run.dir={tmp_path / 'run'}"], env=full, capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "metaopt: error: METAOPT_NUMBA_CPU='native': allowed values are baseline, host"]
    assert not (tmp_path / "run").exists()


NPY_NO_AVX512 = "AVX512_SPR AVX512_ICL X86_V4"
OTHER_CPUS = {
    # numba told to compile for a CPU without FMA: the pin must override it
    "numba told generic": {"NUMBA_CPU_NAME": "generic"},
    # what an AVX2 machine without AVX-512 computes, and an x86-64-v2 one without AVX and FMA
    "AVX2 machine": {"NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": "",
                     "NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512, "OPENBLAS_CORETYPE": "Haswell"},
    "x86-64-v2 machine": {"NUMBA_CPU_NAME": "x86-64-v2", "NUMBA_CPU_FEATURES": "",
                          "NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512 + " X86_V3",
                          "OPENBLAS_CORETYPE": "Nehalem", "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"},
}


def _mission_files(where: Path, env: dict[str, str], cache: Path) -> dict[str, str]:
    """A short mission through the command line; its trajectory and plans (timing columns aside)."""
    full = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CPU", "METAOPT_NUMBA"))}
    # one cache for all: numba keys entries by target, so a lost pin still compiles apart
    full.update(env, NUMBA_CACHE_DIR=str(cache))
    args = [sys.executable, "-m", "metaopt", "+optimizer=wpa", "problem=paper", "problem.max_time_s=6",
            "optimizer.max_iterations=30", f"hydra.run.dir={where}"]
    p = subprocess.run(args, env=full, capture_output=True, text=True, cwd=where.parent)
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(io.StringIO((where / "plans.csv").read_text())))
    plans = [{k: v for k, v in r.items() if k not in ("wall_s", "replan_s")} for r in rows]
    return {"trajectory.csv": (where / "trajectory.csv").read_text(), "plans.csv": json.dumps(plans)}


@pytest.fixture(scope="module")
def here(tmp_path_factory):
    root = tmp_path_factory.mktemp("missions")
    return root, _mission_files(root / "here", {}, root / "cache")


@pytest.mark.slow
@pytest.mark.skipif(not X86, reason="the emulated CPUs are x86-64 ones")
@pytest.mark.parametrize("other", list(OTHER_CPUS))
def test_a_short_mission_writes_the_same_files_on_another_cpu(here, other):
    root, files = here
    assert _mission_files(root / other.replace(" ", "_"), OTHER_CPUS[other], root / "cache") == files
