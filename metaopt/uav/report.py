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


def calibration_table(jobs: Sequence[JobRecord], replans: pd.DataFrame | None = None) -> pd.DataFrame:
    """``calibration.csv``: how well the plans' estimated hit probabilities (plans.csv
    ``hit_probability``, the ``risk`` planning model) predict whether the plan would have been hit by the
    true enemies over its horizon (``realised_hit``), per group and arm: a reliability table (bins of
    the prediction; count, mean prediction, observed rate with its Wilson interval) and a row ``all``
    with the Brier score. Replans without both numbers (other planning models, horizons cut by the end of
    the mission) are left out; empty when no replan has both."""
    from metaopt import stats

    df = replan_table(jobs) if replans is None else replans
    if df.empty or not {"hit_probability", "realised_hit"} <= set(df.columns):
        return pd.DataFrame()
    df = df[np.isfinite(df["hit_probability"].astype(float)) & np.isfinite(df["realised_hit"].astype(float))]
    rows = []
    for (group, arm), g in df.groupby(["group", "arm"], sort=False):
        p, y = g["hit_probability"].to_numpy(float), g["realised_hit"].to_numpy(float)
        for r in stats.reliability_table(p, y):
            rows.append({"group": group, "arm": arm, "bin": f"[{r['bin_low']:g}, {r['bin_high']:g})", **r})
        k, n = int(y.sum()), len(y)
        lo, hi = stats.wilson_interval(k, n)
        rows.append({"group": group, "arm": arm, "bin": "all", "bin_low": 0.0, "bin_high": 1.0, "n": n,
                     "mean_predicted": float(p.mean()), "observed": k / n, "observed_ci_low": lo,
                     "observed_ci_high": hi, "brier": stats.brier_score(p, y)})
    return pd.DataFrame(rows)
