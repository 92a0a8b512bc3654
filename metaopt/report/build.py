"""The report of one or more sweeps: read the jobs, form the problem identities and the arms, compute
every table, test and figure, and write them with ``report.md`` into the report directory.

Files written: ``tidy.csv`` (one row per job), the tables of the jobs' tasks (a mission's
``replans.csv``: one row per replan), ``summary.csv`` / ``summary.md`` (one row per arm of each group),
``pairwise.csv``, ``friedman.csv``, ``ranks.csv`` and ``significance.md`` (tests within each group;
``friedman.md`` and ``pairwise.md`` hold its two parts), ``anytime.csv`` / ``anytime.md``,
``convergence_grid.csv``, ``ecdf.csv`` (convergence), ``across_problems.csv``, ``across_ranks.csv``,
``ecdf_across.csv`` and ``across.md`` (the aggregates across problems, :mod:`metaopt.report.across`),
the figures of :mod:`metaopt.report.figures`, and ``report.md`` tying it all together.

A report is written into a temporary folder beside its directory and renamed into place when complete,
so a report that fails leaves nothing half-written; an existing report directory (one holding a
``report.md``) is replaced only then. The IOH export is written the same way.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from metaopt.report import across as across_mod
from metaopt.report import anytime as anytime_mod
from metaopt.report import arms as arms_mod
from metaopt.report import significance, tables
from metaopt.report.anytime import Anytime
from metaopt.report.arms import Arm
from metaopt.report.jobs import JobRecord, ReportError, read_jobs
from metaopt.report.labels import FileNames, shown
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
    across_ranks: list[across_mod.AcrossRanks] = field(default_factory=list)
    across_ecdfs: list[across_mod.AcrossEcdf] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    ioh_left_out: list[tuple[JobRecord, str]] = field(default_factory=list)
    ioh_notes: list[str] = field(default_factory=list)
    file_names: dict[str, str] = field(default_factory=dict)  # labels whose file names were shortened

    @property
    def groups(self) -> dict[str, list[Arm]]:
        return arms_mod.groups(self.arms)

    def arm(self, label: str, group: str | None = None) -> Arm:
        """The arm of that label (in ``group``, where the label is in several groups)."""
        found = [a for a in self.arms if a.label == label and (group is None or a.group == group)]
        if len(found) != 1:
            raise KeyError(f"{len(found)} arms are labelled {label!r}" + (f" in {group}" if group else ""))
        return found[0]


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


def looks_like_report(path: Path) -> bool:
    """``path`` is an empty directory, or a report directory of ours (it holds report.md and no job)."""
    if not path.is_dir():
        return False
    if not any(path.iterdir()):
        return True
    return (path / "report.md").is_file() and not any(
        True for name in ("result.json", "error.txt") for _ in path.rglob(name))


def looks_like_ioh(path: Path) -> bool:
    """``path`` is empty or holds only an IOH export (IOHprofiler_*.json and .dat files)."""
    return path.is_dir() and all(p.is_dir() or (p.name.startswith("IOHprofiler_") and p.suffix in (".json",
                                                                                                    ".dat"))
                                 for p in path.rglob("*"))


@contextmanager
def staged(target: Path) -> Iterator[Path]:
    """A temporary folder beside ``target`` to write into; on success it replaces ``target`` (an
    existing one is moved aside first and removed after), on failure it is removed and ``target`` is
    left as it was."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.replace(target, old / target.name)
    try:
        os.replace(tmp, target)
    except OSError:
        if old is not None:
            os.replace(old / target.name, target)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def build_report(sweeps: Sequence[Path], out: Path, target_gap: float = 0.01,
                 seed_for_figures: int | None = None, lower_bound: float | None = None,
                 figures: bool = True, arm_by: Sequence[str] | None = None, ioh: Path | None = None,
                 echo: Callable[[str], None] = print) -> Report:
    """Read the sweeps, write every table and figure and ``report.md`` into ``out`` (and the
    IOHprofiler export into ``ioh``), each staged (see the module docstring). Raises
    :class:`~metaopt.report.jobs.ReportError` when a sweep directory does not exist or holds no job,
    for an ``arm_by`` key no job has, for a ``lower_bound`` given to a report of several problems, or
    for an ``out`` / ``ioh`` that exists and is not a report / an export (it is not replaced)."""
    out, ioh = Path(out), (Path(ioh) if ioh is not None else None)
    if out.exists() and not looks_like_report(out):
        raise ReportError(f"--out {out}: exists and is not a report (no report.md); choose another "
                          "directory, or remove it")
    if ioh is not None and ioh.exists() and not looks_like_ioh(ioh):
        raise ReportError(f"--ioh {ioh}: exists and holds other files than an IOH export; choose another "
                          "directory, or remove it")
    jobs = read_jobs(sweeps, exclude=[p for p in (out, ioh) if p is not None])
    arms, factors = arms_mod.assign_arms(jobs, sweeps, arm_by)
    groups = arms_mod.groups(arms)
    if lower_bound is not None and len(groups) > 1:
        raise ReportError(f"--lower-bound {lower_bound:g}: one reference for {len(groups)} problems "
                          f"({', '.join(groups)}); report one problem at a time to give its bound")
    status = Counter(j.status for j in jobs)
    echo(f"metaopt.report: {len(jobs)} jobs in {', '.join(map(str, sweeps))}: {status['ok']} ok, "
         f"{status['failed']} failed, {status['unreadable']} unreadable; {len(groups)} problem(s)")
    for j in jobs:
        if not j.ok:
            echo(f"  {j.status}: {j.path}: {j.reason}")
    ioh_inside = ioh is not None and ioh.resolve().is_relative_to(out.resolve())
    with staged(out) as tmp:
        rep = _write(tmp, jobs, arms, factors, groups, target_gap, seed_for_figures, lower_bound, figures,
                     echo)
        if ioh is not None:
            if ioh_inside:
                _export(rep, tmp / ioh.resolve().relative_to(out.resolve()), ioh, echo)
            else:
                with staged(ioh) as tmp_ioh:
                    _export(rep, tmp_ioh, ioh, echo)
        for msg in rep.warnings:
            echo(f"  warning: {msg}")
        (tmp / "report.md").write_text(render(rep, sweeps), encoding="utf-8")
    echo(f"  wrote {out / 'report.md'}")
    return rep


