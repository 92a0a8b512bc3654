"""Job directories: found below the sweep directories, read through :mod:`metaopt.run_files`.

A job directory holds ``result.json`` (a finished run) or ``error.txt`` (a run that raised). Each becomes
a :class:`JobRecord` whose ``status`` is ``ok``, ``failed`` (error.txt; ``reason`` is its error line) or
``unreadable`` (a file that cannot be decoded, misses a column or holds a mistyped field; ``reason``
names the file and what is wrong). Unreadable jobs are listed with their reason and left out of every
table and test; the other jobs are reported as usual.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from metaopt.registry import task_for
from metaopt.run_files import RESULT, Run, RunFileError, read_result, read_text


class ReportError(Exception):
    """A user error (missing or empty sweep directory, bad option): one line, exit status 2."""


@dataclass
class JobRecord:
    """One job directory of a sweep, read back.

    ``config`` is the job's configuration flattened to override keys (``optimizer`` for its name,
    ``optimizer.pack_size``, ``problem``, ``problem.dim``, ``seed``, ...), from Hydra's saved config
    (``hydra_config``, the same keys from that file alone) and result.json (which wins where both have
    a key). The problem's identity (``problem_params``, ``identity_params``, ``identity``, ``group``) is
    set by :func:`metaopt.report.identity.assign_identities`, ``arm`` by
    :func:`metaopt.report.arms.assign_arms`.
    """

    path: Path
    sweep: Path
    status: str  # "ok", "failed" or "unreadable"
    reason: str = ""
    run: Run | None = None
    config: dict[str, Any] = field(default_factory=dict)
    overrides: list[str] = field(default_factory=list)
    hydra_config: dict[str, Any] = field(default_factory=dict)
    arm: str = ""
    group: str = ""
    identity: str = ""
    problem_params: dict[str, Any] = field(default_factory=dict)  # every parameter, dotted names
    identity_params: dict[str, Any] = field(default_factory=dict)  # those of the problem's identity
    params_source: str = ""  # result.json, hydra config or none
    defaults_assumed: list[str] = field(default_factory=list)  # parameters taken at their default

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def result(self) -> dict[str, Any]:
        return self.run.result if self.run is not None else {}

    @property
    def rel(self) -> str:
        """Path relative to its sweep directory (what tables show)."""
        try:
            r = self.path.relative_to(self.sweep)
        except ValueError:
            return str(self.path)
        return str(r) if str(r) != "." else self.path.name

    @property
    def block(self) -> tuple[int, int] | None:
        """The pairing key ``(scenario_seed, seed)``: jobs of different arms with the same key faced the
        same enemies with the same optimizer stream."""
        s, ss = self.config.get("seed"), self.config.get("scenario_seed")
        if not isinstance(s, int) or not isinstance(ss, int) or isinstance(s, bool) or isinstance(ss, bool):
            return None
        return (ss, s)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def flat_config(hydra_config: Mapping[str, Any] | None, result: Mapping[str, Any] | None) -> dict[str, Any]:
    """The job's configuration as ``{override key: value}`` (see :class:`JobRecord`)."""
    out: dict[str, Any] = {}
    if hydra_config:
        for k, v in _flatten({k: v for k, v in hydra_config.items() if k != "hydra"}).items():
            # A config group's selection is its name: `optimizer=iwpa`, `problem=paper`.
            out[k[: -len(".name")] if k in ("optimizer.name", "problem.name") else k] = v
    if result:
        for k in ("optimizer", "problem", "seed", "scenario_seed", "constraint_rule"):
            if k in result:
                out[k] = result[k]
        for k, v in (result.get("optimizer_params") or {}).items():
            if k != "constraint_rule":  # a setting of the run, kept once as `constraint_rule`
                out[f"optimizer.{k}"] = v
        for k, v in (result.get("budget") or {}).items():
            out["planner.deadline_s" if k == "deadline_s" else f"budget.{k}"] = v
        params = result.get("problem_params")
        if isinstance(params, Mapping):
            out.update(_flatten(params, "problem."))
    return out


def _yaml(path: Path) -> Any:
    """A Hydra file of the job (absent: ``None``); :class:`RunFileError` when it cannot be decoded."""
    if not path.exists():
        return None
    try:
        return yaml.safe_load(read_text(path))
    except yaml.YAMLError as e:
        raise RunFileError(path, f"is not valid YAML ({str(e).splitlines()[0]})") from None


def _error_line(path: Path) -> str:
    """One line from error.txt: the exception line of a traceback, else the first nonempty line. The
    file is the job's own message, so undecodable bytes are shown replaced rather than refused."""
    try:
        text = path.read_bytes().decode("utf-8", errors="replace")
    except OSError as e:
        return f"{path}: cannot be read ({e.strerror or e})"
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines:
        return "error.txt is empty"
    return lines[-1] if any(ln.startswith("Traceback") for ln in lines) else lines[0]


def find_job_dirs(sweep: Path) -> list[Path]:
    """Every directory below ``sweep`` (itself included) holding result.json or error.txt, sorted with
    job numbers as numbers (2 before 10), so that tables follow the sweep's order."""
    dirs = {p.parent for name in (RESULT, "error.txt") for p in sweep.rglob(name)}
    return sorted(dirs, key=lambda p: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))])


def read_job(path: Path, sweep: Path) -> JobRecord:
    """Read one job directory; never raises for what its files hold (see the module docstring)."""
    job = JobRecord(path, sweep, "ok")
    ov = cfg = hydra_error = None
    try:
        ov = _yaml(path / ".hydra" / "overrides.yaml")
        cfg = _yaml(path / ".hydra" / "config.yaml")
    except RunFileError as e:
        hydra_error = e
    job.overrides = [str(o) for o in ov] if isinstance(ov, list) else []
    cfg = cfg if isinstance(cfg, dict) else None
    job.config = flat_config(cfg, None)  # where the job belongs even when its own files cannot be read
    job.hydra_config = dict(job.config)
    if not (path / RESULT).exists():
        job.status, job.reason = "failed", _error_line(path / "error.txt")
    else:
        try:
            result = read_result(path / RESULT)
            job.run = task_for(result).read_run(path, result)
            job.config = flat_config(cfg, job.run.result)
        except RunFileError as e:
            job.status, job.reason = "unreadable", str(e)
    if hydra_error is not None:
        job.status, job.reason, job.run = "unreadable", str(hydra_error), None
    return job


def read_jobs(sweeps: Sequence[Path], exclude: Sequence[Path] = ()) -> list[JobRecord]:
    """Every job of every sweep directory, each directory once (overlapping arguments). Raises
    :class:`ReportError` for a sweep directory that does not exist or holds no job. Directories inside
    ``exclude`` (the report's own output) are skipped."""
    jobs: list[JobRecord] = []
    seen: set[Path] = set()
    skip = [e.resolve() for e in exclude]
    for sweep in sweeps:
        if not sweep.is_dir():
            raise ReportError(f"sweep directory {sweep} does not exist" if not sweep.exists()
                              else f"sweep directory {sweep} is not a directory")
        dirs = [d for d in find_job_dirs(sweep) if not any(d.resolve().is_relative_to(e) for e in skip)]
        if not dirs:
            raise ReportError(f"sweep directory {sweep} holds no job (no result.json or error.txt below it)")
        for d in dirs:
            r = d.resolve()
            if r not in seen:
                seen.add(r)
                jobs.append(read_job(d, sweep))
    return jobs
