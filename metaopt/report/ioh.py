"""Export of the convergence records in IOHprofiler's format, for IOHanalyzer.

The layout is the one the ``ioh`` package's ``logger.Analyzer`` writes (IOHexperimenter's JSON meta
format), one folder per arm (IOHanalyzer's "algorithm")::

    OUT/ARM/IOHprofiler_f{ID}_{PROBLEM}.json
    OUT/ARM/data_f{ID}_{PROBLEM}/IOHprofiler_f{ID}_DIM{D}.dat

The ``.json`` file names the function, the algorithm and, per dimension, every run (instance, evaluations
spent, best point); the ``.dat`` file has one block per run in the same order: a header line
``evaluations raw_y``, then one line per improvement, ``evaluations best_so_far``. ``version`` is the
format's, 0.3.3, from which IOHanalyzer reads such JSON files (its ``check_format``).

What is exported, and what cannot be:

- ``raw_y`` is the best *feasible* objective (the format has no constraint violation), written at the
  evaluation count of the record where it improved (records are taken at the end of an iteration, so
  an improvement is dated at most one iteration late). Records before the first feasible one are not
  written.
- A run that never found a feasible point has no value to write: it is left out (ioh's own logger
  leaves such a run out of the ``.json`` too), and :func:`write_ioh` returns it with the reason, so that
  the report says how many runs the export lacks. IOHanalyzer's success rates and ERTs then count only
  the runs that are in the export.
- Function ids are 1, 2, ... over the groups (problems) in the report's order; ``instance`` is
  ``problem.instance_seed + 1`` where the problem has one, else 1. For a mission the function is its
  plan at t = 0 (all that convergence.csv records).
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
from metaopt.report.jobs import JobRecord

FORMAT_VERSION = "0.3.3"
HEADER = "evaluations raw_y"


def _name(text: str) -> str:
    """A name usable in IOHprofiler's file names (which split on ``_`` and ``.``)."""
    return re.sub(r"[^A-Za-z0-9-]+", "-", text).strip("-") or "x"


@dataclass(frozen=True)
class RunRecord:
    """One run as IOHprofiler sees it: the improvements ``(evaluations, best feasible objective)``,
    the evaluations spent, and the best point."""

    instance: int
    evals: int
    improvements: list[tuple[int, float]]
    best_x: list[float]


def dimension(job: JobRecord) -> int | None:
    """The dimension of the problem the convergence record is of: the length of the solution (static)
    or of a task's first solve (a mission's plan at t = 0: result.json's ``first_plan.x``), else the
    configuration's ``problem.n_points`` / ``problem.dim``."""
    r = job.result
    x = task_for(r).first_solve(r).get("x")
    if isinstance(x, list) and x:
        return len(x)
    for k in ("problem.dim", "problem.n_points"):
        v = job.config.get(k)
        if isinstance(v, int) and not isinstance(v, bool) and v > 0:
            return v
    return None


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
    seed = job.config.get("problem.instance_seed")
    instance = seed + 1 if isinstance(seed, int) and not isinstance(seed, bool) else 1
    return RunRecord(instance, int(conv.evaluations[-1]), improvements,
                     [float(v) for v in x] if isinstance(x, list) else [])


def _number(y: float) -> str:
    return f"{y:.10f}" if abs(y) < 1e15 else repr(y)


def write_ioh(groups: Mapping[str, Sequence[Arm]],
              out: Path) -> tuple[list[Path], list[tuple[JobRecord, str]]]:
    """Write every group's arms into ``out`` (see the module docstring); returns the ``.json`` files
    written and the jobs left out with the reason."""
    written: list[Path] = []
    left_out: list[tuple[JobRecord, str]] = []
    out.mkdir(parents=True, exist_ok=True)
    for fid, (group, arms) in enumerate(groups.items(), start=1):
        fname = _name(group)
        for arm in arms:
            by_dim: dict[int, list[RunRecord]] = {}
            for j in arm.jobs:
                rec = run_record(j)
                dim = dimension(j)
                if isinstance(rec, str) or dim is None:
                    left_out.append((j, rec if isinstance(rec, str) else "unknown dimension"))
                    continue
                by_dim.setdefault(dim, []).append(rec)
            if not by_dim:
                continue
            folder = out / _name(arm.label)
            scenarios = []
            for dim, runs in sorted(by_dim.items()):
                rel = f"data_f{fid}_{fname}/IOHprofiler_f{fid}_DIM{dim}.dat"
                (folder / rel).parent.mkdir(parents=True, exist_ok=True)
                lines = []
                for run in runs:
                    lines.append(HEADER)
                    lines += [f"{e} {_number(y)}" for e, y in run.improvements]
                (folder / rel).write_text("\n".join(lines) + "\n", encoding="utf-8")
                scenarios.append({"dimension": dim, "path": rel, "runs": [
                    {"instance": run.instance, "evals": run.evals,
                     "best": {"evals": run.improvements[-1][0], "y": run.improvements[-1][1],
                              "x": run.best_x}}
                    for run in runs]})
            meta: dict[str, Any] = {
                "version": FORMAT_VERSION, "suite": "metaopt", "function_id": fid, "function_name": fname,
                "maximization": False, "algorithm": {"name": arm.label, "info": f"metaopt arm {arm.label}"},
                "attributes": HEADER.split(), "scenarios": scenarios,
            }
            path = folder / f"IOHprofiler_f{fid}_{fname}.json"
            path.write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
            written.append(path)
    return written, left_out


def read_ioh(path: Path) -> dict[str, Any]:
    """Read back one ``.json`` file and its ``.dat`` blocks as IOHanalyzer does (header lines are those
    whose first field has no digit): ``{"meta": json, "runs": [array (records, 2) per run]}``."""
    meta = json.loads(path.read_text(encoding="utf-8"))
    runs = []
    for sc in meta["scenarios"]:
        block: list[list[float]] = []
        blocks = []
        for line in (path.parent / sc["path"]).read_text(encoding="utf-8").splitlines():
            fields = line.split()
            if not fields:
                continue
            if not re.search(r"\d", fields[0]):
                if block:
                    blocks.append(np.array(block))
                block = []
                continue
            block.append([float(v) for v in fields])
        if block:
            blocks.append(np.array(block))
        runs.extend(blocks)
    return {"meta": meta, "runs": runs}
