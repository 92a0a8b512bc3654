"""The report of one or more sweeps: read the jobs, form the arms, compute every table, test and figure,
and write them with ``report.md`` into the report directory.

Files written: ``tidy.csv`` (one row per job), the tables of the jobs' tasks (a mission's
``replans.csv``: one row per replan), ``summary.csv`` /
``summary.md`` (one row per arm), ``pairwise.csv``, ``friedman.csv``, ``ranks.csv`` and
``significance.md`` (tests; ``friedman.md`` and ``pairwise.md`` hold its two parts), ``anytime.csv`` /
``anytime.md``, ``convergence_grid.csv``, ``ecdf.csv`` (convergence), the figures of
:mod:`metaopt.report.figures`, and ``report.md`` tying it all together.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from metaopt.report import anytime as anytime_mod
from metaopt.report import arms as arms_mod
from metaopt.report import significance, tables
from metaopt.report.anytime import DEFAULT_TARGETS, Anytime
from metaopt.report.arms import Arm
from metaopt.report.jobs import JobRecord, read_jobs
from metaopt.report.tables import fmt, markdown


@dataclass
class Report:
    """Everything a report computed (what :func:`build_report` returns)."""

    jobs: list[JobRecord]
    arms: list[Arm]
    factors: list[str]
    tidy: pd.DataFrame
    summary: pd.DataFrame
    pairwise: pd.DataFrame
    friedman: pd.DataFrame
    ranks: pd.DataFrame
    anytime: list[Anytime]
    figures: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    ioh_left_out: list[tuple[JobRecord, str]] = field(default_factory=list)

    @property
    def groups(self) -> dict[str, list[Arm]]:
        return arms_mod.groups(self.arms)

    def arm(self, label: str) -> Arm:
        return next(a for a in self.arms if a.label == label)


def _machines(jobs: Sequence[JobRecord]) -> list[str]:
    ms: Counter[str] = Counter()
    for j in jobs:
        m = j.result.get("machine")
        if isinstance(m, dict):
            ms[", ".join(f"{k} {v}" for k, v in m.items())] += 1
    return [f"{m} ({n} jobs)" for m, n in ms.most_common()]


def _below_bound(rep: Report) -> list[str]:
    """A feasible objective below a lower bound means the bound (or the objective) is wrong."""
    out = []
    for at in rep.anytime:
        r = at.ref
        if not r.is_bound:
            continue
        tol = 1e-9 * max(1.0, abs(r.value))
        below = [j for a in rep.groups[at.group] for j in a.jobs
                 if j.run is not None and j.run.convergence is not None
                 and float(j.run.convergence.feasible_objective().min()) < r.value - tol]
        if below:
            out.append(f"{len(below)} job(s) of {at.group} have a feasible objective below the reference "
                       f"{fmt(r.value, 10)} ({r.source}), e.g. {below[0].path}")
    return out


def build_report(sweeps: Sequence[Path], out: Path, target_gap: float = 0.01,
                 seed_for_figures: int | None = None, lower_bound: float | None = None,
                 figures: bool = True, arm_by: Sequence[str] | None = None, ioh: Path | None = None,
                 echo: Callable[[str], None] = print) -> Report:
    """Read the sweeps, write every table and figure and ``report.md`` into ``out`` (and the
    IOHprofiler export into ``ioh``). Raises :class:`~metaopt.report.jobs.ReportError` when a sweep
    directory does not exist or holds no job, or for an ``arm_by`` key no job has."""
    jobs = read_jobs(sweeps, exclude=[p for p in (out, ioh) if p is not None])
    arms, factors = arms_mod.assign_arms(jobs, sweeps, arm_by)
    status = Counter(j.status for j in jobs)
    echo(f"metaopt.report: {len(jobs)} jobs in {', '.join(map(str, sweeps))}: {status['ok']} ok, "
         f"{status['failed']} failed, {status['unreadable']} unreadable")
    for j in jobs:
        if not j.ok:
            echo(f"  {j.status}: {j.path}: {j.reason}")
    out.mkdir(parents=True, exist_ok=True)
    groups = arms_mod.groups(arms)

    tidy = tables.job_table(jobs, factors)
    tables.write_csv(tidy, out / "tidy.csv")
    extra = tables.task_tables(jobs)  # the tasks' own tables (a mission's replans.csv)
    for name, df in extra.items():
        tables.write_csv(df, out / name)
    summary = tables.summary_table(tidy, arms, factors)
    tables.write_csv(summary, out / "summary.csv")
    (out / "summary.md").write_text(tables.summary_markdown(summary), encoding="utf-8")
    pw = significance.pairwise_tests(groups)
    fr, ranks = significance.friedman_tests(groups)
    for df, name in ((pw, "pairwise.csv"), (fr, "friedman.csv"), (ranks, "ranks.csv")):
        tables.write_csv(df, out / name)
    for name, parts in (("significance.md", ("friedman", "pairwise")), ("friedman.md", ("friedman",)),
                        ("pairwise.md", ("pairwise",))):
        text = significance.significance_markdown(pw, fr, ranks, groups, parts)
        (out / name).write_text(text, encoding="utf-8")
    own = "".join(f", {name.removesuffix('.csv')} ({len(df)})" for name, df in extra.items())
    echo(f"  wrote tidy ({len(tidy)} jobs){own}, summary ({len(summary)} arms), "
         f"{len(pw)} pairwise and {len(fr)} Friedman tests")

    targets = tuple(sorted({*DEFAULT_TARGETS, float(target_gap)}, reverse=True))
    ats = anytime_mod.anytimes(groups, targets, lower_bound)
    at_table = anytime_mod.anytime_table(ats)
    tables.write_csv(at_table, out / "anytime.csv")
    conv_rows, ecdf_rows = anytime_mod.curve_tables(ats)
    tables.write_csv(conv_rows, out / "convergence_grid.csv")
    tables.write_csv(ecdf_rows, out / "ecdf.csv")
    (out / "anytime.md").write_text(anytime_mod.anytime_markdown(ats, at_table), encoding="utf-8")
    for at in ats:
        echo(f"  gap reference for {at.group}: {fmt(at.ref.value, 10)} ({at.ref.source})")

    rep = Report(jobs, arms, factors, tidy, summary, pw, fr, ranks, ats)
    rep.warnings = significance.duplicate_blocks(arms) + _below_bound(rep)
    if figures and groups:
        from metaopt.report import figures as figures_mod

        if seed_for_figures is not None and not any(
                j.block is not None and j.block[1] == seed_for_figures for a in arms for j in a.jobs):
            rep.warnings.append(f"no job has seed {seed_for_figures}: the per-seed figures are left out")
        rep.figures = figures_mod.all_figures(groups, ats, summary, out, seed_for_figures, target_gap)
        echo(f"  wrote {len(rep.figures)} figures (PNG and SVG)")
    if ioh is not None:
        from metaopt.report.ioh import write_ioh

        written, rep.ioh_left_out = write_ioh(groups, ioh)
        echo(f"  wrote the IOHprofiler export into {ioh}: {len(written)} arm(s), "
             f"{len(rep.ioh_left_out)} run(s) left out")
        for j, why in rep.ioh_left_out:
            echo(f"    left out of the export: {j.path}: {why}")
    for msg in rep.warnings:
        echo(f"  warning: {msg}")
    (out / "report.md").write_text(render(rep, sweeps, target_gap, at_table), encoding="utf-8")
    echo(f"  wrote {out / 'report.md'}")
    return rep


def render(rep: Report, sweeps: Sequence[Path], target_gap: float, at_table: pd.DataFrame) -> str:
    """``report.md``: provenance, the tables, and the figures linked by relative path."""
    jobs = rep.jobs
    status = Counter(j.status for j in jobs)
    lines = ["# metaopt report", "",
             f"Sweep directories: {', '.join(f'`{s}`' for s in sweeps)}; {len(jobs)} jobs: "
             f"{status['ok']} ok, "
             f"{status['failed']} failed, {status['unreadable']} unreadable."]
    for s in sweeps:
        c = Counter(j.status for j in jobs if j.sweep == s)
        lines.append(f"- `{s}`: {c['ok']} ok, {c['failed']} failed, {c['unreadable']} unreadable")
    lines += ["", "Arms are defined by " + (", ".join(f"`{k}`" for k in rep.factors) if rep.factors
                                           else "nothing that varies (one arm per problem)") +
              "; jobs are paired across arms by (scenario_seed, seed)."]
    ms = _machines(jobs)
    if ms:
        lines += ["", "Machines (from result.json): " + "; ".join(ms) + "."]
    if rep.warnings:
        lines += ["", "Warnings:", ""] + [f"- {w}" for w in rep.warnings]
    bad = [j for j in jobs if not j.ok]
    if bad:
        lines += ["", "## Jobs not reported", "",
                  "Failed jobs (error.txt) and jobs whose files cannot be used are left out of every table "
                  "below.", "",
                  markdown(pd.DataFrame({"job": [f"`{j.path}`" for j in bad],
                                         "status": [j.status for j in bad],
                                         "reason": [j.reason for j in bad]}))]
    if rep.ioh_left_out:
        lines += ["", f"IOHprofiler export: {len(rep.ioh_left_out)} run(s) left out (no feasible point or no "
                  "record), so IOHanalyzer's rates count only the exported runs.", ""]
    lines += ["", "## Summary per arm", "", tables.summary_markdown(rep.summary),
              "## Tests of significance", "",
              significance.significance_markdown(rep.pairwise, rep.friedman, rep.ranks, rep.groups),
              "## Anytime performance", "",
              f"Main target gap: {fmt(target_gap, 3)} (all targets: "
              f"{', '.join(fmt(t, 3) for t in rep.anytime[0].targets) if rep.anytime else 'none'}).", "",
              anytime_mod.anytime_markdown(rep.anytime, at_table)]
    if rep.figures:
        lines += ["## Figures", ""]
        for title, name in rep.figures:
            svg = Path(name).with_suffix(".svg").name
            lines += [f"### {title}", "", f"![{title}]({name}) ([SVG]({svg}))", ""]
    lines += ["## Files", "", "tidy.csv (one row per job), "
              + "".join(f"{name} (the {kind} task's), " for name, kind in _task_files(rep.jobs))
              + "summary.csv/.md "
              "(one row per arm), pairwise.csv, friedman.csv, ranks.csv, significance.md (= friedman.md + "
              "pairwise.md), anytime.csv/.md, "
              "convergence_grid.csv, ecdf.csv.", ""]
    return "\n".join(lines)


def _task_files(jobs: Sequence[JobRecord]) -> list[tuple[str, str]]:
    """``(file name, task name)`` of the tables the jobs' tasks add."""
    out = []
    for kind in dict.fromkeys(tables.kind_of(j.result) for j in jobs if j.ok):
        out += [(name, kind) for name in tables.task_class(kind).report_tables([])]
    return out


def load(sweep_dir: Path | str | Sequence[Path | str], arm_by: Sequence[str] | None = None) -> pd.DataFrame:
    """The tidy table of one or more sweep directories (one row per job, as ``tidy.csv``), without
    writing anything: for a notebook. ``status`` says which rows are ok jobs."""
    sweeps = [Path(sweep_dir)] if isinstance(sweep_dir, str | Path) else [Path(s) for s in sweep_dir]
    jobs = read_jobs(sweeps)
    _, factors = arms_mod.assign_arms(jobs, sweeps, arm_by)
    return tables.job_table(jobs, factors)
