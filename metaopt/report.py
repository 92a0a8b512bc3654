"""``python -m metaopt.report SWEEP_DIR...``: tables, tests of significance and figures from sweeps.

Reads every job directory below the sweep directories (a directory holding ``result.json``, or
``error.txt`` for a job that failed) and writes into the report directory (``SWEEP_DIR/report`` or
``--out``):

- ``tidy.csv``: one row per job (ok or failed), every scalar of ``result.json`` flattened;
- ``summary.csv`` / ``summary.md``: per arm (optimizer configuration) success rate with a Wilson
  interval, medians and interquartile ranges of the mission and t = 0 figures;
- ``pairwise.csv`` / ``pairwise.md``: Wilcoxon signed-rank tests on jobs paired by
  ``(scenario_seed, seed)``, Holm-corrected, with rank-biserial effect sizes; ``friedman.md``;
- ``anytime.csv`` / ``anytime.md``, ``convergence_grid.csv``, ``ecdf.csv``: convergence at t = 0 against
  evaluations and COCO-style runtime ECDFs of the evaluations needed to reach a target gap;
- figures (PNG and SVG, see :mod:`metaopt.report_figures`) and ``report.md`` tying it all together.

The module reads files only: it imports neither Hydra nor the problems' geometry (the figures module
looks up the threat radii of a named scenario for drawing, and does without them if it cannot).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from metaopt import stats

# Order in which the known optimizers appear in tables (others follow alphabetically).
CANONICAL_ORDER = ("wpa", "iwpa", "pso", "ga", "de", "convex")
DEFAULT_TARGETS = (0.1, 0.01, 0.001)


class ReportError(Exception):
    """A user error (missing or empty sweep directory...): reported in one line, exit status 2."""


# --- reading jobs ----------------------------------------------------------------------------------------


@dataclass
class Convergence:
    """The t = 0 plan's best-so-far record: arrays of shape ``(records,)``."""

    evaluations: NDArray[np.float64]
    best_objective: NDArray[np.float64]
    best_violation: NDArray[np.float64]

    def feasible_objective(self) -> NDArray[np.float64]:
        """Best objective where the best point is feasible, ``+inf`` where it is not (Deb's order)."""
        return np.where(self.best_violation == 0, self.best_objective, np.inf)


@dataclass
class Job:
    """One job directory. ``result`` is ``None`` for a failed job (``error`` then says why)."""

    path: Path
    sweep: Path
    result: dict[str, Any] | None
    overrides: list[str]
    config: dict[str, Any] | None
    error: str = ""
    arm: str = ""
    convergence: Convergence | None = None
    lower_bound: float = math.nan  # the t = 0 plan's lower bound, for a convex run that reports one
    values: dict[str, float] = field(default_factory=dict)  # derived metrics, see _derive

    @property
    def ok(self) -> bool:
        return self.result is not None

    @property
    def rel(self) -> str:
        """Path relative to its sweep directory (what tables show)."""
        try:
            r = self.path.relative_to(self.sweep)
        except ValueError:
            return str(self.path)
        return str(r) if str(r) != "." else self.path.name

    def get(self, key: str, default: Any = None) -> Any:
        """A top-level key of result.json, else of the job's config (for failed jobs)."""
        if self.result is not None and key in self.result:
            return self.result[key]
        if self.config is not None and key in self.config:
            return self.config[key]
        return default

    @property
    def optimizer(self) -> str:
        if self.result is not None:
            return str(self.result.get("optimizer", "?"))
        opt = (self.config or {}).get("optimizer")
        if isinstance(opt, dict) and "name" in opt:
            return str(opt["name"])
        for o in self.overrides:
            m = re.match(r"^\+*optimizer=(\S+)$", o)
            if m:
                return m.group(1)
        return "unknown"

    @property
    def block(self) -> tuple[int, int] | None:
        """The pairing key ``(scenario_seed, seed)``."""
        s, ss = self.get("seed"), self.get("scenario_seed")
        if s is None or ss is None:
            return None
        return (int(ss), int(s))


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError):
        return None


def _float(s: str | None) -> float:
    if s is None or s == "":
        return math.nan
    try:
        return float(s)
    except ValueError:
        return math.nan


def read_convergence(path: Path) -> Convergence | None:
    """``convergence.csv`` (iteration, evaluations, best_objective, best_violation) or ``None``."""
    if not path.is_file():
        return None
    ev, ob, vi = [], [], []
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            ev.append(_float(row.get("evaluations")))
            ob.append(_float(row.get("best_objective")))
            vi.append(_float(row.get("best_violation")))
    if not ev:
        return None
    e = np.asarray(ev)
    keep = ~np.isnan(e)
    # Sorting by evaluations keeps the step interpolation valid if records were ever written unsorted.
    order = np.argsort(e[keep], kind="stable")
    return Convergence(e[keep][order], np.asarray(ob)[keep][order], np.asarray(vi)[keep][order])


def read_plans(path: Path) -> list[dict[str, str]]:
    """Rows of ``plans.csv`` as dicts of strings (empty when the file is absent)."""
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _first_plan_lower_bound(path: Path) -> float:
    """The lower bound recorded for the t = 0 plan in plans.csv, ``nan`` when there is none."""
    if not path.is_file():
        return math.nan
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if "lower_bound" not in (reader.fieldnames or []):
            return math.nan
        t0 = None
        for row in reader:
            t = _float(row.get("t"))
            if t0 is None:
                t0 = t
            if t != t0:
                break
            lb = _float(row.get("lower_bound"))
            if math.isfinite(lb):
                return lb
    return math.nan


