"""Tidy tables (pandas): one row per job, one row per replan, one row per arm; CSV and markdown output.

- :func:`job_table` (``tidy.csv``): identification (sweep, job, status, reason, group, arm, the arm's
  factors, seeds, overrides), the problem's identity (``problem``, a ``problem.NAME`` column per
  parameter, ``problem_identity``, where the parameters came from), every other scalar of result.json
  flattened (``first_plan_objective``), the t = 0 lower bound where a run recorded one, and the metrics
  of :mod:`metaopt.report.metrics`;
- the tables a task adds (:meth:`metaopt.task.Task.report_tables`, e.g. the mission's ``replans.csv``);
- :func:`summary_table` (``summary.csv``): per arm of each group, job counts, rates with Wilson
  intervals (binary metrics) and median / quartiles / count (continuous metrics).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from metaopt import stats
from metaopt.registry import task_class, task_for
from metaopt.report.arms import Arm
from metaopt.report.jobs import JobRecord
from metaopt.report.labels import fmt_value
from metaopt.report.metrics import Metric, derive, kind_of, metrics_of

ID_COLUMNS = ("sweep", "job", "status", "reason", "group", "problem_identity", "arm")
ARM_KEY = ["group", "arm"]  # an arm is a label within a group


# --- formatting -----------------------------------------------------------------------------------------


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


def fmt_rate(k: int, n: int, lo: float, hi: float) -> str:
    """``k/n = rate [low, high]``, or ``n/a`` without trials."""
    if not n:
        return "n/a"
    return f"{k}/{n} = {fmt(k / n, 3)} [{fmt(lo, 3)}, {fmt(hi, 3)}]"


def markdown(df: pd.DataFrame) -> str:
    """A GitHub markdown table of preformatted cells (pandas' ``to_markdown``; cells kept as written)."""
    esc = df.astype(str).replace({r"\|": r"\\|"}, regex=True)
    return esc.to_markdown(index=False, disable_numparse=True) + "\n"


def write_csv(df: pd.DataFrame, path: Path) -> None:
    """A table as CSV: infinities as ``inf``, missing values as empty cells, booleans as true/false."""
    out = df.copy()
    for c in out.columns:
        if out[c].dtype == float:
            # Counts in a column with gaps (failed jobs) become floats in pandas; write them as counts.
            v = out[c].dropna().to_numpy()
            if v.size and np.isfinite(v).all() and np.all(v == np.round(v)) and np.abs(v).max() < 2**53:
                out[c] = out[c].astype("Int64")
        elif out[c].dtype == bool:
            out[c] = out[c].map({True: "true", False: "false"})
        elif out[c].dtype == object:
            out[c] = out[c].map(lambda v: "true" if v is True else "false" if v is False else v)
    out.to_csv(path, index=False, na_rep="")


# --- one row per job ------------------------------------------------------------------------------------


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts to ``a_b`` keys, scalars only (lists such as ``x`` are left out)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "_"))
        elif v is None or isinstance(v, bool | int | float | str):
            out[key] = v
    return out


def t0_lower_bound(job: JobRecord) -> float:
    """The lower bound a run recorded for what its convergence.csv follows (a static run's
    ``lower_bound``, a mission's first replan's: :meth:`metaopt.task.Task.convergence_bound`), ``nan``
    when there is none."""
    if job.run is None:
        return math.nan
    return task_for(job.result).convergence_bound(job.run)


