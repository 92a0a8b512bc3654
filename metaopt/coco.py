"""``python -m metaopt.coco``: registered optimizers on COCO's bbob suite, observed by COCO, then ``cocopp``.

    python -m metaopt.coco --optimizers cmaes de nevergrad:method=NGOpt --functions 1-24 \\
        --instances 1-5 --dims 2 5 10 --budget 1000 --out DIR --jobs 2
    python -m metaopt.coco --config experiment.yaml --out DIR

An optimizer is ``name`` or ``name:key=value,key=value`` (values read as YAML: ``3``, ``0.5``, ``true``,
``NGOpt``); its label, COCO's algorithm name and its folder's name, is the name with its parameters
(``nevergrad_method-NGOpt``), or what ``label=...`` sets. A YAML file may hold every option under the
same names (``optimizers`` a list whose items are such strings or mappings ``{name, label, params}``);
options given on the command line win.

Each run is one optimizer on one problem (function, instance, dimension) at ``budget x dim``
evaluations, counted and limited by :class:`metaopt.Evaluator` as everywhere, from its own seed (a child
of ``SeedSequence(--seed)`` keyed by the problem: the same for every optimizer and any ``--jobs``). Runs
are grouped into tasks (optimizer, function, dimension) spread over ``--jobs`` processes, with a progress
line. ``DIR`` receives COCO's data (``exdata/<label>/``), ``runs.csv`` (one row per run: the best value,
f_opt, the gap, the time), ``experiment.json`` (the options), and, unless ``--no-post``, cocopp's HTML
and figures in ``DIR/ppdata`` (``index.html``) with its output in ``cocopp.log``.

Bad input (an unknown optimizer or parameter, a function, instance or dimension bbob does not have, a
budget below 1, an output folder that exists and is not empty) exits with status 2 and one line, before
anything is written.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import importlib.util
import io
import json
import re
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, NoReturn

import yaml

import metaopt
from metaopt.coco_run import Arm, CocoBatch, init_worker, run_task
from metaopt.problems.bbob import DIMENSIONS, MAX_INSTANCE, N_FUNCTIONS

PROG = "metaopt.coco"
_SPAN = re.compile(r"^(\d+)-(\d+)$")


class InputError(ValueError):
    """Bad input: one line, exit status 2."""


def parse_ints(values: Any, what: str, low: int, high: int) -> list[int]:
    """Integers from ``3``, ``"1-5"``, ``"1,3,8"`` or a list of those, each once, in the order given;
    :class:`InputError` naming the bad item unless each is in [low, high]."""
    items = values if isinstance(values, list) else [values]
    out: list[int] = []
    for item in items:
        for token in str(item).replace(",", " ").split():
            if token.isdigit():
                out.append(int(token))
            elif m := _SPAN.match(token):
                a, b = int(m.group(1)), int(m.group(2))
                if b < a:
                    raise InputError(f"{what}: {token!r} is empty (the end is below the start)")
                out.extend(range(a, b + 1))
            else:
                raise InputError(f"{what}: {token!r} is not an integer or a range A-B")
    if not out:
        raise InputError(f"{what}: none given")
    for v in out:
        if not low <= v <= high:
            raise InputError(f"{what}: {v} is outside [{low}, {high}]")
    return list(dict.fromkeys(out))


def parse_arm(spec: Any) -> Arm:
    """An :class:`Arm` from ``name``, ``name:key=value,...`` or a mapping ``{name, label, params}``; the
    optimizer is built once here, so that a bad name or parameter is a one-line :class:`InputError`."""
    if isinstance(spec, dict):
        unknown = set(spec) - {"name", "label", "params"}
        if unknown or "name" not in spec:
            raise InputError(f"optimizers: {spec!r}: a mapping needs 'name', and may have 'label' and "
                             "'params'")
        name, params, label = str(spec["name"]), dict(spec.get("params") or {}), spec.get("label")
    else:
        name, _, rest = str(spec).partition(":")
        params, label = {}, None
        for pair in filter(None, rest.split(",")):
            key, eq, value = pair.partition("=")
            if not eq or not key.strip():
                raise InputError(f"optimizers: {spec!r}: parameters are key=value, separated by commas")
            params[key.strip()] = yaml.safe_load(value)
        label = params.pop("label", None)
    if label is None:
        label = "_".join([name, *(f"{k}-{v}" for k, v in params.items())])
    label = str(label)
    if not re.fullmatch(r"[A-Za-z0-9._+-]+", label) or len(label) > 80:
        raise InputError(f"optimizers: label {label!r}: letters, digits and . _ + - only, at most 80 "
                         "(COCO's algorithm name and a folder name)")
    try:
        metaopt.make(name, **params)
    except (metaopt.ConfigError, TypeError, ValueError) as e:
        raise InputError(f"optimizers: {spec!r}: {e}") from None
    return Arm(label, name, params)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Registered optimizers on COCO's bbob suite, then cocopp.")
    p.add_argument("--config", type=Path, help="a YAML file of these options (the command line wins)")
    p.add_argument("--optimizers", nargs="+", metavar="SPEC", help="name or name:key=value,...")
    p.add_argument("--functions", nargs="+", help=f"bbob functions, 1-{N_FUNCTIONS} (default: all)")
    p.add_argument("--instances", nargs="+", help="COCO instance numbers (default: 1-5)")
    p.add_argument("--dims", nargs="+", help=f"dimensions among {', '.join(map(str, DIMENSIONS))} "
                   "(default: 2 5 10)")
    p.add_argument("--budget", type=int, help="evaluations per dimension of each run (default 1000)")
    p.add_argument("--seed", type=int, help="the experiment's seed (default 0)")
    p.add_argument("--jobs", type=int, help="worker processes (default 1)")
    p.add_argument("--out", type=Path, help="output folder: new, or empty")
    p.add_argument("--no-post", action="store_true", help="skip cocopp")
    return p


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage block
        raise InputError(message)


DEFAULTS: dict[str, Any] = {"functions": f"1-{N_FUNCTIONS}", "instances": "1-5", "dims": [2, 5, 10],
                            "budget": 1000, "seed": 0, "jobs": 1, "no_post": False}


def settings(argv: list[str] | None) -> dict[str, Any]:
    """The experiment's checked options (command line over YAML over defaults); :class:`InputError`."""
    args = vars(_parser().parse_args(argv))
    merged = dict(DEFAULTS)
    if args["config"] is not None:
        try:
            loaded = yaml.safe_load(args["config"].read_text())
        except (OSError, yaml.YAMLError) as e:
            raise InputError(f"--config {args['config']}: {str(e).splitlines()[0]}") from None
        if not isinstance(loaded, dict):
            raise InputError(f"--config {args['config']}: must be a mapping of options")
        loaded = {k.replace("-", "_"): v for k, v in loaded.items()}
        unknown = sorted(set(loaded) - set(DEFAULTS) - {"optimizers", "out"})
        if unknown:
            raise InputError(f"--config: unknown option {unknown[0]!r}; allowed: "
                             f"{', '.join(sorted([*DEFAULTS, 'optimizers', 'out']))}")
        merged.update(loaded)
    merged.update({k: v for k, v in args.items() if v is not None and k != "config" and v is not False})
    if not merged.get("optimizers"):
        raise InputError("--optimizers: none given (names of registered optimizers: "
                         f"{', '.join(metaopt.available())})")
    if merged.get("out") is None:
        raise InputError("--out: the output folder is required")
    for key in ("budget", "jobs"):
        if not isinstance(merged[key], int) or isinstance(merged[key], bool) or merged[key] < 1:
            raise InputError(f"--{key}={merged[key]!r}: must be an integer >= 1")
    if not isinstance(merged["seed"], int) or merged["seed"] < 0:
        raise InputError(f"--seed={merged['seed']!r}: must be an integer >= 0")
    out = Path(merged["out"])
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"--out {out}: exists and is not an empty folder; choose a new one")
    # found, not imported: importing cocopp tries to reach COCO's online archives (it warns and goes on
    # offline), so it is imported once, for the post-processing
    for module in ("cocoex", *(() if merged["no_post"] else ("cocopp", "six"))):
        if importlib.util.find_spec(module) is None:
            raise InputError(f"{module} is missing: pip install 'metaopt[coco]'")
    arms = [parse_arm(s) for s in merged["optimizers"]]
    labels = [a.label for a in arms]
    if len(set(labels)) != len(labels):
        raise InputError(f"optimizers: the label {max(labels, key=labels.count)!r} is given twice")
    return {
        "arms": arms, "out": out, "functions": parse_ints(merged["functions"], "--functions", 1, N_FUNCTIONS),
        "instances": parse_ints(merged["instances"], "--instances", 1, MAX_INSTANCE),
        "dims": _dims(merged["dims"]), "budget": merged["budget"], "seed": merged["seed"],
        "jobs": merged["jobs"], "no_post": bool(merged["no_post"]),
    }