def _error_message(path: Path) -> str:
    """One line from error.txt: the exception line of a traceback, else the first nonempty line."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError as e:
        return f"unreadable error.txt ({e})"
    if not lines:
        return "error.txt is empty"
    if any(ln.startswith("Traceback") for ln in lines):
        return lines[-1]
    return lines[0]


def find_job_dirs(sweep: Path) -> list[Path]:
    """Every directory below ``sweep`` (itself included) holding result.json or error.txt, sorted."""
    dirs = {p.parent for name in ("result.json", "error.txt") for p in sweep.rglob(name)}
    # A job number sorts numerically (2 before 10) so tables follow the sweep's order.
    return sorted(dirs, key=lambda p: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))])


def load_job(path: Path, sweep: Path) -> Job:
    """Read one job directory. A job without a readable result.json is a failed job."""
    hydra_dir = path / ".hydra"
    ov = _read_yaml(hydra_dir / "overrides.yaml")
    overrides = [str(o) for o in ov] if isinstance(ov, list) else []
    cfg = _read_yaml(hydra_dir / "config.yaml")
    config = cfg if isinstance(cfg, dict) else None
    result, error = None, ""
    rj = path / "result.json"
    if rj.is_file():
        try:
            loaded = json.loads(rj.read_text())
            if isinstance(loaded, dict):
                result = loaded
            else:
                error = "result.json is not a JSON object"
        except (OSError, json.JSONDecodeError) as e:
            error = f"unreadable result.json ({e})"
    elif (path / "error.txt").is_file():
        error = _error_message(path / "error.txt")
    else:
        error = "no result.json"
    job = Job(path, sweep, result, overrides, config, error)
    if job.ok:
        job.convergence = read_convergence(path / "convergence.csv")
        lb = _float(str(result.get("lower_bound"))) if result.get("lower_bound") is not None else math.nan
        job.lower_bound = lb if math.isfinite(lb) else _first_plan_lower_bound(path / "plans.csv")
        _derive(job)
    return job


def load_jobs(sweeps: Sequence[Path], exclude: Path | None = None) -> list[Job]:
    """Every job of every sweep directory. Raises :class:`ReportError` for a directory that does not
    exist or holds no job. Directories reached twice (overlapping arguments) are read once."""
    jobs: list[Job] = []
    seen: set[Path] = set()
    for sweep in sweeps:
        if not sweep.is_dir():
            raise ReportError(f"sweep directory {sweep} does not exist")
        dirs = [d for d in find_job_dirs(sweep)
                if exclude is None or not d.resolve().is_relative_to(exclude.resolve())]
        if not dirs:
            raise ReportError(f"sweep directory {sweep} holds no job (no result.json or error.txt below it)")
        for d in dirs:
            r = d.resolve()
            if r in seen:
                continue
            seen.add(r)
            jobs.append(load_job(d, sweep))
    return jobs


# --- derived values and arms -----------------------------------------------------------------------------


def _num(x: Any) -> float:
    """A JSON scalar as a float: ``None`` (JSON's stand-in for inf/nan) and non-numbers give ``nan``."""
    if isinstance(x, bool):
        return float(x)
    if isinstance(x, int | float):
        return float(x)
    return math.nan


def _derive(job: Job) -> None:
    """Metrics common to mission and static jobs, under one name each (``nan`` when not applicable).

    - ``t0_*``: the plan at t = 0 (a mission's first plan, or the static problem's solution);
    - ``t0_objective_rank``: the t = 0 objective with an infeasible plan ranked worst (``+inf``);
    - ``time_to_success_s``: terminal time of a successful mission, ``+inf`` for a mission that was shot
      down or timed out (so that an early death does not look like a fast mission in a rank test);
    - ``evals_per_plan``, ``wall_per_plan_s``: per replan for missions, for the single solve otherwise.
    """
    r = job.result or {}
    v: dict[str, float] = {}
    fp = r.get("first_plan")
    if isinstance(fp, dict):
        feas = fp.get("feasible")
        v["t0_objective"] = _num(fp.get("objective"))
        v["t0_paper_cost"] = _num(fp.get("paper_cost"))
        v["t0_evaluations"] = _num(fp.get("evaluations"))
        v["t0_wall_s"] = _num(fp.get("wall_s"))
    elif "objective" in r:  # a static problem
        feas = r.get("feasible")
        v["t0_objective"] = _num(r.get("objective"))
        v["t0_paper_cost"] = _num(r.get("paper_cost"))
        v["t0_evaluations"] = _num(r.get("evaluations"))
        v["t0_wall_s"] = _num(r.get("wall_s"))
    else:
        feas = None
    v["t0_feasible"] = math.nan if feas is None else float(bool(feas))
    if feas is None:
        v["t0_objective_rank"] = math.nan
    else:
        obj = v.get("t0_objective", math.nan)
        v["t0_objective_rank"] = (obj if math.isfinite(obj) else math.inf) if feas else math.inf
    outcome = r.get("outcome")
    tt = _num(r.get("terminal_time_s"))
    v["terminal_time_s"] = tt
    v["time_to_success_s"] = math.nan if outcome is None else (tt if outcome == "success" else math.inf)
    if "evaluations_per_plan_median" in r:
        v["evals_per_plan"] = _num(r.get("evaluations_per_plan_median"))
        v["wall_per_plan_s"] = _num(r.get("plan_seconds_median"))
    else:
        v["evals_per_plan"] = _num(r.get("evaluations"))
        v["wall_per_plan_s"] = _num(r.get("wall_s"))
    job.values = v


def _fmt_value(x: Any) -> str:
    """A config value as Hydra would print it in an override (``true``, ``null``, ``0.5``)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if x is None:
        return "null"
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return repr(x)
    return str(x)


def _optimizer_params(job: Job) -> dict[str, Any]:
    """The optimizer's parameters (result.json's ``optimizer_params``, else the config's optimizer)."""
    if job.result is not None and isinstance(job.result.get("optimizer_params"), dict):
        p = dict(job.result["optimizer_params"])
    else:
        opt = (job.config or {}).get("optimizer")
        p = {k: v for k, v in opt.items() if k != "name"} if isinstance(opt, dict) else {}
    p.pop("constraint_rule", None)  # a setting of the run, shown with the other settings
    return p


def _settings(job: Job) -> dict[str, Any]:
    """The run's conditions other than the optimizer and the seeds: problem, rule, budget, problem
    options. A key that varies across the jobs splits arms."""
    s: dict[str, Any] = {"problem": job.get("problem"), "constraint_rule": job.get("constraint_rule")}
    budget = job.get("budget")
    if not isinstance(budget, dict) and job.config is not None:
        budget = {**(job.config.get("budget") or {}),
                  "deadline_s": (job.config.get("planner") or {}).get("deadline_s")}
    for k, val in (budget or {}).items():
        s[f"budget.{k}"] = val
    prob = (job.config or {}).get("problem")
    if isinstance(prob, dict):
        for k, val in prob.items():
            if k != "name":
                s[f"problem.{k}"] = val
    return s


@dataclass
class Arm:
    """An optimizer configuration: what the tables compare."""

    label: str
    optimizer: str
    params: dict[str, Any]
    condition: str = ""  # the varying run settings (budget, problem...) shared by comparable arms
    jobs: list[Job] = field(default_factory=list)
    failed: list[Job] = field(default_factory=list)

    @property
    def flags(self) -> tuple[Any, Any]:
        """``(step_phase, direction_phase)`` for the ablation, ``None`` where the optimizer has none."""
        return (self.params.get("step_phase"), self.params.get("direction_phase"))

    def values(self, metric: str) -> NDArray[np.float64]:
        """The metric over this arm's ok jobs, shape ``(jobs,)`` (``nan`` where not applicable)."""
        return np.array([j.values.get(metric, math.nan) for j in self.jobs], dtype=float)


def _arm_sort_key(optimizer: str, label: str) -> tuple[int, str, str]:
    i = CANONICAL_ORDER.index(optimizer) if optimizer in CANONICAL_ORDER else len(CANONICAL_ORDER)
    return (i, optimizer, label)


def assign_arms(jobs: Sequence[Job]) -> list[Arm]:
    """Group jobs into arms and set ``job.arm``; arms in canonical optimizer order.

    An arm is an optimizer together with the values of its parameters that vary among that optimizer's
    jobs (``iwpa[step_phase=false,direction_phase=true]``), and of the run settings (problem, budget,
    constraint rule, problem options) that vary across all jobs (``wpa[budget.max_evaluations=1000]``).
    Failed jobs are labelled the same way from their config where possible. The settings part is the
    arm's ``condition``: only arms under the same condition are compared by the tests.
    """
    ok = [j for j in jobs if j.ok]
    by_opt: dict[str, list[Job]] = {}
    for j in ok:
        by_opt.setdefault(j.optimizer, []).append(j)
    varying_params: dict[str, list[str]] = {}
    for name, js in by_opt.items():
        keys: list[str] = []
        for p in (_optimizer_params(j) for j in js):
            keys.extend(k for k in p if k not in keys)
        varying_params[name] = [k for k in keys
                                if len({_fmt_value(_optimizer_params(j).get(k)) for j in js}) > 1]
    set_keys: list[str] = []
    for s in (_settings(j) for j in ok):
        set_keys.extend(k for k in s if k not in set_keys)
    varying_settings = [k for k in set_keys if len({_fmt_value(_settings(j).get(k)) for j in ok}) > 1]

    arms: dict[str, Arm] = {}
    for j in jobs:
        name = j.optimizer
        p, s = _optimizer_params(j), _settings(j)
        parts = [f"{k}={_fmt_value(p.get(k)) if k in p else '?'}" for k in varying_params.get(name, [])]
        cond = [f"{k}={_fmt_value(s.get(k)) if k in s else '?'}" for k in varying_settings]
        parts += cond
        label = f"{name}[{','.join(parts)}]" if parts else name
        j.arm = label
        arm = arms.setdefault(label, Arm(label, name, p, ",".join(cond)))
        (arm.jobs if j.ok else arm.failed).append(j)
    return sorted(arms.values(), key=lambda a: _arm_sort_key(a.optimizer, a.label))


# --- tidy table ------------------------------------------------------------------------------------------


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts to ``a_b`` keys, scalars only (lists such as ``x`` are left out)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "_"))
        elif v is None or isinstance(v, bool | int | float | str):
            out[key] = v
    return out


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "")
    return v


