"""Arms: which jobs are runs of the same configuration, and which arms may be compared.

Groups are problem identities (:mod:`metaopt.report.identity`): arms are compared only within one, and
the same arm label appears in every group it ran on. The factors that define an arm are what varies
apart from the problem: the configuration keys the sweep varies (``hydra.sweeper.params`` of the
experiment and the command line's sweeps, both saved in the sweep's ``multirun.yaml``) and any other key
whose value differs between the jobs of one group (e.g. two sweeps run with different budgets), or the
keys given with ``--arm-by``. A key that differs only between groups (a budget of 100 x dim, say) does
not split arms. The seeds are not factors: ``(scenario_seed, seed)`` pairs the jobs of different arms
(the blocks of the tests).

Values sort in the order the sweep lists them where it does, else numbers as numbers, then text.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from metaopt.report.identity import assign_identities, group_order
from metaopt.report.jobs import JobRecord, ReportError
from metaopt.report.labels import display_key, fmt_value, natural_key
from metaopt.run_files import RunFileError, read_text

__all__ = ["Arm", "assign_arms", "display_key", "fmt_value", "groups", "natural_key"]

SEED_KEYS = ("seed", "scenario_seed")  # blocks, not arms
NOT_FACTORS = ("resume", "output.", "hydra")  # settings that cannot change a job's result


@dataclass
class Arm:
    """One configuration: its label, its factor values, the group it is compared within, its jobs."""

    label: str
    group: str
    factors: dict[str, Any]
    jobs: list[JobRecord] = field(default_factory=list)  # ok jobs
    other: list[JobRecord] = field(default_factory=list)  # failed and unreadable jobs

    @property
    def optimizer(self) -> str:
        return str(self.factors.get("optimizer", self.jobs[0].config.get("optimizer") if self.jobs else "?"))


def _key(raw: str) -> str:
    """An override's key without its prefix (``+optimizer`` -> ``optimizer``)."""
    return raw.lstrip("+~")


def _values(spec: Any) -> list[str]:
    """The listed values of a sweep specification, in order (``a,b,c``, a YAML list); ``[]`` for a
    range, interval or glob, whose values then sort naturally."""
    if isinstance(spec, list):
        return [fmt_value(v) for v in spec]
    s = str(spec).strip()
    if re.match(r"^\w+\(", s):
        return []
    return [v.strip() for v in s.split(",")]


def sweep_factors(sweep: Path) -> dict[str, list[str]]:
    """``{key: values in listed order}`` of what ``sweep/multirun.yaml`` sweeps (empty when the
    directory has none). Raises :class:`ReportError` when the file cannot be decoded."""
    path = sweep / "multirun.yaml"
    if not path.is_file():
        return {}
    try:
        cfg = yaml.safe_load(read_text(path)) or {}
    except RunFileError as e:
        raise ReportError(str(e)) from None
    except yaml.YAMLError as e:
        raise ReportError(f"{path}: is not valid YAML ({str(e).splitlines()[0]})") from None
    hydra = cfg.get("hydra") if isinstance(cfg, dict) else None
    if not isinstance(hydra, dict):
        return {}
    out: dict[str, list[str]] = {}
    params = (hydra.get("sweeper") or {}).get("params") or {}
    if isinstance(params, dict):
        for k, v in params.items():
            out[_key(str(k))] = _values(v)
    for o in ((hydra.get("overrides") or {}).get("task") or []):
        k, sep, v = str(o).partition("=")
        if sep and ("," in v or re.match(r"^\w+\(", v.strip())):
            out[_key(k)] = _values(v)
    return {k: v for k, v in out.items() if "/" not in k and not k.startswith("hydra")}


def _is_factor_key(key: str) -> bool:
    return key not in SEED_KEYS and not key.startswith(NOT_FACTORS) and key != "config_hash"


def identity_keys(job: JobRecord) -> set[str]:
    """The configuration keys of the job's problem identity (never arm factors)."""
    return {"problem", *(f"problem.{k}" for k in job.identity_params)}