def _export(rep: Report, into: Path, shown: Path, echo: Callable[[str], None]) -> None:
    from metaopt.report.ioh import write_ioh

    ex = write_ioh(rep.groups, into)
    rep.ioh_left_out, rep.ioh_notes = ex.left_out, ex.notes
    rep.file_names.update({f"{lab} (IOH folder)": n for lab, n in ex.shortened.items()})
    echo(f"  wrote the IOHprofiler export into {shown}: {len(ex.written)} file(s) over "
         f"{len(ex.folders)} arm(s), {len(ex.left_out)} run(s) left out")
    for j, why in ex.left_out:
        echo(f"    left out of the export: {j.path}: {why}")
    for n in ex.notes:
        echo(f"    {n}")


def _write(out: Path, jobs: list[JobRecord], arms: list[Arm], factors: list[str],
           groups: dict[str, list[Arm]], target_gap: float, seed_for_figures: int | None,
           lower_bound: float | None, figures: bool, echo: Callable[[str], None]) -> Report:
    """Every table and figure into ``out`` (report.md aside)."""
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
         f"{len(pw)} pairwise and {len(fr)} Friedman tests within problems")

    ats = anytime_mod.anytimes(groups, target_gap, lower_bound)
    at_table = anytime_mod.anytime_table(ats)
    tables.write_csv(at_table, out / "anytime.csv")
    conv_rows, ecdf_rows = anytime_mod.curve_tables(ats)
    tables.write_csv(conv_rows, out / "convergence_grid.csv")
    tables.write_csv(ecdf_rows, out / "ecdf.csv")
    (out / "anytime.md").write_text(anytime_mod.anytime_markdown(ats, at_table), encoding="utf-8")
    for at in ats:
        echo(f"  reference for {at.group}: {fmt(at.ref.value, 10)} ({at.ref.source})")

    rep = Report(jobs, arms, factors, tidy, summary, pw, fr, ranks, ats)
    rep.across_ranks = across_mod.across_ranks(groups)
    rep.across_ecdfs = across_mod.across_ecdfs(groups, ats)
    tests, across_ranks = across_mod.ranks_table(rep.across_ranks)
    tables.write_csv(tests, out / "across_problems.csv")
    tables.write_csv(across_ranks, out / "across_ranks.csv")
    tables.write_csv(across_mod.ecdf_table(rep.across_ecdfs), out / "ecdf_across.csv")
    (out / "across.md").write_text(across_mod.across_markdown(rep.across_ranks, rep.across_ecdfs),
                                   encoding="utf-8")
    if rep.across_ranks:
        echo(f"  aggregated across problems: {len(rep.across_ranks)} rank table(s), "
             f"{len(rep.across_ecdfs)} ECDF(s)")
    rep.warnings = significance.duplicate_blocks(arms) + _below_bound(rep)
    names = FileNames()
    if figures and groups:
        from metaopt.report import figures as figures_mod

        if seed_for_figures is not None and not any(
                j.block is not None and j.block[1] == seed_for_figures for a in arms for j in a.jobs):
            rep.warnings.append(f"no job has seed {seed_for_figures}: the per-seed figures are left out")
        rep.figures = figures_mod.all_figures(groups, ats, summary, out, seed_for_figures, rep.across_ecdfs,
                                              names)
        echo(f"  wrote {len(rep.figures)} figures (PNG and SVG)")
    rep.file_names = names.shortened()
    return rep


