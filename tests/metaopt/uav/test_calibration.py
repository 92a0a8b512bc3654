"""Calibration of predicted hit probabilities: the Brier score, the reliability table, and the mission
report's calibration.csv built from the replans' ``hit_probability`` and ``realised_hit``."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from metaopt import stats
from metaopt.uav.report import calibration_table


def test_brier_score_by_hand():
    assert stats.brier_score([0.0, 1.0], [0, 1]) == 0.0
    assert stats.brier_score([0.5, 0.5], [0, 1]) == 0.25
    assert stats.brier_score([0.2], [1]) == pytest.approx(0.64)
    assert np.isnan(stats.brier_score([], []))


def test_reliability_table_bins_and_counts():
    rows = stats.reliability_table([0.0, 0.0, 0.03, 0.3, 1.0], [0, 1, 0, 1, 1], edges=(0.0, 0.01, 0.5, 1.0))
    assert [(r["bin_low"], r["n"]) for r in rows] == [(0.0, 2), (0.01, 2), (0.5, 1)]  # 1.0 in the last bin
    assert rows[0]["observed"] == 0.5 and rows[1]["mean_predicted"] == pytest.approx(0.165)
    lo, hi = stats.wilson_interval(1, 2)
    assert (rows[0]["observed_ci_low"], rows[0]["observed_ci_high"]) == (lo, hi)


def test_a_calibrated_predictor_is_found_calibrated_and_a_biased_one_is_not():
    rng = np.random.default_rng(5)
    p = rng.uniform(0.0, 0.6, 20_000)
    y = rng.random(p.size) < p
    # 99.9 % intervals: six bins of a calibrated predictor all hold their mean prediction
    inside = [r["observed_ci_low"] <= r["mean_predicted"] <= r["observed_ci_high"]
              for r in stats.reliability_table(p, y, confidence=0.999)]
    assert len(inside) == 6 and all(inside)
    biased = [r["observed_ci_low"] <= r["mean_predicted"] <= r["observed_ci_high"]
              for r in stats.reliability_table(p / 3, y, confidence=0.999)]
    assert not any(biased)
    assert stats.brier_score(p, y) < stats.brier_score(p / 3, y)


def test_the_calibration_table_of_a_report():
    replans = pd.DataFrame({
        "group": ["paper"] * 6, "arm": ["iwpa"] * 3 + ["de"] * 3,
        "hit_probability": [0.0, 0.02, np.nan, 0.5, 0.5, 0.0],
        "realised_hit": [0.0, 1.0, 0.0, 1.0, 0.0, np.nan],
    })
    table = calibration_table([], replans)
    every = table[table["bin"] == "all"].set_index("arm")
    assert every.loc["iwpa", "n"] == 2 and every.loc["de", "n"] == 2  # NaN on either side left out
    assert every.loc["iwpa", "brier"] == pytest.approx((0.0 + 0.98 ** 2) / 2)
    assert every.loc["de", "brier"] == pytest.approx(0.25)
    assert calibration_table([], replans.drop(columns="realised_hit")).empty
