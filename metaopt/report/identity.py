"""Problem identity: which jobs ran the same problem, so that the report compares like with like.

A job's problem identity is its problem's name and the values of its parameters, taken from

1. result.json's ``problem_params`` (every parameter of the problem as built: runs of the command line,
   and :func:`metaopt.save_run` given ``problem_params``), else
2. the job's Hydra config ``problem.*`` (runs written before result.json recorded the parameters),
3. completed, for a parameter that neither records, with the registered problem's default (a run saved
   without ``problem_params``; the UAV ceiling's runs): the report lists which jobs relied on that.

Nested values are flattened to dotted names (``problem.a.b``); numbers that are integers compare equal
whether written ``300`` or ``300.0``. Two kinds of parameter are left out of the identity and compared
as arms instead: those the job's task declares as settings of the solver
(:attr:`metaopt.task.Task.arm_parameters`: a mission's planning model), and those named with
``--arm-by``. The problem's name always belongs to the identity.

The report's groups are identities: every pairing, test, pooled summary and gap reference is taken within
one. :func:`problem_identity` is a short key, stable across reports (the name and a digest of the
identity's parameters); a group's label (``sphere(dim=5)``) names only the parameters that differ
between the report's identities of that problem.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from metaopt.core import ConfigError
from metaopt.registry import problem_defaults, task_for
from metaopt.report.jobs import JobRecord
from metaopt.report.labels import fmt_value, natural_key


def canonical(v: Any) -> Any:
    """A parameter value in one comparable form: integral floats as ints, tuples as lists, non-finite
    floats and other objects as text."""
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int):
        return int(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return int(v) if v.is_integer() and abs(v) < 2**53 else v
    if isinstance(v, list | tuple):
        return [canonical(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): canonical(x) for k, x in v.items()}
    return str(v)


def flat(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameters as ``{dotted name: canonical value}``."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = canonical(v)
    return out


def recorded_params(job: JobRecord) -> tuple[dict[str, Any], str]:
    """``(parameters, where from)``: result.json's ``problem_params``, else the Hydra config's
    ``problem.*`` keys, else none."""
    pp = job.result.get("problem_params") if job.ok else None
    if isinstance(pp, Mapping) and pp:
        return flat(pp), "result.json"
    from_cfg = {k[len("problem."):]: canonical(v) for k, v in job.hydra_config.items()
                if k.startswith("problem.")}
    if from_cfg:
        return from_cfg, "hydra config"
    return {}, "none"


def _defaults(name: Any) -> dict[str, Any]:
    if not isinstance(name, str):
        return {}
    try:
        return flat(problem_defaults(name))
    except ConfigError:  # a problem this process has not registered (a plug-in not loaded here)
        return {}


def _arm_parameter(key: str, arm_params: Sequence[str], arm_by: Sequence[str]) -> bool:
    top = key.split(".", 1)[0]
    return top in arm_params or f"problem.{key}" in arm_by or f"problem.{top}" in arm_by


def digest(name: Any, params: Mapping[str, Any]) -> str:
    """A digest of a problem's name and parameters, the same in every report and every process."""
    text = json.dumps([str(name), dict(sorted(params.items()))], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def problem_identity(name: Any, params: Mapping[str, Any]) -> str:
    """The identity's key: ``NAME/`` and 12 hex digits of :func:`digest`."""
    return f"{name}/{digest(name, params)[:12]}"


def task_of_problem(jobs: Sequence[JobRecord]) -> dict[Any, type]:
    """The task class of each problem name, from its ok jobs (a failed job has no result to ask)."""
    out: dict[Any, type] = {}
    for j in jobs:
        if j.ok:
            out.setdefault(j.config.get("problem"), task_for(j.result))
    return out


def assign_identities(jobs: Sequence[JobRecord], arm_by: Sequence[str] | None = None) -> None:
    """Set every job's ``problem_params`` (all parameters), ``identity_params`` (those of its identity),
    ``params_source``, ``defaults_assumed`` (also added to its ``config`` as ``problem.NAME``),
    ``identity`` (:func:`problem_identity`) and ``group`` (the label, see :func:`group_labels`)."""
    arm_by = list(arm_by or ())
    tasks = task_of_problem(jobs)
    for j in jobs:
        name = j.config.get("problem")
        params, source = recorded_params(j)
        defaults = _defaults(name)
        missing = [k for k in defaults if k not in params]
        params = {**params, **{k: defaults[k] for k in missing}}
        j.problem_params, j.params_source, j.defaults_assumed = params, source, missing
        for k in missing:  # the configuration says what the identity assumes, so that no key varies falsely
            j.config.setdefault(f"problem.{k}", defaults[k])
        task = tasks.get(name)
        arm_params = tuple(getattr(task, "arm_parameters", ()))
        j.identity_params = {k: v for k, v in params.items() if not _arm_parameter(k, arm_params, arm_by)}
        j.identity = problem_identity(name, j.identity_params)
    labels = group_labels(jobs)
    for j in jobs:
        j.group = labels[j.identity]


def group_labels(jobs: Sequence[JobRecord]) -> dict[str, str]:
    """``{identity: label}``: the problem's name, followed by ``(k=v,...)`` for the identity parameters
    whose values differ between the identities of that name; unique (a digest is appended otherwise)."""
    by_name: dict[Any, dict[str, Mapping[str, Any]]] = {}
    for j in jobs:
        by_name.setdefault(j.config.get("problem"), {})[j.identity] = j.identity_params
    labels: dict[str, str] = {}
    for name, ids in by_name.items():
        keys: list[str] = []
        for params in ids.values():
            keys.extend(k for k in params if k not in keys)
        varying = [k for k in keys if len({json.dumps(p.get(k, "<absent>")) for p in ids.values()}) > 1]
        for ident, params in ids.items():
            parts = [f"{k}={fmt_value(params.get(k, '<absent>'))}" for k in varying]
            labels[ident] = f"{fmt_value(name)}({','.join(parts)})" if parts else fmt_value(name)
    seen: dict[str, int] = {}
    for lab in labels.values():
        seen[lab] = seen.get(lab, 0) + 1
    return {i: (lab if seen[lab] == 1 else f"{lab}#{i.rsplit('/', 1)[-1][:6]}") for i, lab in labels.items()}


def group_order(jobs: Sequence[JobRecord], listed: Sequence[str] = ()) -> dict[str, int]:
    """``{group label: position}``: by problem name in the order the sweep lists them (``listed``), else
    alphabetically, then by the label's parameter values, numbers as numbers (``dim=2`` before
    ``dim=10``)."""
    names = {j.group: fmt_value(j.config.get("problem")) for j in jobs}

    def key(g: str) -> list[Any]:
        n = names[g]
        head = (listed.index(n), "") if n in listed else (len(listed), n)
        return [head, *(natural_key(t) for t in g[len(n):].strip("()").replace("=", ",").split(","))]

    return {g: i for i, g in enumerate(sorted(names, key=key))}


def dimension(job: JobRecord) -> int | None:
    """The dimension of the problem the job's convergence record is of: the length of the solution
    (static) or of its task's first solve (a mission's plan at t = 0), else the ``dim`` or ``n_points``
    parameter."""
    r = job.result
    if job.ok:
        x = task_for(r).first_solve(r).get("x")
        if isinstance(x, list) and x:
            return len(x)
    for k in ("dim", "n_points"):
        v = job.problem_params.get(k)
        if isinstance(v, int) and not isinstance(v, bool) and v > 0:
            return v
    return None
