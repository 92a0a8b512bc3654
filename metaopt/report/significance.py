"""Tests of significance between the arms of each group, on jobs paired by ``(scenario_seed, seed)``.

- Every pair of arms: the Wilcoxon signed-rank test for each continuous metric (effect: matched-pairs
  rank-biserial correlation) and McNemar's exact test for each yes/no metric (effect: paired difference
  of rates and the matched-pairs odds ratio), Holm-corrected over the pairs of a metric and group.
- Three or more arms: also the Friedman test of each continuous metric with the arms' average ranks;
  the pairwise Wilcoxon tests are then its post-hoc table.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from metaopt import stats
from metaopt.report.arms import Arm
from metaopt.report.metrics import Metric, derive, metrics_of
from metaopt.report.tables import arm_kind, fmt, fmt_p, markdown


def block_values(arm: Arm, metric: str) -> dict[tuple[int, int], float]:
    """``{(scenario_seed, seed): value}`` of the arm's jobs (missing values left out). A second job in
    the same block (overlapping sweeps) is ignored: the first, in path order, is kept."""
    out: dict[tuple[int, int], float] = {}
    for j in arm.jobs:
        b = j.block
        v = derive(j.result).get(metric, math.nan)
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


def tested(arms: Sequence[Arm]) -> list[Metric]:
    """The tested metrics of the group's problem type."""
    return [m for m in metrics_of(arm_kind(arms[0])) if m.test] if arms else []


def _pair(a: Arm, b: Arm, met: Metric, va: Mapping[Any, float], vb: Mapping[Any, float]) -> dict[str, Any]:
    common = sorted(set(va) & set(vb))
    x = np.array([va[k] for k in common])
    y = np.array([vb[k] for k in common])
    row: dict[str, Any] = {"group": a.group, "metric": met.name, "arm_a": a.label, "arm_b": b.label,
                           "pairing": "scenario_seed+seed", "n_pairs": len(common)}
    if met.kind == "binary":
        t = stats.mcnemar_exact(x, y)
        better = "" if math.isnan(t.pvalue) else (a.label if t.b > t.c else b.label if t.c > t.b else "tie")
        row.update({"test": "mcnemar", "n_used": t.b + t.c, "value_a": t.rate_a, "value_b": t.rate_b,
                    "difference": t.difference, "statistic": float(t.b), "b": t.b, "c": t.c, "p": t.pvalue,
                    "effect": t.odds_ratio, "effect_kind": "odds ratio b/c", "better": better,
                    "note": t.note})
    else:
        t = stats.wilcoxon_paired(x, y)
        better = "" if not t.defined else (a.label if t.effect < 0 else b.label if t.effect > 0 else "tie")
        row.update({"test": "wilcoxon", "n_used": t.n_nonzero, "value_a": stats.quantile(x, 0.5),
                    "value_b": stats.quantile(y, 0.5), "difference": t.median_diff, "statistic": t.statistic,
                    "b": math.nan, "c": math.nan, "p": t.pvalue, "effect": t.effect,
                    "effect_kind": "rank-biserial r", "better": better, "note": t.note})
    return row


def pairwise_tests(groups: Mapping[str, Sequence[Arm]]) -> pd.DataFrame:
    """One row per group, tested metric and pair of arms (see the module docstring); ``p_holm`` is
    Holm's adjustment over the pairs of the same group and metric."""
    rows: list[dict[str, Any]] = []
    for arms in groups.values():
        for met in tested(arms):
            per_arm = [block_values(a, met.name) for a in arms]
            if not any(per_arm):
                continue
            mrows = [_pair(arms[i], arms[k], met, per_arm[i], per_arm[k])
                     for i in range(len(arms)) for k in range(i + 1, len(arms))]
            adj = stats.holm([r["p"] for r in mrows])
            for r, pa in zip(mrows, adj, strict=True):
                r["p_holm"] = float(pa)
                r["significant_0.05"] = bool(pa < 0.05) if not math.isnan(pa) else None
            rows.extend(mrows)
    return pd.DataFrame(rows)


