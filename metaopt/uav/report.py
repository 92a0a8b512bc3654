"""The mission's tables in a report (``replans.csv``), through the mission task's hook
:meth:`metaopt.task.Task.report_tables`; its figures are in :mod:`metaopt.uav.report_figures`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from metaopt.report.jobs import JobRecord


def replan_table(jobs: Sequence[JobRecord]) -> pd.DataFrame:
    """``replans.csv``: one row per replan of every ok mission (plans.csv without the waypoints), with
    ``gap_to_bound`` where the replan has a ``lower_bound`` (paper cost relative to it)."""
    parts = []
    for j in jobs:
        if not j.ok or j.run is None or j.run.plans is None:
            continue
        df = j.run.replans()
        if df.empty:
            continue
        if "lower_bound" in df:
            lb = df["lower_bound"].astype(float)
            with np.errstate(invalid="ignore", divide="ignore"):
                df["gap_to_bound"] = (df["paper_cost"].astype(float) - lb) / lb.abs()
        df.insert(0, "job", j.rel)
        df.insert(0, "sweep", str(j.sweep))
        for i, (k, v) in enumerate((("group", j.group), ("problem_identity", j.identity), ("arm", j.arm),
                                    ("seed", j.config.get("seed")),
                                    ("scenario_seed", j.config.get("scenario_seed")))):
            df.insert(2 + i, k, v)
        parts.append(df)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