def tidy_rows(jobs: Sequence[Job]) -> list[dict[str, Any]]:
    """One dict per job: identification first, then every scalar of result.json flattened, then the
    derived metrics (prefixed ``derived_``). Failed jobs carry what their config tells."""
    rows = []
    for j in jobs:
        p = _optimizer_params(j)
        row: dict[str, Any] = {
            "sweep": str(j.sweep), "job": j.rel, "status": "ok" if j.ok else "failed", "arm": j.arm,
            "optimizer": j.optimizer, "step_phase": p.get("step_phase"),
            "direction_phase": p.get("direction_phase"), "seed": j.get("seed"),
            "scenario_seed": j.get("scenario_seed"), "overrides": " ".join(j.overrides), "error": j.error,
        }
        if j.result is not None:
            for k, v in flatten(j.result).items():
                row.setdefault(k, v)
            row["t0_lower_bound"] = j.lower_bound
            for k, v in j.values.items():
                row[f"derived_{k}"] = v
        rows.append(row)
    return rows


def write_csv(path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> None:
    """Rows of dicts to CSV; the columns are the union of keys in first-seen order unless given."""
    if columns is None:
        cols: list[str] = []
        for r in rows:
            cols.extend(k for k in r if k not in cols)
        columns = cols
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in columns])


# --- formatting ------------------------------------------------------------------------------------------


def fmt(x: Any, sig: int = 4) -> str:
    """A number for a markdown table: ``n/a`` for missing, ``inf``, integers as such, otherwise ``sig``
    significant digits (trailing zeros dropped) without an exponent unless the magnitude calls for one."""
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int | np.integer):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    if mag >= 7 or mag < -4:
        return f"{x:.{sig - 1}e}"
    if x.is_integer():
        return str(int(x))
    # Trailing zeros carry no information in a table and make the cells harder to scan.
    text = f"{x:.{max(0, sig - 1 - mag)}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def fmt_p(p: float) -> str:
    """A p-value: ``n/a`` when undefined, three significant digits otherwise."""
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.3g}"