def _dims(values: Any) -> list[int]:
    dims = parse_ints(values, "--dims", 1, max(DIMENSIONS))
    for d in dims:
        if d not in DIMENSIONS:
            raise InputError(f"--dims: {d} is not a bbob dimension; allowed: "
                             f"{', '.join(map(str, DIMENSIONS))}")
    return dims


def tasks(cfg: dict[str, Any]) -> list[CocoBatch]:
    """One task per (optimizer, dimension, function), larger dimensions first (the longest tasks start
    early, which balances the processes)."""
    return [CocoBatch(arm, f, d, tuple(cfg["instances"]), cfg["budget"], cfg["seed"])
            for d in sorted(cfg["dims"], reverse=True) for f in cfg["functions"] for arm in cfg["arms"]]


def run(cfg: dict[str, Any], progress: Any = sys.stderr) -> list[dict[str, Any]]:
    """Run every task of ``cfg`` (in ``cfg['jobs']`` processes); the rows of all runs, sorted."""
    out: Path = cfg["out"]
    todo = tasks(cfg)
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=cfg["jobs"], initializer=init_worker,
                             initargs=(str(out.resolve()),)) as pool:
        futures = [pool.submit(run_task, t) for t in todo]
        for done, fut in enumerate(as_completed(futures), 1):
            rows.extend(fut.result())
            elapsed = time.perf_counter() - start
            eta = elapsed / done * (len(todo) - done)
            print(f"\r{PROG}: {done}/{len(todo)} tasks, {len(rows)} runs, {elapsed:.0f} s, "
                  f"about {eta:.0f} s left", end="", file=progress, flush=True)
    print(file=progress)
    rows.sort(key=lambda r: (r["optimizer"], r["dim"], r["function"], r["instance"]))
    return rows


