"""Export of the convergence records in IOHprofiler's format, for IOHanalyzer.

The layout is the one the ``ioh`` package's ``logger.Analyzer`` writes (IOHexperimenter's JSON meta
format), one folder per arm (IOHanalyzer's "algorithm", named by the arm's label alone)::

    OUT/ARM/IOHprofiler_f{ID}_{FUNCTION}.json
    OUT/ARM/data_f{ID}_{FUNCTION}/IOHprofiler_f{ID}_DIM{D}.dat

The ``.json`` file names the function, the algorithm and, per dimension, every run (instance, evaluations
spent, best point); the ``.dat`` file has one block per run in the same order: a header line
``evaluations raw_y``, then one line per improvement, ``evaluations best_so_far``. ``version`` is the
format's, 0.3.3, from which IOHanalyzer reads such JSON files (its ``check_format``).

Functions, dimensions and instances:

- a function is a problem identity without its dimension and instance: its id is bbob's own function
  number for ``problem=bbob`` (``problem.function``); for a built-in problem at its default parameters
  (dimension and instance aside) the fixed id of :data:`BUILTIN_IDS`; for any other identity (a
  plug-in's problem, a built-in at other parameters) ``HASH_BASE + digest mod HASH_SPAN``, the digest
  being that of the problem's name and parameters (:func:`metaopt.report.identity.digest`), so the same
  function has the same id in every export. Two functions of one export whose digests collide get the
  next free id, and the export says so;
- ``dimension``: the length of the solution (a mission's plan at t = 0), else ``problem.dim``;
- ``instance``: ``problem.instance`` (bbob), else ``problem.instance_seed + 1``, else 1.

What is exported, and what cannot be:

- ``raw_y`` is the best *feasible* objective (the format has no constraint violation), written at the
  evaluation count of the record where it improved (records are taken at the end of an iteration, so
  an improvement is dated at most one iteration late). Records before the first feasible one are not
  written.
- A run that never found a feasible point has no value to write: it is left out (ioh's own logger
  leaves such a run out of the ``.json`` too), and :func:`write_ioh` returns it with the reason, so that
  the report says how many runs the export lacks. IOHanalyzer's success rates and ERTs then count only
  the runs that are in the export. For a mission the function is its plan at t = 0 (all that
  convergence.csv records).

The ``ioh`` package writes this format but has no reader of it; :func:`read_ioh` reads it back by
IOHanalyzer's rules (its ``read_index_file__json`` and ``read_dat``).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from metaopt.registry import task_for
from metaopt.report.arms import Arm
from metaopt.report.identity import digest, dimension, flat
from metaopt.report.jobs import JobRecord
from metaopt.report.labels import MAX_NAME, FileNames, fmt_value

FORMAT_VERSION = "0.3.3"
HEADER = "evaluations raw_y"
#: function ids of the built-in problems at their default parameters (never renumbered)
BUILTIN_IDS = {"sphere": 101, "rastrigin": 102, "rosenbrock": 103, "ackley": 104, "griewank": 105,
               "schwefel": 106, "step": 107, "paper_t0": 201, "paper": 202, "paper_literal": 203}
HASH_BASE, HASH_SPAN = 1000, 64000  # hash-derived ids in [1000, 65000): a 16-bit id for every reader
NOT_FUNCTION = ("dim", "instance", "instance_seed")  # the export's own fields


def _name(text: str) -> str:
    """A name usable in IOHprofiler's file names (which split on ``_`` and ``.``)."""
    return re.sub(r"[^A-Za-z0-9-]+", "-", text).strip("-") or "x"


@dataclass(frozen=True)
class Function:
    """One IOHprofiler function: its id, name (in file names) and suite."""

    fid: int
    name: str
    suite: str
    key: str  # what identifies it: the digest of the problem's name and parameters


def _defaults(problem: str) -> dict[str, Any]:
    """The registered problem's default parameters, flat (none for a problem not registered here)."""
    from metaopt.core import ConfigError
    from metaopt.registry import problem_defaults

    try:
        return flat(problem_defaults(problem))
    except ConfigError:
        return {}