def fmt_miq(m: float, q1: float, q3: float) -> str:
    """``median [q25, q75]``, or ``n/a``."""
    if math.isnan(m):
        return "n/a"
    return f"{fmt(m)} [{fmt(q1)}, {fmt(q3)}]"


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub-flavoured markdown table (cells converted with ``str``, pipes escaped)."""
    esc = lambda c: str(c).replace("|", "\\|")
    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# --- summary ---------------------------------------------------------------------------------------------


def _miq(values: NDArray[np.float64], keep: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None = None
         ) -> tuple[float, float, float, int]:
    v = values[~np.isnan(values)]
    if keep is not None:
        v = v[keep(v)]
    m, q1, q3 = stats.median_iqr(v)
    return m, q1, q3, int(v.size)


def summarize(arms: Sequence[Arm], confidence: float = 0.95) -> list[dict[str, Any]]:
    """One dict per arm: counts, success rate with its Wilson interval, and ``median``/``q25``/``q75``
    of terminal time (all missions), time to success (successful missions), minimum threat clearance
    (jobs that report one), turn violations, t = 0 paper cost and objective (feasible plans only; the
    infeasible ones are counted), evaluations and wall time per replan (each job's median over its
    replans, then across jobs). Failed jobs are counted but are not missions: they are not in any rate.
    """
    rows = []
    finite = lambda v: np.isfinite(v)
    for a in arms:
        outcomes = Counter(str(j.result.get("outcome")) for j in a.jobs
                           if j.result is not None and j.result.get("outcome") is not None)
        n_mis = sum(outcomes.values())
        k = outcomes.get("success", 0)
        lo, hi = stats.wilson_interval(k, n_mis, confidence)
        t0f = a.values("t0_feasible")
        n_t0 = int(np.sum(~np.isnan(t0f)))
        k_t0 = int(np.nansum(t0f))
        flo, fhi = stats.wilson_interval(k_t0, n_t0, confidence)
        row: dict[str, Any] = {
            "arm": a.label, "optimizer": a.optimizer, "step_phase": a.flags[0],
            "direction_phase": a.flags[1], "jobs_ok": len(a.jobs), "jobs_failed": len(a.failed),
            "missions": n_mis, "success": k, "shot_down": outcomes.get("shot_down", 0),
            "timeout": outcomes.get("timeout", 0),
            "success_rate": k / n_mis if n_mis else math.nan, "success_ci_low": lo, "success_ci_high": hi,
        }
        feas_t0 = np.array([j.values.get("t0_feasible") == 1.0 for j in a.jobs], dtype=bool)
        series = {
            "terminal_time_s": (a.values("terminal_time_s"), None),
            "time_to_success_s": (a.values("time_to_success_s"), finite),
            "min_threat_clearance_m": (np.array([_num(j.result.get("min_threat_clearance_m"))
                                                 for j in a.jobs if j.result is not None]), None),
            "turn_violations": (np.array([_num(j.result.get("turn_violations"))
                                          for j in a.jobs if j.result is not None]), None),
            "t0_paper_cost": (np.where(feas_t0, a.values("t0_paper_cost"), np.nan), finite),
            "t0_objective": (np.where(feas_t0, a.values("t0_objective"), np.nan), finite),
            "evals_per_plan": (a.values("evals_per_plan"), None),
            "wall_per_plan_s": (a.values("wall_per_plan_s"), None),
        }
        for name, (vals, keep) in series.items():
            m, q1, q3, n = _miq(vals, keep)
            row.update({f"{name}_median": m, f"{name}_q25": q1, f"{name}_q75": q3, f"{name}_n": n})
        tv = series["turn_violations"][0]
        row["jobs_with_turn_violations"] = int(np.sum(tv[~np.isnan(tv)] > 0))
        row.update({"t0_plans": n_t0, "t0_feasible": k_t0, "t0_infeasible": n_t0 - k_t0,
                    "t0_feasible_rate": k_t0 / n_t0 if n_t0 else math.nan,
                    "t0_feasible_ci_low": flo, "t0_feasible_ci_high": fhi})
        rows.append(row)
    return rows


def _rate(k: int, n: int, lo: float, hi: float) -> str:
    if n == 0:
        return "n/a"
    return f"{k}/{n} = {fmt(k / n, 3)} [{fmt(lo, 3)}, {fmt(hi, 3)}]"


def summary_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a markdown table with a legend."""
    header = ["arm", "jobs ok / failed", "success [Wilson 95%]", "terminal time s", "time to success s",
              "min threat clearance m", "turn violations", "t=0 paper cost (feasible)", "t=0 infeasible",
              "evaluations / replan", "wall s / replan"]
    body = []
    for r in rows:
        def m(k: str, r: dict[str, Any] = r) -> str:
            return fmt_miq(r[f"{k}_median"], r[f"{k}_q25"], r[f"{k}_q75"])

        body.append([
            f"`{r['arm']}`", f"{r['jobs_ok']} / {r['jobs_failed']}",
            _rate(r["success"], r["missions"], r["success_ci_low"], r["success_ci_high"]),
            m("terminal_time_s"), m("time_to_success_s"), m("min_threat_clearance_m"),
            m("turn_violations"), m("t0_paper_cost"),
            f"{r['t0_infeasible']}/{r['t0_plans']}" if r["t0_plans"] else "n/a",
            m("evals_per_plan"), m("wall_per_plan_s"),
        ])
    legend = (
        "\nCells are median [25th, 75th percentile] over the arm's jobs (linear interpolation between "
        "order statistics). Success: missions that reached the target, with the Wilson score interval; "
        "failed jobs (crashes) are not missions and are not counted in it. Terminal time is over all "
        "missions (a shot-down mission ends early); time to success over successful missions only. "
        "The t = 0 paper cost is over feasible first plans; infeasible ones are counted apart. "
        "Evaluations and wall time per replan: each job's median over its replans, then across jobs "
        "(for a static problem: its single solve).\n"
    )
    return md_table(header, body) + legend


# --- pairwise and Friedman tests -------------------------------------------------------------------------


@dataclass(frozen=True)
class Metric:
    """A per-job number compared across arms; smaller is better."""

    name: str
    description: str


METRICS = (
    Metric("time_to_success_s", "terminal time of successful missions; shot down or timed out = worst"),
    Metric("terminal_time_s", "terminal time as recorded (shot-down missions end early: lower is not "
                              "better unless every mission succeeds)"),
    Metric("t0_objective_rank", "objective of the plan at t = 0; infeasible plan = worst"),
)


def block_values(arm: Arm, metric: str) -> dict[tuple[int, int], float]:
    """``{(scenario_seed, seed): value}`` of the arm's jobs (missing values left out). A second job in
    the same block (overlapping sweeps) is ignored: the first, in path order, is kept."""
    out: dict[tuple[int, int], float] = {}
    for j in arm.jobs:
        b = j.block
        v = j.values.get(metric, math.nan)
        if b is None or math.isnan(v) or b in out:
            continue
        out[b] = v
    return out