def job_table(jobs: Sequence[JobRecord], factors: Sequence[str]) -> pd.DataFrame:
    """``tidy.csv``: one row per job (ok, failed or unreadable), see the module docstring."""
    params: list[str] = []
    for j in jobs:
        params.extend(k for k in j.problem_params if k not in params)
    rows = []
    for j in jobs:
        row: dict[str, Any] = {"sweep": str(j.sweep), "job": j.rel, "status": j.status, "reason": j.reason,
                               "group": j.group, "problem_identity": j.identity, "arm": j.arm}
        for k in ("optimizer", *factors):
            row[k] = j.config.get(k)
        row["problem"] = j.config.get("problem")
        for k in params:
            v = j.problem_params.get(k)
            row[f"problem.{k}"] = fmt_value(v) if isinstance(v, list) else v
        row["problem_params_source"] = j.params_source
        row["problem_defaults_assumed"] = ",".join(j.defaults_assumed)
        for k in ("seed", "scenario_seed"):
            row[k] = j.config.get(k)
        row["overrides"] = " ".join(j.overrides)
        if j.ok:
            row["kind"] = kind_of(j.result)
            for k, v in flatten({k: v for k, v in j.result.items() if k != "problem_params"}).items():
                row.setdefault(k, v)
            row["t0_lower_bound"] = t0_lower_bound(j)
            row.update(derive(j.result))
        rows.append(row)
    return pd.DataFrame(rows)


def task_tables(jobs: Sequence[JobRecord]) -> dict[str, pd.DataFrame]:
    """The tables the jobs' tasks add to the report (``{file name: table}``), each from its own ok jobs."""
    by_task: dict[str, list[JobRecord]] = {}
    for j in jobs:
        if j.ok:
            by_task.setdefault(kind_of(j.result), []).append(j)
    out: dict[str, pd.DataFrame] = {}
    for kind, mine in by_task.items():
        out.update(task_class(kind).report_tables(mine))
    return out


# --- one row per arm ------------------------------------------------------------------------------------


def arm_kind(arm: Arm) -> str:
    """The name of the arm's task, from its ok jobs (``static`` when it has none)."""
    return kind_of(arm.jobs[0].result) if arm.jobs else "static"


def values(arm: Arm, metric: str) -> np.ndarray:
    """The metric over the arm's ok jobs, shape ``(jobs,)`` (``nan`` where not applicable)."""
    return np.array([derive(j.result).get(metric, math.nan) for j in arm.jobs], dtype=float)


def _quartiles(metric: Metric) -> dict[str, Any]:
    """Aggregations of a continuous metric: median and quartiles tolerating ``+inf`` (pandas'
    quantiles give ``nan`` next to an infinity, see metaopt.stats.quantile), and the count."""

    def keep(v: pd.Series) -> np.ndarray:
        x = v.to_numpy(float)
        x = x[~np.isnan(x)]
        return x[np.isfinite(x)] if metric.finite_only else x

    return {"median": lambda v: stats.quantile(keep(v), 0.5), "q25": lambda v: stats.quantile(keep(v), 0.25),
            "q75": lambda v: stats.quantile(keep(v), 0.75), "n": lambda v: int(keep(v).size)}