def varying_keys(jobs: Sequence[JobRecord]) -> list[str]:
    """Configuration keys whose value differs between ok jobs of the same group, its identity's keys
    left out. A parameter of an optimizer counts only when it differs between jobs of that same
    optimizer (other optimizers do not have it)."""
    keys: list[str] = []
    for j in jobs:
        ident = identity_keys(j)
        keys.extend(k for k in j.config if k not in keys and _is_factor_key(k) and k not in ident)
    pools: dict[tuple[str, Any], list[JobRecord]] = {}
    by_group: dict[str, list[JobRecord]] = {}
    for j in jobs:
        pools.setdefault((j.group, j.config.get("optimizer")), []).append(j)
        by_group.setdefault(j.group, []).append(j)
    out = []
    for k in keys:
        within = pools.values() if k.startswith("optimizer.") else by_group.values()
        if any(len({fmt_value(j.config.get(k, "?")) for j in pool if k not in identity_keys(j)}) > 1
               for pool in within):
            out.append(k)
    return out


def choose_factors(jobs: Sequence[JobRecord], sweeps: Sequence[Path],
                   arm_by: Sequence[str] | None = None) -> tuple[list[str], dict[str, list[str]]]:
    """``(factor keys, listed values per key)``: ``arm_by`` if given (each must be a configuration key of
    some job, else :class:`ReportError`), else the swept keys that vary within a group, then the other
    such keys."""
    ok = [j for j in jobs if j.ok]
    listed: dict[str, list[str]] = {}
    for s in sweeps:
        for k, v in sweep_factors(s).items():
            listed.setdefault(k, []).extend(x for x in v if x not in listed.get(k, []))
    if arm_by:
        return list(arm_by), listed
    varying = varying_keys(ok)
    # What the sweep lists, in its order; then other varying keys, the optimizer first.
    rest = sorted((k for k in varying if k not in listed), key=lambda k: k != "optimizer")
    factors = [k for k in listed if k in varying] + rest
    return factors, listed


def check_arm_by(jobs: Sequence[JobRecord], arm_by: Sequence[str] | None) -> None:
    """:class:`ReportError` for an ``--arm-by`` key that no job has."""
    if not arm_by:
        return
    known = {k for j in jobs for k in j.config}
    bad = [k for k in arm_by if k not in known]
    if bad:
        keys = sorted(k for k in known if _is_factor_key(k))
        raise ReportError(f"--arm-by {','.join(bad)}: not a configuration key of any job; keys: "
                          f"{', '.join(keys)}")


def _label(factors: Mapping[str, Any], head: str) -> str:
    parts = [f"{display_key(k)}={fmt_value(v)}" for k, v in factors.items() if k != "optimizer"]
    if head and parts:
        return f"{head}[{','.join(parts)}]"
    return head or ",".join(parts) or "all"


def assign_arms(jobs: Sequence[JobRecord], sweeps: Sequence[Path],
                arm_by: Sequence[str] | None = None) -> tuple[list[Arm], list[str]]:
    """``(arms, factor keys)``: the jobs' problem identities assigned (their group), then the jobs of
    each group grouped into arms (setting ``job.arm``), sorted by group, then by their factor values
    (see the module docstring). Failed and unreadable jobs join the arm their configuration names."""
    check_arm_by(jobs, arm_by)
    assign_identities(jobs, arm_by)
    factors, listed = choose_factors(jobs, sweeps, arm_by)
    optimizers = {j.config.get("optimizer") for j in jobs if j.ok}
    name_in_label = "optimizer" in factors or len(optimizers) <= 1
    arms: dict[tuple[str, str], Arm] = {}
    for j in jobs:
        values = {k: j.config.get(k) for k in factors}
        head = fmt_value(j.config.get("optimizer", "?")) if name_in_label else ""
        j.arm = _label(values, head)
        arm = arms.setdefault((j.group, j.arm), Arm(j.arm, j.group, values))
        (arm.jobs if j.ok else arm.other).append(j)
    order = group_order(jobs, listed.get("problem", []))

    def sort_key(a: Arm) -> list[Any]:
        key: list[Any] = [order[a.group]]
        for k in (["optimizer"] if name_in_label and "optimizer" not in factors else []) + factors:
            v = fmt_value(a.factors.get(k, a.optimizer if k == "optimizer" else None))
            seq = listed.get(k, [])
            key.append((seq.index(v), natural_key("")) if v in seq else (len(seq), natural_key(v)))
        return key

    return sorted(arms.values(), key=sort_key), factors


def groups(arms: Sequence[Arm]) -> dict[str, list[Arm]]:
    """Arms with ok jobs, by group, in arm order."""
    out: dict[str, list[Arm]] = {}
    for a in arms:
        if a.jobs:
            out.setdefault(a.group, []).append(a)
    return out