def duplicate_blocks(arms: Sequence[Arm]) -> list[str]:
    """Messages for arms with more than one job on the same ``(scenario_seed, seed)``."""
    msgs = []
    for a in arms:
        c = Counter(j.block for j in a.jobs if j.block is not None)
        dup = sorted(b for b, n in c.items() if n > 1)
        if dup:
            msgs.append(f"{a.label}: {len(dup)} (scenario_seed, seed) pairs have several jobs; the first "
                        f"(in path order) is used, e.g. {dup[0]}")
    return msgs


def conditions(arms: Sequence[Arm]) -> dict[str, list[Arm]]:
    """Arms grouped by condition (``""`` when every job ran under the same settings), in arm order."""
    out: dict[str, list[Arm]] = {}
    for a in arms:
        out.setdefault(a.condition, []).append(a)
    return out


def pairwise_tests(arms: Sequence[Arm], metrics: Sequence[Metric] = METRICS) -> list[dict[str, Any]]:
    """Wilcoxon signed-rank test for every pair of arms under the same condition and every metric, on
    the blocks both arms have.

    Holm's correction is applied within each metric and condition over its defined tests. ``effect_r``
    is the matched-pairs rank-biserial correlation of ``A - B`` (negative: A lower, i.e. better).
    Metrics no arm has a value for are skipped.
    """
    rows: list[dict[str, Any]] = []
    for cond, carms in conditions(arms).items():
        rows.extend(_pairwise_condition(carms, cond, metrics))
    return rows