def summary_table(tidy: pd.DataFrame, arms: Sequence[Arm], factors: Sequence[str],
                  confidence: float = 0.95) -> pd.DataFrame:
    """``summary.csv``: one row per arm, in arm order (see the module docstring), by group-bys of the
    tidy table on (group, arm); failed and unreadable jobs are counted but are in no rate or median."""
    index = pd.MultiIndex.from_tuples([(a.group, a.label) for a in arms], names=ARM_KEY)
    counts = tidy.groupby(ARM_KEY)["status"].value_counts().unstack(fill_value=0)
    counts = counts.reindex(index=index, columns=["ok", "failed", "unreadable"], fill_value=0)
    out = pd.DataFrame({"group": [a.group for a in arms], "arm": [a.label for a in arms],
                        "kind": [arm_kind(a) for a in arms]}, index=index)
    for k in factors:
        out[k] = [a.factors.get(k) for a in arms]
    out["jobs_ok"], out["jobs_failed"], out["jobs_unreadable"] = (counts["ok"], counts["failed"],
                                                                  counts["unreadable"])
    ok = tidy[tidy["status"] == "ok"]
    for kind in _kinds(out):
        rows = ok[ok["kind"] == kind] if "kind" in ok else ok.iloc[:0]
        if rows.empty:
            continue
        g = rows.groupby(ARM_KEY, sort=False)
        for field, known in task_class(kind).categories.items():
            counts = g[field].value_counts().unstack(fill_value=0)
            for o in (*known, *sorted(set(counts.columns) - set(known))):
                out.loc[counts.index, f"{field}_{o}"] = counts[o] if o in counts else 0
        for m in metrics_of(kind):
            if m.kind == "binary":
                k, n = g[m.name].sum(min_count=0), g[m.name].count()
                ci = [stats.wilson_interval(int(k[a]), int(n[a]), confidence) for a in k.index]
                out.loc[k.index, f"{m.name}_k"] = k.astype(int)
                out.loc[k.index, f"{m.name}_n"] = n
                out.loc[k.index, f"{m.name}_rate"] = (k / n).where(n > 0)
                out.loc[k.index, f"{m.name}_ci_low"] = [lo for lo, _ in ci]
                out.loc[k.index, f"{m.name}_ci_high"] = [hi for _, hi in ci]
            else:
                agg = g[m.name].agg(**_quartiles(m))
                for stat in agg.columns:
                    out.loc[agg.index, f"{m.name}_{stat}"] = agg[stat]
    # Arms without an ok job (or columns no arm had) read as no trials, not as missing columns.
    for kind in _kinds(out):
        for m in metrics_of(kind):
            binary = ("k", "n", "rate", "ci_low", "ci_high")
            for st in binary if m.kind == "binary" else ("median", "q25", "q75", "n"):
                col = f"{m.name}_{st}"
                if col not in out:
                    out[col] = math.nan
                if st in ("k", "n"):
                    out[col] = out[col].fillna(0).astype(int)
    counted = tuple(f"{f}_" for kind in _kinds(out) for f in task_class(kind).categories)
    for col in [c for c in out.columns if counted and c.startswith(counted)]:
        out[col] = out[col].fillna(0).astype(int)
    return out.reset_index(drop=True)


def summary_rows(summary: pd.DataFrame, group: str) -> pd.DataFrame:
    """The summary's rows of one group, indexed by arm label."""
    return summary[summary["group"] == group].set_index("arm")


def _kinds(table: pd.DataFrame) -> list[str]:
    """The task names of a table's ``kind`` column, in order of first appearance."""
    return list(dict.fromkeys(table["kind"])) if "kind" in table and len(table) else []


def summary_markdown(summary: pd.DataFrame) -> str:
    """The summary as one markdown table per problem type, with a legend."""
    out = []
    for kind in _kinds(summary):
        rows = summary[summary["kind"] == kind]
        metrics = metrics_of(kind)
        cells = []
        for _, r in rows.iterrows():
            c = {"arm": f"`{r['arm']}`"}
            if summary["group"].nunique() > 1:
                c["group"] = str(r["group"])
            c["jobs ok / failed / unreadable"] = (f"{r['jobs_ok']} / {r['jobs_failed']} / "
                                                  f"{r['jobs_unreadable']}")
            for m in metrics:
                if m.kind == "binary":
                    c[f"{m.label} [Wilson 95%]"] = fmt_rate(int(r[f"{m.name}_k"]), int(r[f"{m.name}_n"]),
                                                            r[f"{m.name}_ci_low"], r[f"{m.name}_ci_high"])
                else:
                    c[m.label] = fmt_miq(r[f"{m.name}_median"], r[f"{m.name}_q25"], r[f"{m.name}_q75"])
            cells.append(c)
        title = task_class(kind).title or f"Task {kind}"
        out += [f"### {title}", "", markdown(pd.DataFrame(cells))]
        out += [legend(metrics), ""]
    return "\n".join(out)


def legend(metrics: Iterable[Metric]) -> str:
    """What the cells of a summary table are."""
    parts = [f"`{m.label}`: {m.description}" + (" (median over the finite values)" if m.finite_only else "")
             for m in metrics]
    return ("Cells are median [25th, 75th percentile] over the arm's ok jobs (linear interpolation between "
            "order statistics), or k/n = rate [Wilson score 95 % interval] for yes/no metrics; failed and "
            "unreadable jobs are counted apart and are in no cell. " + "; ".join(parts) + ".")
