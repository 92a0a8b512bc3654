"""Reproducibility across CPUs: the speed of each numba target, and missions on emulated CPUs.

    python benchmarks/bench_repro.py sources [--write-docs]
    python benchmarks/bench_repro.py kernels [--repeats 5] [--write-docs]
    python benchmarks/bench_repro.py missions [--machines A,B] [--missions A,B] [--numba pinned,host]
                                              [--write-docs [--block NAME]]

Numba's target, numpy's CPU dispatch, OpenBLAS's kernels and glibc's libm variants are all chosen when a
process starts, so every setting runs in a fresh interpreter with the environment variables that
emulate it on this machine (an emulation can only take CPU features away, never add them):
``NUMBA_CPU_NAME``/``NUMBA_CPU_FEATURES`` (numba's host CPU, which the package's pin overrides unless
``METAOPT_NUMBA_CPU=host``), ``NPY_DISABLE_CPU_FEATURES``, ``OPENBLAS_CORETYPE`` and ``GLIBC_TUNABLES``.

``sources`` evaluates the functions a mission may call on fixed arguments under each emulation and
counts the results with other bits. ``kernels`` times the compiled objective under each numba target,
the targets taking turns round by round (each in its own process, with its own numba cache), and
reports which targets compute the same bits. ``missions`` flies missions through the command line on
each emulated machine, each with an empty numba cache, and compares the files they write.
``--write-docs`` rewrites the generated parts of docs/reproducibility.md.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import numpy as np
from _pages import write_blocks

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "reproducibility.md"

NPY_NO_AVX512 = "AVX512_SPR AVX512_ICL X86_V4"  # numpy 2's dispatch groups above AVX2
NPY_V2 = NPY_NO_AVX512 + " X86_V3"  # down to numpy's baseline, x86-64-v2
GLIBC_NO_FMA = "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"
NUMBA_HASWELL = {"NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": ""}

MACHINES: dict[str, dict[str, str]] = {
    "this machine": {},
    "numba: haswell": NUMBA_HASWELL,
    "numba: generic": {"NUMBA_CPU_NAME": "generic"},
    "numpy: no AVX-512": {"NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512},
    "OpenBLAS: Haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "glibc: no FMA": {"GLIBC_TUNABLES": GLIBC_NO_FMA},
    "AVX2 + FMA machine": {**NUMBA_HASWELL, "NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512,
                           "OPENBLAS_CORETYPE": "Haswell"},
    "AVX2 + FMA machine with numba generic": {"NUMBA_CPU_NAME": "generic",
                                          "NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512,
                                          "OPENBLAS_CORETYPE": "Haswell"},
    "x86-64-v2 machine": {"NUMBA_CPU_NAME": "x86-64-v2", "NUMBA_CPU_FEATURES": "",
                          "NPY_DISABLE_CPU_FEATURES": NPY_V2, "OPENBLAS_CORETYPE": "Nehalem",
                          "GLIBC_TUNABLES": GLIBC_NO_FMA},
}
NUMBA_MODES = {"pinned": {}, "host": {"METAOPT_NUMBA_CPU": "host"}}
MISSIONS = {
    "wpa": ["+optimizer=wpa", "problem=paper"],
    "iwpa": ["+optimizer=iwpa", "problem=paper"],
    "wpa s2": ["+optimizer=wpa", "problem=paper", "scenario_seed=2", "seed=2"],
    "iwpa s3": ["+optimizer=iwpa", "problem=paper", "scenario_seed=3", "seed=3"],
}
TARGETS: dict[str, dict[str, str]] = {
    "generic (the pin)": {},
    "x86-64-v2": {"METAOPT_NUMBA_CPU": "host", "NUMBA_CPU_NAME": "x86-64-v2", "NUMBA_CPU_FEATURES": ""},
    "x86-64-v3": {"METAOPT_NUMBA_CPU": "host", "NUMBA_CPU_NAME": "x86-64-v3", "NUMBA_CPU_FEATURES": ""},
    "haswell": {"METAOPT_NUMBA_CPU": "host", **NUMBA_HASWELL},
    "znver2": {"METAOPT_NUMBA_CPU": "host", "NUMBA_CPU_NAME": "znver2", "NUMBA_CPU_FEATURES": ""},
    "host": {"METAOPT_NUMBA_CPU": "host"},
}
_EMULATION_VARS = ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_CACHE_DIR", "NPY_DISABLE_CPU_FEATURES",
                   "OPENBLAS_CORETYPE", "GLIBC_TUNABLES", "METAOPT_NUMBA_CPU")
WALL_COLUMNS = {"wall_s", "replan_s"}  # plans.csv's timings, the only columns that may differ


def _env(*parts: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in _EMULATION_VARS}
    for p in parts:
        env.update(p)
    return env


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_line(command: str) -> str:
    import llvmlite.binding as ll

    flags = set(ll.get_host_cpu_features().flatten().split(","))
    isa = "/".join(f for f in ("avx512f", "avx2", "fma") if f"+{f}" in flags) or "no AVX2"
    return (f"Machine: {_cpu_model()} ({ll.get_host_cpu_name()}, {isa}), {os.cpu_count()} cores, "
            f"{platform.platform()}, Python {platform.python_version()}, numpy {np.__version__}; run on "
            f"{date.today().isoformat()}, `{command}`.")


# -- kernels ---------------------------------------------------------------------------------------------
def kernel_worker(repeats: int) -> None:
    """In a fresh process: evaluations per second of every kernel case, and the bits they compute."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_realtime import KERNEL_CASES, plan_at_t0
    from metaopt.problems.uav import numerics

    out: dict[str, object] = {"numba": numerics.numeric_settings()["numba"]}
    digest = hashlib.sha256()
    for encoding, model in KERNEL_CASES:
        p = plan_at_t0(encoding, model, "numba")
        rng = np.random.default_rng(0)
        for batch in (100, 10_000):
            Y = p.lower + rng.random((batch, p.dim)) * (p.upper - p.lower)
            ev = p.evaluate(Y)
            digest.update(np.ascontiguousarray(ev.objective).tobytes())
            digest.update(np.ascontiguousarray(ev.violation).tobytes())
            calls = max(3, 200_000 // batch)
            rates = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(calls):
                    p.evaluate(Y)
                rates.append(batch * calls / (time.perf_counter() - t0))
            out[f"{encoding}/{model}/{batch}"] = statistics.median(rates)
    out["digest"] = digest.hexdigest()[:12]
    print(json.dumps(out))


def kernels(repeats: int) -> list[str]:
    rounds: dict[str, list[dict]] = {t: [] for t in TARGETS}
    with tempfile.TemporaryDirectory() as tmp:
        caches = {t: str(Path(tmp) / str(i)) for i, t in enumerate(TARGETS)}
        for t, env in TARGETS.items():  # compile once per target, outside the timed rounds
            subprocess.run([sys.executable, __file__, "_kernel-worker", "--repeats", "1"], check=True,
                           capture_output=True, env=_env(env, {"NUMBA_CACHE_DIR": caches[t]}))
        for _ in range(repeats):
            for t, env in TARGETS.items():
                r = subprocess.run([sys.executable, __file__, "_kernel-worker", "--repeats", "1"],
                                   check=True, capture_output=True, text=True,
                                   env=_env(env, {"NUMBA_CACHE_DIR": caches[t]}))
                rounds[t].append(json.loads(r.stdout.strip().splitlines()[-1]))
    names = list(TARGETS)
    pin, host = names[0], names[-1]
    lines = ["| encoding / threat model | batch | " + " | ".join(f"{n} (evals/s)" for n in names)
             + " | pin / host (median of paired rounds) |",
             "|---|---:|" + "---:|" * (len(names) + 1)]
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_realtime import KERNEL_CASES

    ratios_all = []
    for encoding, model in KERNEL_CASES:
        for batch in (100, 10_000):
            key = f"{encoding}/{model}/{batch}"
            med = [statistics.median(r[key] for r in rounds[n]) for n in names]
            ratios = [a[key] / b[key] for a, b in zip(rounds[pin], rounds[host], strict=True)]
            ratios_all.append(statistics.median(ratios))
            lines.append(f"| {encoding} / {model} | {batch:,} | " + " | ".join(f"{m:,.0f}" for m in med)
                         + f" | {statistics.median(ratios):.2f} |")
    lines += ["", f"Geometric mean of pin / host over the {len(ratios_all)} rows: "
              f"{math.exp(statistics.fmean(math.log(r) for r in ratios_all)):.2f}.", ""]
    lines += ["| numba target | what numba reports (CPU, FMA contraction, widest vectors) | "
              "kernel outputs (sha256 of every case) |", "|---|---|---|"]
    for n in names:
        nb = rounds[n][0]["numba"]
        digests = {r["digest"] for r in rounds[n]}
        lines.append(f"| {n} | {nb['target_cpu']}, FMA {'yes' if nb['fma_contraction'] else 'no'}, "
                     f"{nb['vector_bits']} bit | {', '.join(sorted(digests))} |")
    return lines


def functions(n: int = 200_000) -> list[str]:
    """The deterministic functions against libm and numpy, ns per scalar call and per array element."""
    from metaopt.problems.uav import numerics as nm

    rng = np.random.default_rng(0)
    deg = rng.uniform(-360.0, 360.0, 1000)
    y, x = rng.normal(size=1000), rng.normal(size=1000)
    a, b = rng.normal(size=2), rng.normal(size=2)

    def per_call(f, calls: int) -> float:
        t0 = time.perf_counter()
        f()
        return (time.perf_counter() - t0) / calls * 1e9

    d0, y0, x0 = float(deg[0]), float(y[0]), float(x[0])
    rows = [
        ("cos and sin of degrees, scalar", lambda: [nm.cos_sin_deg(d0) for _ in range(n)],
         lambda: [(math.cos(math.radians(d0)), math.sin(math.radians(d0))) for _ in range(n)], n),
        ("atan2, scalar", lambda: [nm.atan2(y0, x0) for _ in range(n)],
         lambda: [math.atan2(y0, x0) for _ in range(n)], n),
        ("dot product of 2-vectors", lambda: [nm.dot2(a, b) for _ in range(n)],
         lambda: [float(a @ b) for _ in range(n)], n),
        ("cos and sin of degrees, 1000 elements", lambda: [nm.cos_sin_deg(deg) for _ in range(200)],
         lambda: [(np.cos(np.radians(deg)), np.sin(np.radians(deg))) for _ in range(200)], 200_000),
        ("atan2, 1000 elements", lambda: [nm.atan2(y, x) for _ in range(200)],
         lambda: [np.arctan2(y, x) for _ in range(200)], 200_000),
    ]
    lines = ["| function | numerics (ns per value) | libm / numpy / BLAS (ns per value) | ratio |",
             "|---|---:|---:|---:|"]
    for name, ours, theirs, calls in rows:
        t_ours = statistics.median(per_call(ours, calls) for _ in range(3))
        t_theirs = statistics.median(per_call(theirs, calls) for _ in range(3))
        lines.append(f"| {name} | {t_ours:,.0f} | {t_theirs:,.0f} | {t_ours / t_theirs:.1f}x |")
    return lines


# -- sources ---------------------------------------------------------------------------------------------
SOURCE_EMULATIONS = {
    "numpy: no AVX-512": {"NPY_DISABLE_CPU_FEATURES": NPY_NO_AVX512},
    "numpy: x86-64-v2": {"NPY_DISABLE_CPU_FEATURES": NPY_V2},
    "OpenBLAS: Haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "glibc: no FMA": {"GLIBC_TUNABLES": GLIBC_NO_FMA},
    "numba: host, not pinned": {"METAOPT_NUMBA_CPU": "host"},
}


def sources_worker(out: str) -> None:
    """In a fresh process: the functions a mission may call, on fixed arguments, saved to ``out``."""
    from metaopt.problems.uav import kernel_numba, numerics
    from metaopt.problems.uav.kernel_numpy import EQUAL_STEP, ROBUST, CostParams

    rng = np.random.default_rng(12345)
    x, y = rng.uniform(-10.0, 10.0, 100_000), rng.uniform(-10.0, 10.0, 100_000)
    pos, big = rng.uniform(1e-3, 1e4, 100_000), rng.uniform(-2e4, 2e4, 100_000)
    pairs = big[:20_000].reshape(-1, 2, 2)
    ties = rng.integers(0, 20, 5_000).astype(float)
    scalars = big[:20_000]
    prm = CostParams(EQUAL_STEP, ROBUST, 1200.0, 12000.0, 0.0, 0.0,
                     np.array([[3000.0, 250.0, 800.0], [6000.0, -400.0, 600.0]]),
                     np.array([[-100.0, 50.0], [80.0, -60.0]]), np.full((2, 60), 300.0), 200.0,
                     np.array([0.0, 0.0, 1.0, 0.0]), 1e4, 0.0, True, 30.0, 100.0, 0.2, 0.3, 0.5,
                     1.0, 1.0, 1.0)
    Y = rng.uniform(-3000.0, 3000.0, (4_000, 9))
    res = {
        "np.sin": np.sin(big), "np.cos": np.cos(big), "np.arctan2": np.arctan2(y, x),
        "np.arctan": np.arctan(x),
        "np.exp": np.exp(x), "np.log": np.log(pos), "np.power (an array ** a float)": pos ** 0.37,
        "np.tan": np.tan(x),
        "np.hypot": np.hypot(big, y), "np.sqrt": np.sqrt(pos), "np.sum, np.cumsum": np.cumsum(big),
        "a @ b, 2-vectors": np.array([a @ b for a, b in pairs]),
        "A @ B, 60 x 60": big[:3600].reshape(60, 60) @ y[:3600].reshape(60, 60),
        "np.linalg.norm(u, axis=-1)": np.linalg.norm(big.reshape(-1, 4), axis=-1),
        "np.argsort with ties (order)": np.argsort(ties).astype(float),
        "np.argsort(kind='stable') with ties": np.argsort(ties, kind="stable").astype(float),
        "math.sin, math.cos": np.array([math.sin(v) + 0.5 * math.cos(v) for v in scalars]),
        "math.atan2": np.array([math.atan2(a, b) for a, b in zip(y[:20_000], x[:20_000], strict=True)]),
        "math.exp, math.log": np.array([math.exp(v) + math.log(w) for v, w in zip(x[:20_000], pos[:20_000],
                                                                                 strict=True)]),
        "math.exp(k / 200), k = 1..200 (IWPA's step)": np.array([math.exp(k / 200) for k in range(1, 201)]),
        "numerics.cos_sin, cos_sin_deg": np.concatenate([*numerics.cos_sin(big), *numerics.cos_sin_deg(big)]),
        "numerics.atan2": numerics.atan2(y, x),
        "numerics.dot2": np.array([numerics.dot2(a, b) for a, b in pairs]),
        "numba kernel (equal step, robust)": np.stack(kernel_numba.evaluate(Y, kernel_numba.prepare(prm))),
        "rng.normal, rng.uniform": np.random.default_rng(7).normal(size=20_000),
    }
    np.savez(out, **{k.replace("/", "|"): v for k, v in res.items()})


def sources() -> list[str]:
    """Which functions give other bits under each emulation: share of arguments and largest gap in ulp."""
    with tempfile.TemporaryDirectory() as d:
        runs = {"this machine": {}, **SOURCE_EMULATIONS}
        files = {}
        for i, (name, env) in enumerate(runs.items()):
            files[name] = str(Path(d) / f"{i}.npz")
            subprocess.run([sys.executable, __file__, "_sources-worker", "--out", files[name]], check=True,
                           capture_output=True, env=_env(env, {"NUMBA_CACHE_DIR": str(Path(d) / f"c{i}")}))
        loaded = {k: dict(np.load(v)) for k, v in files.items()}
    base = loaded.pop("this machine")
    lines = ["| function | " + " | ".join(loaded) + " |", "|---|" + "---:|" * len(loaded)]
    for key, ref in base.items():
        cells = []
        for other in loaded.values():
            a, b = ref.ravel(), other[key].ravel()
            diff = (a != b) & ~(np.isnan(a) & np.isnan(b))
            if not diff.any():
                cells.append("same")
                continue
            ulp = np.abs(a[diff].view(np.int64) - b[diff].view(np.int64)).max()
            moved = "order" in key
            cells.append(f"{diff.mean():.0%} moved" if moved else f"{diff.mean():.2%}, {ulp:,} ulp")
        lines.append(f"| {key.replace('|', '/')} | " + " | ".join(cells) + " |")
    return lines


# -- missions --------------------------------------------------------------------------------------------
def _digest(path: Path, drop: set[str] = frozenset()) -> str:  # type: ignore[assignment]
    rows = list(csv.reader(io.StringIO(path.read_text())))
    keep = [i for i, c in enumerate(rows[0]) if c not in drop]
    return hashlib.sha256("\n".join(",".join(r[i] for i in keep) for r in rows).encode()).hexdigest()[:12]


def fly(args: list[str], env: dict[str, str]) -> dict:
    """One mission through the command line, in a fresh interpreter with an empty numba cache."""
    with tempfile.TemporaryDirectory() as d:
        run = Path(d) / "run"
        p = subprocess.run([sys.executable, "-m", "metaopt", *args, f"hydra.run.dir={run}"], cwd=d,
                           env=_env(env, {"NUMBA_CACHE_DIR": str(Path(d) / "cache")}),
                           capture_output=True, text=True)
        if p.returncode:
            raise SystemExit(f"mission {' '.join(args)} failed: {p.stderr.strip().splitlines()[-1]}")
        r = json.loads((run / "result.json").read_text())
        return {"outcome": r["outcome"], "t": r["terminal_time_s"],
                "trajectory": _digest(run / "trajectory.csv"),
                "plans": _digest(run / "plans.csv", WALL_COLUMNS)}


def missions(machines: list[str], names: list[str], mode: str) -> list[str]:
    """A table: each emulated machine's missions (outcome, terminal time, start of the trajectory's
    hash), and how many wrote the same files as the first machine listed."""
    lines = ["| emulated machine | " + " | ".join(names) + f" | same files as {machines[0]} |",
             "|---|" + "---|" * len(names) + "---:|"]
    ref: dict[str, dict] = {}
    for m in machines:
        cells, same = [], 0
        for name in names:
            r = fly(MISSIONS[name], {**MACHINES[m], **NUMBA_MODES[mode]})
            ref.setdefault(name, r)
            same += (r["trajectory"], r["plans"]) == (ref[name]["trajectory"], ref[name]["plans"])
            cells.append(f"{r['outcome']} {r['t']:.0f} s `{r['trajectory'][:6]}`")
            print(f"{mode} | {m} | {name} | {r}", file=sys.stderr, flush=True)
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {same} of {len(names)} |")
    return lines


def _write_docs(block: str, lines: list[str]) -> None:
    """Block ``bench_repro.NAME`` of docs/reproducibility.md (``missions pinned``: ``missions_pinned``)."""
    write_blocks({DOC: {f"bench_repro.{block.replace(' ', '_')}": "\n".join(lines).rstrip()}})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["sources", "kernels", "missions", "_kernel-worker", "_sources-worker"])
    ap.add_argument("--out", help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--machines", default=",".join(MACHINES))
    ap.add_argument("--missions", default=",".join(MISSIONS))
    ap.add_argument("--numba", default="host,pinned", help="pinned, host or both (one table each)")
    ap.add_argument("--write-docs", action="store_true")
    ap.add_argument("--block", help="name of the generated block to rewrite (default: missions MODE)")
    args = ap.parse_args()
    if args.what == "_kernel-worker":
        kernel_worker(args.repeats)
        return
    if args.what == "_sources-worker":
        sources_worker(args.out)
        return
    command = "python benchmarks/bench_repro.py " + " ".join(
        f'"{a}"' if " " in a else a for a in sys.argv[1:])
    choices = (("--machines", args.machines, MACHINES), ("--missions", args.missions, MISSIONS),
               ("--numba", args.numba, NUMBA_MODES))
    for option, value, allowed in choices:
        bad = [v for v in value.split(",") if v not in allowed]
        if bad:
            print(f"{option}: {bad[0]!r} is not one of {', '.join(allowed)}", file=sys.stderr)
            raise SystemExit(2)
    head = [machine_line(command.replace(" --write-docs", "")), ""]
    outputs: list[tuple[str, list[str]]] = []
    if args.what == "sources":
        outputs.append(("sources", [
            *head, "Each column: a fresh process with one emulation, against this machine's own settings; "
            "the share of arguments whose result has other bits, and the largest difference in units in "
            "the last place.", "", *sources()]))
    elif args.what == "kernels":
        outputs.append(("kernels", [
            *head, "Compiled objective, the paper's plan at t = 0 (`problem=paper`'s horizon and target "
            "model), one thread; each target in its own process, the targets taking turns over "
            f"{args.repeats} rounds.", "", *kernels(args.repeats), "",
            "The deterministic functions of `problems/uav/numerics.py` against what they replace "
            "(median of 3):", "", *functions()]))
    else:
        for mode in args.numba.split(","):
            table = missions(args.machines.split(","), args.missions.split(","), mode)
            outputs.append((args.block or f"missions {mode}", [*head, *table]))
    for block, lines in outputs:
        print("\n".join(lines))
        if args.write_docs:
            _write_docs(block, lines)

if __name__ == "__main__":
    main()