def _pairwise_condition(arms: Sequence[Arm], cond: str, metrics: Sequence[Metric]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for met in metrics:
        per_arm = [block_values(a, met.name) for a in arms]
        if not any(per_arm):
            continue
        mrows = []
        for i in range(len(arms)):
            for k in range(i + 1, len(arms)):
                common = sorted(set(per_arm[i]) & set(per_arm[k]))
                x = np.array([per_arm[i][b] for b in common])
                y = np.array([per_arm[k][b] for b in common])
                t = stats.wilcoxon_paired(x, y)
                if t.defined:
                    better = arms[i].label if t.effect < 0 else arms[k].label if t.effect > 0 else "tie"
                else:
                    better = ""
                mrows.append({
                    "metric": met.name, "condition": cond, "arm_a": arms[i].label, "arm_b": arms[k].label,
                    "pairing": "scenario_seed+seed", "n_pairs": t.n_pairs, "n_nonzero": t.n_nonzero,
                    "median_a": stats.quantile(x, 0.5), "median_b": stats.quantile(y, 0.5),
                    "median_diff": t.median_diff, "statistic": t.statistic, "p": t.pvalue,
                    "effect_r": t.effect, "lower": better, "note": t.note,
                })
        adj = stats.holm([r["p"] for r in mrows])
        for r, pa in zip(mrows, adj, strict=True):
            r["p_holm"] = float(pa)
            r["significant_0.05"] = bool(pa < 0.05) if not math.isnan(pa) else None
        rows.extend(mrows)
    return rows


def pairing_statement(arms: Sequence[Arm]) -> str:
    """Which pairing the tests use and how much of it the data offer."""
    blocks = {j.block for a in arms for j in a.jobs if j.block is not None}
    ss = {b[0] for b in blocks}
    sd = {b[1] for b in blocks}
    return (f"Pairing: jobs matched on (scenario_seed, seed): {len(blocks)} distinct pairs over "
            f"{len(ss)} scenario seed(s) and {len(sd)} optimizer seed(s). Each row says how many pairs "
            f"both arms have (`n`) and how many of them differ (`nonzero`, those the test uses).")


def pairwise_markdown(rows: Sequence[dict[str, Any]], arms: Sequence[Arm]) -> str:
    """The pairwise tests as one markdown table per metric, with the method stated."""
    out = [pairing_statement(arms), "",
           "Two-sided Wilcoxon signed-rank test (scipy.stats.wilcoxon, zero differences dropped, exact "
           "null distribution for small samples without ties, else normal approximation); p-values "
           "Holm-corrected within each metric; effect r = matched-pairs rank-biserial correlation of "
           "(A - B), in [-1, 1], negative when A tends to be lower (better). `n/a`: fewer than 2 pairs "
           "or no nonzero difference.", ""]
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    if len(conds) > 1:
        out += ["Arms ran under different settings; only arms under the same setting are compared.", ""]
    for met, cond in ((m, c) for c in conds for m in METRICS):
        mrows = [r for r in rows if r["metric"] == met.name and r["condition"] == cond]
        if not mrows:
            continue
        out += [f"### {met.name}" + (f" ({cond})" if cond else ""), "", met.description + ".", ""]
        out.append(md_table(
            ["A", "B", "n", "nonzero", "median A", "median B", "median A-B", "W", "p", "p (Holm)", "r",
             "lower"],
            [[f"`{r['arm_a']}`", f"`{r['arm_b']}`", r["n_pairs"], r["n_nonzero"], fmt(r["median_a"]),
              fmt(r["median_b"]), fmt(r["median_diff"]), fmt(r["statistic"]), fmt_p(r["p"]),
              fmt_p(r["p_holm"]), fmt(r["effect_r"], 3),
              (f"`{r['lower']}`" if r["lower"] not in ("", "tie") else r["lower"] or r["note"] or "n/a")]
             for r in mrows]))
    return "\n".join(out) + "\n"


def friedman_tests(arms: Sequence[Arm], metrics: Sequence[Metric] = METRICS) -> list[dict[str, Any]]:
    """Friedman test per metric and condition over the arms that have the metric, on the blocks where
    every such arm has a value. Each dict: metric, condition, arms, blocks, statistic, p, mean ranks,
    note, dropped arms."""
    out = []
    for cond, carms in conditions(arms).items():
        out.extend(_friedman_condition(carms, cond, metrics))
    return out


def _friedman_condition(arms: Sequence[Arm], cond: str, metrics: Sequence[Metric]) -> list[dict[str, Any]]:
    out = []
    for met in metrics:
        per_arm = [block_values(a, met.name) for a in arms]
        used = [i for i, pa in enumerate(per_arm) if pa]
        if not used:
            continue
        dropped = [arms[i].label for i in range(len(arms)) if i not in used]
        common = sorted(set.intersection(*(set(per_arm[i]) for i in used)))
        mat = np.array([[per_arm[i][b] for i in used] for b in common], dtype=float).reshape(-1, len(used))
        res = stats.friedman(mat)
        out.append({"metric": met.name, "condition": cond, "arms": [arms[i].label for i in used],
                    "blocks": len(common), "statistic": res.statistic, "p": res.pvalue,
                    "mean_ranks": res.mean_ranks.tolist(), "note": res.note, "dropped": dropped})
    return out


def friedman_markdown(results: Sequence[dict[str, Any]], arms: Sequence[Arm]) -> str:
    """Friedman tests and average ranks as markdown."""
    out = [pairing_statement(arms), "",
           "Friedman test (scipy.stats.friedmanchisquare, chi-square approximation) over all arms, on "
           "the (scenario_seed, seed) blocks where every arm has a value. Ranks within a block: 1 = "
           "lowest (best), ties averaged, worst outcomes (infeasible, not achieved) tied last.", ""]
    for r in results:
        desc = next(m.description for m in METRICS if m.name == r["metric"])
        out += [f"### {r['metric']}" + (f" ({r['condition']})" if r["condition"] else ""), "", desc + ".", ""]
        line = (f"{len(r['arms'])} arms, {r['blocks']} complete blocks: chi2 = {fmt(r['statistic'])}, "
                f"p = {fmt_p(r['p'])}")
        if r["note"]:
            line += f" (test n/a: {r['note']})"
        out += [line + ".", ""]
        if r["dropped"]:
            out += [f"Arms without this metric, left out: {', '.join(r['dropped'])}.", ""]
        order = np.argsort(np.asarray(r["mean_ranks"], dtype=float), kind="stable")
        out.append(md_table(["arm", "average rank"],
                            [[f"`{r['arms'][i]}`", fmt(r["mean_ranks"][i], 3)] for i in order]))
    return "\n".join(out) + "\n"


# --- anytime performance at t = 0 ------------------------------------------------------------------------


@dataclass
class Reference:
    """The value gaps are measured against, per problem name, and where it came from."""

    value: float
    source: str  # "--lower-bound", "convex lower bound", "best feasible observed"
    is_lower_bound: bool


def references(jobs: Sequence[Job], lower_bound: float | None) -> dict[str, Reference]:
    """Gap reference of every problem: ``--lower-bound`` if given, else the largest (tightest) lower
    bound a convex run reported for that problem's t = 0 plan, else the best feasible objective any job
    reached there (not a bound: gaps are then relative to the best known)."""
    out: dict[str, Reference] = {}
    problems = sorted({str(j.get("problem")) for j in jobs if j.ok})
    for prob in problems:
        pj = [j for j in jobs if j.ok and str(j.get("problem")) == prob]
        if lower_bound is not None:
            out[prob] = Reference(float(lower_bound), "--lower-bound", True)
            continue
        lbs = [j.lower_bound for j in pj if math.isfinite(j.lower_bound)]
        if lbs:
            out[prob] = Reference(max(lbs), f"convex lower bound (largest of {len(lbs)} run(s))", True)
            continue
        best = math.inf
        for j in pj:
            if j.convergence is not None:
                fo = j.convergence.feasible_objective()
                if fo.size:
                    best = min(best, float(np.min(fo)))
            o = j.values.get("t0_objective_rank", math.nan)
            if math.isfinite(o):
                best = min(best, o)
        if math.isfinite(best):
            out[prob] = Reference(best, "best feasible objective observed (no lower bound available)", False)
        else:
            out[prob] = Reference(math.nan, "no feasible point in any job and no lower bound: gaps are "
                                  "undefined and no run reaches any target", False)
    return out


def gap(objective: NDArray[np.float64] | float, ref: float) -> NDArray[np.float64]:
    """Relative gap ``(objective - ref) / |ref|`` (absolute difference when ``ref == 0``)."""
    den = abs(ref) if ref != 0 else 1.0
    return (np.asarray(objective, dtype=float) - ref) / den


def runtime_to_target(conv: Convergence, ref: float, target: float) -> float:
    """Evaluations at the first record whose best point is feasible with gap <= ``target``; ``inf``
    when the run never got there."""
    if not math.isfinite(ref):
        return math.inf
    with np.errstate(invalid="ignore"):
        g = gap(conv.feasible_objective(), ref)
    hit = np.flatnonzero(g <= target)
    return float(conv.evaluations[hit[0]]) if hit.size else math.inf


def evaluation_grid(jobs: Sequence[Job], points: int = 120) -> NDArray[np.float64]:
    """Common log-spaced evaluation grid, shape ``(points,)``, from the earliest first record to the
    largest final record over the jobs' t = 0 convergence."""
    firsts = [float(j.convergence.evaluations[0]) for j in jobs if j.convergence is not None]
    lasts = [float(j.convergence.evaluations[-1]) for j in jobs if j.convergence is not None]
    if not firsts:
        return np.array([])
    lo, hi = max(1.0, min(firsts)), max(1.0, max(lasts))
    if hi <= lo:
        return np.array([lo])
    return np.unique(np.geomspace(lo, hi, points))


@dataclass
class Anytime:
    """Everything computed about the t = 0 plan's convergence."""

    grid: NDArray[np.float64]
    targets: tuple[float, ...]
    refs: dict[str, Reference]
    curves: dict[str, dict[str, NDArray[np.float64]]]        # arm -> median/q25/q75/feasible, (grid,)
    ecdf: dict[str, dict[float, NDArray[np.float64]]]        # arm -> target -> fraction, (grid,)
    runtimes: dict[str, dict[float, NDArray[np.float64]]]    # arm -> target -> (runs,) evaluations
    spent: dict[str, NDArray[np.float64]]                    # arm -> (runs,) final evaluations


def arm_curves(arm: Arm, grid: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """Median and interquartile band of the best feasible objective across the arm's runs on ``grid``.

    Each run is step-interpolated (its best so far holds until its next record, and after its last);
    before its first feasible point a run counts as ``+inf`` (worse than any feasible value), so the
    median is ``inf`` while more than half of the runs have no feasible point. Arrays of shape
    ``(grid,)``: ``median``, ``q25``, ``q75``, ``feasible`` (fraction of runs feasible), and ``runs``.
    """
    ys = []
    for j in arm.jobs:
        if j.convergence is None:
            continue
        y = stats.step_interp(j.convergence.evaluations, j.convergence.feasible_objective(), grid)
        ys.append(np.where(np.isnan(y), np.inf, y))
    if not ys:
        nan = np.full(grid.shape, np.nan)
        return {"median": nan, "q25": nan, "q75": nan, "feasible": nan, "runs": np.zeros(grid.shape)}
    Y = np.array(ys)
    q = lambda p: np.array([stats.quantile(Y[:, i], p) for i in range(Y.shape[1])])
    return {"median": q(0.5), "q25": q(0.25), "q75": q(0.75), "feasible": np.isfinite(Y).mean(axis=0),
            "runs": np.full(grid.shape, float(len(ys)))}


def anytime(arms: Sequence[Arm], targets: Sequence[float], lower_bound: float | None) -> Anytime:
    """Convergence curves and runtime ECDFs of every arm (see :func:`arm_curves`, :func:`references`)."""
    jobs = [j for a in arms for j in a.jobs]
    grid = evaluation_grid(jobs)
    refs = references(jobs, lower_bound)
    curves, ecdf, runtimes, spent = {}, {}, {}, {}
    for a in arms:
        runs = [j for j in a.jobs if j.convergence is not None]
        if not runs:
            continue
        curves[a.label] = arm_curves(a, grid)
        runtimes[a.label] = {}
        ecdf[a.label] = {}
        for t in targets:
            rt = np.array([runtime_to_target(j.convergence, refs[str(j.get("problem"))].value, t)
                           for j in runs if j.convergence is not None])
            runtimes[a.label][t] = rt
            ecdf[a.label][t] = stats.runtime_ecdf(rt, grid)
        spent[a.label] = np.array([float(j.convergence.evaluations[-1]) for j in runs
                                   if j.convergence is not None])
    return Anytime(grid, tuple(targets), refs, curves, ecdf, runtimes, spent)


def anytime_rows(at: Anytime) -> list[dict[str, Any]]:
    """Per arm and target: runs, how many reached it, median evaluations to it (of those that did), and
    COCO's average runtime aRT = evaluations spent by all runs (to the target, or in full when missed)
    divided by the number of runs that reached it."""
    rows = []
    for arm, per_t in at.runtimes.items():
        for t, rt in per_t.items():
            reached = np.isfinite(rt)
            k = int(reached.sum())
            spent = np.where(reached, rt, at.spent[arm])
            rows.append({"arm": arm, "target_gap": t, "runs": int(rt.size), "reached": k,
                         "fraction": k / rt.size if rt.size else math.nan,
                         "median_evaluations_reached": stats.quantile(rt[reached], 0.5) if k else math.nan,
                         "aRT": float(spent.sum()) / k if k else math.inf})
    return rows


def reference_statement(at: Anytime) -> str:
    """One line per problem saying what the gap is measured against."""
    lines = []
    for prob, r in at.refs.items():
        if math.isnan(r.value):
            lines.append(f"- `{prob}`: {r.source}.")
            continue
        kind = "" if r.is_lower_bound else (" NOTE: this is not a lower bound; gaps are relative to the "
                                           "best solution found by any job, which has gap 0 by definition")
        if r.value == 0:
            kind += " The reference is 0: the gap is the absolute difference."
        lines.append(f"- `{prob}`: reference {fmt(r.value, 10)} from the {r.source}.{kind}")
    return "Gap = (best feasible objective - reference) / |reference|, at the plan for t = 0.\n\n" + \
        "\n".join(lines) + "\n"


def anytime_markdown(at: Anytime) -> str:
    """Runtime-to-target table and how the reference was chosen."""
    rows = anytime_rows(at)
    body = [[f"`{r['arm']}`", fmt(r["target_gap"], 3), f"{r['reached']}/{r['runs']}",
             fmt(r["median_evaluations_reached"]), fmt(r["aRT"])] for r in rows]
    return (reference_statement(at) + "\n" +
            md_table(["arm", "target gap", "reached", "median evaluations (reached)", "aRT"], body) +
            "\naRT (COCO's average runtime): evaluations spent by all runs, up to the target or in full "
            "when they missed it, divided by the number of runs that reached it; inf when none did.\n")


def anytime_tables(at: Anytime) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Long-format rows of the convergence curves and of the ECDFs (one row per arm and grid point)."""
    conv, ecdf = [], []
    for arm, c in at.curves.items():
        for i, e in enumerate(at.grid):
            conv.append({"arm": arm, "evaluations": float(e), "median": c["median"][i],
                         "q25": c["q25"][i], "q75": c["q75"][i], "feasible_fraction": c["feasible"][i],
                         "runs": int(c["runs"][i])})
    for arm, per_t in at.ecdf.items():
        for t, f in per_t.items():
            for i, e in enumerate(at.grid):
                ecdf.append({"arm": arm, "target_gap": t, "evaluations": float(e), "fraction": f[i]})
    return conv, ecdf


# --- the report ------------------------------------------------------------------------------------------


def _machines(jobs: Sequence[Job]) -> list[str]:
    ms = Counter()
    for j in jobs:
        m = j.get("machine")
        if isinstance(m, dict):
            ms[", ".join(f"{k} {v}" for k, v in m.items())] += 1
    return [f"{m} ({n} jobs)" for m, n in ms.most_common()]


def build_report(sweeps: Sequence[Path], out: Path, target_gap: float = 0.01,
                 seed_for_figures: int | None = None, lower_bound: float | None = None,
                 figures: bool = True, echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Read the sweeps, write every table and figure and ``report.md`` into ``out``.

    Returns a dict with the jobs, arms and computed tables (for tests and callers). Raises
    :class:`ReportError` when a sweep directory does not exist or holds no job.
    """
    jobs = load_jobs(sweeps, exclude=out)
    n_ok = sum(j.ok for j in jobs)
    n_failed = len(jobs) - n_ok
    echo(f"metaopt.report: {len(jobs)} jobs in {', '.join(map(str, sweeps))}: {n_ok} ok, {n_failed} failed")
    for j in jobs:
        if not j.ok:
            echo(f"  failed: {j.path}: {j.error}")
    out.mkdir(parents=True, exist_ok=True)
    arms = assign_arms(jobs)
    warnings = duplicate_blocks(arms)

    write_csv(out / "tidy.csv", tidy_rows(jobs))
    echo(f"  wrote {out / 'tidy.csv'}")
    ok_arms = [a for a in arms if a.jobs]
    summary = summarize(arms)
    write_csv(out / "summary.csv", summary)
    (out / "summary.md").write_text(summary_markdown(summary))
    pw = pairwise_tests(ok_arms)
    write_csv(out / "pairwise.csv", pw)
    (out / "pairwise.md").write_text(pairwise_markdown(pw, ok_arms))
    fr = friedman_tests(ok_arms)
    (out / "friedman.md").write_text(friedman_markdown(fr, ok_arms))
    echo(f"  wrote summary, pairwise ({len(pw)} tests) and Friedman tables")

    targets = tuple(sorted({*DEFAULT_TARGETS, float(target_gap)}, reverse=True))
    at = anytime(ok_arms, targets, lower_bound)
    write_csv(out / "anytime.csv", anytime_rows(at))
    conv_rows, ecdf_rows = anytime_tables(at)
    write_csv(out / "convergence_grid.csv", conv_rows)
    write_csv(out / "ecdf.csv", ecdf_rows)
    (out / "anytime.md").write_text(anytime_markdown(at))
    for prob, r in at.refs.items():
        echo(f"  gap reference for {prob}: {fmt(r.value, 10)} ({r.source})")
        if r.is_lower_bound:
            # A feasible objective below a lower bound means the bound (or the objective) is wrong.
            tol = 1e-9 * max(1.0, abs(r.value))
            below = [j for a in ok_arms for j in a.jobs if str(j.get("problem")) == prob
                     and j.values.get("t0_objective_rank", math.inf) < r.value - tol]
            if below:
                warnings.append(f"{len(below)} job(s) of {prob} have a feasible t = 0 objective below the "
                                f"reference {fmt(r.value, 10)} ({r.source}), e.g. {below[0].path}")

    figs: list[tuple[str, str]] = []
    if figures and ok_arms:
        from metaopt import report_figures

        if seed_for_figures is not None and not any(
                j.block is not None and j.block[1] == seed_for_figures for a in ok_arms for j in a.jobs):
            warnings.append(f"no job has seed {seed_for_figures}: the per-seed figures are left out")
        figs = report_figures.all_figures(ok_arms, at, out, seed_for_figures, target_gap)
        echo(f"  wrote {len(figs)} figures (PNG and SVG)")

    for msg in warnings:
        echo(f"  warning: {msg}")
    text = render_report_md(sweeps, jobs, summary, pw, fr, at, figs, ok_arms, target_gap, warnings)
    (out / "report.md").write_text(text)
    echo(f"  wrote {out / 'report.md'}")
    return {"jobs": jobs, "arms": arms, "summary": summary, "pairwise": pw, "friedman": fr,
            "anytime": at, "figures": figs, "warnings": warnings}


def render_report_md(sweeps: Sequence[Path], jobs: Sequence[Job], summary: Sequence[dict[str, Any]],
                     pw: Sequence[dict[str, Any]], fr: Sequence[dict[str, Any]], at: Anytime,
                     figs: Sequence[tuple[str, str]], arms: Sequence[Arm], target_gap: float,
                     warnings: Sequence[str] = ()) -> str:
    """``report.md``: provenance, the tables, and the figures linked by relative path."""
    n_ok = sum(j.ok for j in jobs)
    failed = [j for j in jobs if not j.ok]
    lines = ["# metaopt report", ""]
    lines.append(f"Sweep directories: {', '.join(f'`{s}`' for s in sweeps)}; {len(jobs)} jobs: "
                 f"{n_ok} ok, {len(failed)} failed.")
    for s in sweeps:
        js = [j for j in jobs if j.sweep == s]
        lines.append(f"- `{s}`: {sum(j.ok for j in js)} ok, {sum(not j.ok for j in js)} failed")
    ms = _machines(jobs)
    if ms:
        lines += ["", "Machines (from result.json): " + "; ".join(ms) + "."]
    if warnings:
        lines += ["", "Warnings:", ""] + [f"- {w}" for w in warnings]
    if failed:
        lines += ["", "## Failed jobs", "",
                  md_table(["job", "overrides", "error"],
                           [[f"`{j.path}`", f"`{' '.join(j.overrides)}`" if j.overrides else "", j.error]
                            for j in failed])]
    lines += ["", "## Summary per arm", "", summary_markdown(summary),
              "## Pairwise tests", "", pairwise_markdown(pw, arms),
              "## Friedman tests", "", friedman_markdown(fr, arms),
              "## Anytime performance at t = 0", "",
              f"Main target gap: {fmt(target_gap, 3)} (all targets: "
              f"{', '.join(fmt(t, 3) for t in at.targets)}).", "", anytime_markdown(at)]
    if figs:
        lines += ["## Figures", ""]
        for title, name in figs:
            svg = Path(name).with_suffix(".svg").name
            lines += [f"### {title}", "", f"![{title}]({name}) ([SVG]({svg}))", ""]
    lines += ["## Files", "", "tidy.csv (one row per job), summary.csv/.md, pairwise.csv/.md, friedman.md, "
              "anytime.csv/.md, convergence_grid.csv, ecdf.csv.", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (2 for a user error, 1 when no job succeeded)."""
    ap = argparse.ArgumentParser(prog="python -m metaopt.report",
                                 description="Tables, tests and figures from metaopt sweep directories.")
    ap.add_argument("sweeps", nargs="+", type=Path, metavar="SWEEP_DIR")
    ap.add_argument("--out", type=Path, default=None, help="report directory (default: FIRST_SWEEP/report)")
    ap.add_argument("--target-gap", type=float, default=0.01,
                    help="main target gap for the anytime table and figures (default 0.01)")
    ap.add_argument("--seed-for-figures", type=int, default=None,
                    help="optimizer seed of the mission and convergence figures (default: the smallest)")
    ap.add_argument("--lower-bound", type=float, default=None,
                    help="lower bound of the t = 0 objective (default: from convex runs, else best found)")
    ap.add_argument("--no-figures", action="store_true", help="tables only")
    args = ap.parse_args(argv)
    if not args.target_gap > 0:
        print(f"metaopt.report: error: --target-gap={args.target_gap}: must be positive", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else args.sweeps[0] / "report"
    try:
        res = build_report(args.sweeps, out, args.target_gap, args.seed_for_figures, args.lower_bound,
                           figures=not args.no_figures)
    except ReportError as e:
        print(f"metaopt.report: error: {e}", file=sys.stderr)
        return 2
    if not any(j.ok for j in res["jobs"]):
        print("metaopt.report: no job succeeded; the report lists the failures", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