def friedman_tests(groups: Mapping[str, Sequence[Arm]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(tests, ranks)`` for every group of three or more arms and continuous tested metric: the
    Friedman test over the arms that have the metric, on the blocks where each of them has a value, and
    each arm's average rank (1 = lowest = best, ties averaged)."""
    tests, ranks = [], []
    for arms in groups.values():
        if len(arms) < 3:
            continue
        for met in tested(arms):
            if met.kind != "continuous":
                continue
            per_arm = [block_values(a, met.name) for a in arms]
            used = [i for i, pa in enumerate(per_arm) if pa]
            if not used:
                continue
            common = sorted(set.intersection(*(set(per_arm[i]) for i in used)))
            mat = np.array([[per_arm[i][b] for i in used] for b in common],
                           dtype=float).reshape(-1, len(used))
            res = stats.friedman(mat)
            tests.append({"group": arms[0].group, "metric": met.name, "arms": len(used),
                          "blocks": len(common),
                          "statistic": res.statistic, "p": res.pvalue, "note": res.note,
                          "left_out": ", ".join(arms[i].label for i in range(len(arms)) if i not in used)})
            ranks.extend({"group": arms[0].group, "metric": met.name, "arm": arms[i].label,
                          "average_rank": float(r)} for i, r in zip(used, res.mean_ranks, strict=True))
    return pd.DataFrame(tests), pd.DataFrame(ranks)


def pairing_statement(arms: Sequence[Arm]) -> str:
    """Which pairing the tests use and how much of it the data offer."""
    blocks = {j.block for a in arms for j in a.jobs if j.block is not None}
    return (f"Pairing: jobs matched on (scenario_seed, seed): {len(blocks)} distinct pairs over "
            f"{len({b[0] for b in blocks})} scenario seed(s) and {len({b[1] for b in blocks})} optimizer "
            "seed(s). `n`: pairs both arms have; `used`: pairs that differ (Wilcoxon) or are discordant "
            "(McNemar), those the test uses.")


METHOD = (
    "Continuous metrics: two-sided Wilcoxon signed-rank test (scipy.stats.wilcoxon, zero differences "
    "dropped, exact null distribution for small samples without ties, else normal approximation); effect "
    "r = matched-pairs rank-biserial correlation of (A - B), in [-1, 1], negative when A tends to be "
    "lower (better). Yes/no metrics: McNemar's exact test (two-sided binomial test of the discordant pairs, "
    "scipy.stats.binomtest); b = pairs where only A succeeded, c = only B; effect = odds ratio b/c. "
    "p-values are Holm-corrected over the pairs of each metric. `n/a`: fewer than 2 pairs, no nonzero "
    "difference or no discordant pair."
)


def _pairwise_md(rows: pd.DataFrame) -> str:
    cells = pd.DataFrame({
        "A": "`" + rows["arm_a"] + "`", "B": "`" + rows["arm_b"] + "`",
        "n": rows["n_pairs"].astype(int).astype(str), "used": rows["n_used"].astype(int).astype(str),
        "A value": rows["value_a"].map(fmt), "B value": rows["value_b"].map(fmt),
        "A - B": rows["difference"].map(fmt), "statistic": rows["statistic"].map(fmt),
        "p": rows["p"].map(fmt_p), "p (Holm)": rows["p_holm"].map(fmt_p), "effect": rows["effect"].map(
            lambda v: fmt(v, 3)),
        "better": [f"`{b}`" if b not in ("", "tie") else (b or n or "n/a")
                   for b, n in zip(rows["better"], rows["note"], strict=True)],
    })
    return markdown(cells)


def significance_markdown(pw: pd.DataFrame, fr: pd.DataFrame, ranks: pd.DataFrame,
                          groups: Mapping[str, Sequence[Arm]],
                          parts: Sequence[str] = ("friedman", "pairwise")) -> str:
    """Per group: the Friedman test and average ranks (three or more arms), then the pairwise tests
    (``parts`` chooses which)."""
    out: list[str] = []
    for g, arms in groups.items():
        if len(groups) > 1:
            out += [f"### {g}", ""]
        if len(arms) < 2:
            out += ["One arm only: nothing to compare.", ""]
            continue
        out += [pairing_statement(arms), ""]
        metrics = {m.name: m for m in tested(arms)}
        if "friedman" in parts and len(arms) >= 3 and not fr.empty:
            out += ["Friedman test (scipy.stats.friedmanchisquare, chi-square approximation) over the arms, "
                    "on the blocks where every arm has a value; ranks within a block: 1 = lowest (best), "
                    "ties averaged, worst outcomes tied last. The pairwise tests below are its post-hoc "
                    "comparisons.", ""]
            for _, r in fr[fr["group"] == g].iterrows():
                line = (f"**{r['metric']}** ({metrics[r['metric']].description}): {r['arms']} arms, "
                        f"{r['blocks']} complete blocks, chi2 = {fmt(r['statistic'])}, p = {fmt_p(r['p'])}")
                line += f" (n/a: {r['note']})" if r["note"] else ""
                line += f"; left out (no value): {r['left_out']}" if r["left_out"] else ""
                rk = ranks[(ranks["group"] == g) & (ranks["metric"] == r["metric"])].sort_values(
                    "average_rank", kind="stable")
                table = pd.DataFrame({"arm": "`" + rk["arm"] + "`",
                                      "average rank": rk["average_rank"].map(lambda v: fmt(v, 3))})
                out += [line + ".", "", markdown(table), ""]
        if "pairwise" not in parts:
            continue
        out += [METHOD, ""]
        rows = pw[pw["group"] == g] if not pw.empty else pw
        for name, met in metrics.items():
            mrows = rows[rows["metric"] == name] if not rows.empty else rows
            if mrows.empty:
                continue
            what = "McNemar" if met.kind == "binary" else "Wilcoxon"
            out += [f"**{name}** ({what}; {met.description})", "", _pairwise_md(mrows), ""]
    return "\n".join(out)
