"""Reports of sweeps: ``python -m metaopt.report SWEEP_DIR...`` or, from Python, :func:`load`.

The package reads job directories through :mod:`metaopt.run_files` and knows no particular study: runs
are compared only within one problem identity (a group), the arms are what the sweep varies apart from
the problem (or ``--arm-by``), the metrics follow the problem type. Its modules, in
the order a report is made:

- :mod:`~metaopt.report.jobs`: job directories found and read (ok, failed, unreadable with the reason);
- :mod:`~metaopt.report.identity`: each job's problem identity (its name and parameters): the groups;
- :mod:`~metaopt.report.arms`: the factors that define an arm, and the arms of each group
  (:mod:`~metaopt.report.labels`: labels as text and as file names);
- :mod:`~metaopt.report.metrics`: the per-job numbers of missions and of static problems;
- :mod:`~metaopt.report.tables`: tidy tables (pandas): per job, per replan, per arm;
- :mod:`~metaopt.report.significance`: Wilcoxon, McNemar, Friedman with average ranks, Holm;
- :mod:`~metaopt.report.anytime`: convergence curves, runtimes to targets, ECDFs, aRT;
- :mod:`~metaopt.report.across`: what is said across problems (ranks, Friedman, ECDFs), explicitly;
- :mod:`~metaopt.report.figures`: the report's figures;
- :mod:`~metaopt.report.ioh`: the IOHprofiler export (``--ioh``);
- :mod:`~metaopt.report.build`: all of it into a report directory; :mod:`~metaopt.report.cli`: the CLI.

>>> import metaopt.report
>>> df = metaopt.report.load("sweeps/compare")   # one row per job, as tidy.csv
>>> df[df.status == "ok"].groupby(["group", "arm"])["success"].mean()
"""

from metaopt.report.build import Report, build_report, load
from metaopt.report.cli import main
from metaopt.report.jobs import ReportError

__all__ = ["Report", "ReportError", "build_report", "load", "main"]