def function_of(job: JobRecord) -> Function:
    """The job's function (see the module docstring), before collisions are resolved."""
    problem = str(job.config.get("problem"))
    rest = {k: v for k, v in job.identity_params.items() if k not in NOT_FUNCTION}
    if problem == "bbob" and isinstance(rest.get("function"), int):
        f = rest["function"]
        if set(rest) == {"function"}:
            return Function(f, f"bbob-f{f}", "BBOB", digest("bbob", rest))
    key = digest(problem, rest)
    defaults = _defaults(problem)
    differ = {k: v for k, v in sorted(rest.items()) if k not in defaults or defaults[k] != v}
    if problem in BUILTIN_IDS and not differ:
        return Function(BUILTIN_IDS[problem], _name(problem), "metaopt", key)
    name = "-".join([_name(problem)] + [_name(f"{k}-{fmt_value(v)}") for k, v in differ.items()])
    if len(name) > MAX_NAME:
        name = f"{_name(problem)[:40]}-{key[:10]}"
    return Function(HASH_BASE + int(key, 16) % HASH_SPAN, name, "metaopt", key)


def assign_functions(jobs: Sequence[JobRecord]) -> tuple[dict[str, Function], list[str]]:
    """``({identity: function}, notes)``: every job's function, ids made distinct within the export (a
    collision moves the later function, in digest order, to the next free id, noted)."""
    wanted: dict[str, Function] = {}
    by_identity: dict[str, str] = {}
    for j in jobs:
        f = function_of(j)
        wanted.setdefault(f.key, f)
        by_identity[j.identity] = f.key
    taken: dict[int, str] = {}
    final: dict[str, Function] = {}
    notes = []
    for key in sorted(wanted, key=lambda k: (wanted[k].fid not in BUILTIN_IDS.values(), k)):
        f = wanted[key]
        fid = f.fid
        while fid in taken:
            fid = HASH_BASE + (fid - HASH_BASE + 1) % HASH_SPAN
        if fid != f.fid:
            notes.append(f"function {f.name}: id {f.fid} is taken by {taken[f.fid]}; it is f{fid} in this "
                         "export")
        taken[fid] = f.name
        final[key] = Function(fid, f.name, f.suite, key)
    return {ident: final[key] for ident, key in by_identity.items()}, notes


@dataclass(frozen=True)
class RunRecord:
    """One run as IOHprofiler sees it: the improvements ``(evaluations, best feasible objective)``,
    the evaluations spent, and the best point."""

    instance: int
    evals: int
    improvements: list[tuple[int, float]]
    best_x: list[float]


def instance_of(job: JobRecord) -> int:
    """IOHprofiler's instance of the job's problem (see the module docstring)."""
    p = job.problem_params
    for key, shift in (("instance", 0), ("instance_seed", 1)):
        v = p.get(key)
        if isinstance(v, int) and not isinstance(v, bool):
            return v + shift
    return 1


def run_record(job: JobRecord) -> RunRecord | str:
    """The job's run for the export, or why it cannot be exported."""
    conv = job.run.convergence if job.run is not None else None
    if conv is None:
        return "no convergence.csv"
    f = conv.feasible_objective()
    improvements: list[tuple[int, float]] = []
    best = math.inf
    for e, y in zip(conv.evaluations, f, strict=True):
        if y < best:
            best = float(y)
            improvements.append((int(e), best))
    if not improvements:
        return "no feasible point in its convergence record"
    r = job.result
    x = task_for(r).first_solve(r).get("x")
    return RunRecord(instance_of(job), int(conv.evaluations[-1]), improvements,
                     [float(v) for v in x] if isinstance(x, list) else [])


def _number(y: float) -> str:
    """ioh's own ten decimals, except where they would lose the value (near 0, or huge): then in full."""
    return f"{y:.10f}" if 1e-3 <= abs(y) < 1e15 else repr(y)


@dataclass
class Export:
    """What :func:`write_ioh` wrote: the ``.json`` files, the jobs left out with the reason, notes on
    function ids, and the arm folders (``{label: folder}``)."""

    written: list[Path]
    left_out: list[tuple[JobRecord, str]]
    notes: list[str]
    folders: dict[str, str]
    shortened: dict[str, str]  # labels whose folder name is not their plain safe form