def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def postprocess(out: Path, labels: list[str], figure_formats: tuple[str, ...] = ("svg", "png")) -> Path:
    """``cocopp`` on ``out/exdata/<label>`` of every optimizer; its HTML and figures (``figure_formats``)
    in ``out/ppdata``, what it prints in ``out/cocopp.log``. Returns the ppdata folder."""
    import matplotlib

    matplotlib.use("Agg")
    log = io.StringIO()
    folders = [str(out / "exdata" / label) for label in labels]
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cocopp's and matplotlib's notes go to the log, not the terminal
        import cocopp

        cocopp.genericsettings.interactive_mode = False  # no browser, no blocking figures
        cocopp.genericsettings.figure_file_formats = list(figure_formats)
        cocopp.main(["-o", str(out / "ppdata"), *folders])
    (out / "cocopp.log").write_text(log.getvalue())
    return out / "ppdata"


def main(argv: list[str] | None = None) -> int:
    try:
        cfg = settings(argv)
    except InputError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    out: Path = cfg["out"]
    out.mkdir(parents=True, exist_ok=True)
    (out / "experiment.json").write_text(json.dumps({
        **{k: v for k, v in cfg.items() if k not in ("arms", "out")},
        "optimizers": [{"label": a.label, "name": a.name, "params": a.params} for a in cfg["arms"]],
    }, indent=2) + "\n")
    rows = run(cfg)
    write_rows(out / "runs.csv", rows)
    if not cfg["no_post"]:
        pp = postprocess(out, [a.label for a in cfg["arms"]])
        print(f"{PROG}: {len(rows)} runs; cocopp's pages in {pp / 'index.html'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