def _defaults_note(jobs: Sequence[JobRecord]) -> list[str]:
    """Which jobs' problem identities rest on registered defaults rather than recorded values."""
    assumed = [j for j in jobs if j.defaults_assumed]
    if not assumed:
        return []
    keys = sorted({k for j in assumed for k in j.defaults_assumed})
    return [f"{len(assumed)} job(s) do not record every parameter of their problem (e.g. {assumed[0].path}); "
            f"their registered defaults are assumed for: {', '.join(keys[:8])}"
            + (f" and {len(keys) - 8} more" if len(keys) > 8 else "")]


def render(rep: Report, sweeps: Sequence[Path]) -> str:
    """``report.md``: provenance, the problems, the tables, the aggregates across problems, and the
    figures linked by relative path."""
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
              "; jobs are paired across arms by (scenario_seed, seed), within one problem."]
    lines += ["", "## Problems", "", _problems_text(rep)]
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
    if rep.ioh_left_out or rep.ioh_notes:
        lines += ["", f"IOHprofiler export: {len(rep.ioh_left_out)} run(s) left out (no feasible point or no "
                  "record), so IOHanalyzer's rates count only the exported runs."]
        lines += [f"- {n}" for n in rep.ioh_notes] + [""]
    lines += ["", "## Summary per arm", "", tables.summary_markdown(rep.summary),
              "## Tests of significance", "",
              "Within each problem only.", "",
              significance.significance_markdown(rep.pairwise, rep.friedman, rep.ranks, rep.groups),
              "## Anytime performance", "",
              anytime_mod.anytime_markdown(rep.anytime, anytime_mod.anytime_table(rep.anytime)),
              "## Across problems", "", across_mod.across_markdown(rep.across_ranks, rep.across_ecdfs)]
    if rep.figures:
        lines += ["## Figures", ""]
        for title, name in rep.figures:
            svg = Path(name).with_suffix(".svg").name
            lines += [f"### {title}", "", f"![{title}]({name}) ([SVG]({svg}))", ""]
    long_names = _long_labels(rep)
    if not long_names.empty:
        lines += ["## Long labels", "", "Labels too long (or too alike) for a file name or a figure are "
                  "named there by a readable prefix and a digest:", "", markdown(long_names)]
    lines += ["## Files", "", "tidy.csv (one row per job), "
              + "".join(f"{name} (the {kind} task's), " for name, kind in _task_files(rep.jobs))
              + "summary.csv/.md "
              "(one row per arm), pairwise.csv, friedman.csv, ranks.csv, significance.md (= friedman.md + "
              "pairwise.md), anytime.csv/.md, convergence_grid.csv, ecdf.csv, across_problems.csv, "
              "across_ranks.csv, ecdf_across.csv, across.md.", ""]
    return "\n".join(lines)


def _long_labels(rep: Report) -> pd.DataFrame:
    """Labels shown shortened in figures, or named by a digest in file names, with both forms."""
    rows: dict[str, dict[str, str]] = {}

    def row(lab: str) -> dict[str, str]:
        return rows.setdefault(lab, {"label": f"`{lab}`", "in figures": f"`{shown(lab)}`",
                                     "in file names": ""})

    for lab in [*dict.fromkeys(a.group for a in rep.arms), *dict.fromkeys(a.label for a in rep.arms)]:
        if shown(lab) != lab:
            row(lab)
    for key, name in rep.file_names.items():
        lab = key.removesuffix(" (IOH folder)")
        row(lab)["in file names"] = ", ".join(x for x in (row(lab)["in file names"], f"`{name}`"
                                                      + (" (IOH folder)" if key != lab else "")) if x)
    return pd.DataFrame(list(rows.values()))


def _problems_text(rep: Report) -> str:
    """One row per problem identity: its label, key, jobs, and where its parameters came from."""
    rows = []
    order = list(dict.fromkeys(a.group for a in rep.arms))
    for g in order:
        mine = [j for j in rep.jobs if j.group == g]
        params = mine[0].identity_params
        shown = ", ".join(f"{k}={arms_mod.fmt_value(v)}" for k, v in params.items())
        src = Counter(j.params_source for j in mine)
        rows.append({"group": g, "identity": f"`{mine[0].identity}`", "jobs": str(len(mine)),
                     "parameters": shown if len(shown) <= 300 else shown[:297] + "...",
                     "recorded in": ", ".join(f"{k} ({n})" for k, n in src.most_common())})
    notes = "".join(f"\n{n}\n" for n in _defaults_note(rep.jobs))
    return ("A problem is its name and every parameter (see tidy.csv's `problem.*` columns), settings a "
            "task compares as arms aside; groups below are problems.\n\n" + markdown(pd.DataFrame(rows))
            + notes)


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