def write_ioh(groups: Mapping[str, Sequence[Arm]], out: Path) -> Export:
    """Write every group's arms into ``out`` (see the module docstring)."""
    out.mkdir(parents=True, exist_ok=True)
    arms = [a for g in groups.values() for a in g]
    functions, notes = assign_functions([j for a in arms for j in a.jobs])
    folders = FileNames(sep="-", keep="-")
    # (arm label, function id) -> dimension -> runs: one .json per arm and function, one .dat per dimension
    files: dict[tuple[str, int], dict[int, list[RunRecord]]] = {}
    meta_of: dict[tuple[str, int], Function] = {}
    left_out: list[tuple[JobRecord, str]] = []
    for arm in arms:
        for j in arm.jobs:
            rec = run_record(j)
            dim = dimension(j)
            if isinstance(rec, str) or dim is None:
                left_out.append((j, rec if isinstance(rec, str) else "unknown dimension"))
                continue
            f = functions[j.identity]
            files.setdefault((arm.label, f.fid), {}).setdefault(dim, []).append(rec)
            meta_of[(arm.label, f.fid)] = f
    written = []
    for (label, fid), by_dim in files.items():
        f = meta_of[(label, fid)]
        folder = out / folders(label)
        scenarios = []
        for dim, runs in sorted(by_dim.items()):
            rel = f"data_f{fid}_{f.name}/IOHprofiler_f{fid}_DIM{dim}.dat"
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            lines = []
            for run in runs:
                lines.append(HEADER)
                lines += [f"{e} {_number(y)}" for e, y in run.improvements]
            (folder / rel).write_text("\n".join(lines) + "\n", encoding="utf-8")
            scenarios.append({"dimension": dim, "path": rel, "runs": [
                {"instance": run.instance, "evals": run.evals,
                 "best": {"evals": run.improvements[-1][0], "y": run.improvements[-1][1], "x": run.best_x}}
                for run in runs]})
        meta: dict[str, Any] = {
            "version": FORMAT_VERSION, "suite": f.suite, "function_id": fid, "function_name": f.name,
            "maximization": False, "algorithm": {"name": label, "info": f"metaopt arm {label}"},
            "attributes": HEADER.split(), "scenarios": scenarios,
        }
        path = folder / f"IOHprofiler_f{fid}_{f.name}.json"
        path.write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
        written.append(path)
    return Export(written, left_out, notes, dict(folders.names), folders.shortened())


class IohFormatError(ValueError):
    """A file of an export that IOHanalyzer would not read as written."""


def read_ioh(path: Path) -> dict[str, Any]:
    """Read back one ``.json`` file and its ``.dat`` files by IOHanalyzer's rules: the meta-data keys it
    reads (``version`` >= 0.3.3 for the JSON format, ``function_id``, ``algorithm.name``, per scenario
    ``dimension``, ``path`` and the runs' ``instance``, ``evals``, ``best.y``); in a ``.dat`` file a line
    whose first field has no digit is a header that starts a run's block, and the blocks are the
    scenario's runs in order (so their counts must agree). Returns ``{"meta": json, "runs": [array
    (records, 2) per run, every scenario in turn]}``; :class:`IohFormatError` where a rule fails."""
    meta = json.loads(path.read_text(encoding="utf-8"))
    for key in ("version", "function_id", "function_name", "maximization", "algorithm", "scenarios"):
        if key not in meta:
            raise IohFormatError(f"{path}: no {key!r}")
    if tuple(int(p) for p in str(meta["version"]).split(".")) < (0, 3, 3):
        raise IohFormatError(f"{path}: version {meta['version']} is older than 0.3.3")
    runs = []
    for sc in meta["scenarios"]:
        blocks: list[list[list[float]]] = []
        for line in (path.parent / sc["path"]).read_text(encoding="utf-8").splitlines():
            fields = line.split()
            if not fields:
                continue
            if not re.search(r"\d", fields[0]):
                blocks.append([])
                continue
            if not blocks:
                raise IohFormatError(f"{sc['path']}: a record before the first header line")
            blocks[-1].append([float(v) for v in fields])
        if len(blocks) != len(sc["runs"]):
            raise IohFormatError(f"{sc['path']}: {len(blocks)} blocks for {len(sc['runs'])} runs")
        for b, r in zip(blocks, sc["runs"], strict=True):
            if not b or not math.isclose(b[-1][1], r["best"]["y"], rel_tol=1e-12, abs_tol=1e-10):
                raise IohFormatError(f"{sc['path']}: a block does not end at its run's best y")
        runs.extend(np.array(b) for b in blocks)
    return {"meta": meta, "runs": runs}
