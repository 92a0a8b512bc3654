"""The paper's claims tested on the study's Table 1 arms (benchmarks/run_experiments.py): IWPA at 38 s,
IWPA never hit, WPA's plans over the turn limit, IWPA converging faster at t = 0. One markdown table, each
claim under the paper's planning model and the default one, with the test, p, effect size and n."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from _study_tables import fmt_p, job_dir, med_iqr, wilson

from metaopt.stats import mcnemar_exact, wilcoxon_paired


def _plan_turns(directory: Path) -> tuple[bool, int]:
    """Whether any plan of the mission asks for a turn above the limit (at a vertex or at its start), and
    how many plans do."""
    from metaopt.uav import run_files as mission_files

    plans = mission_files.read_plans(directory / "plans.csv")
    bad = 0
    for _, p in plans.groupby("t"):
        xy = p[["x", "y"]].to_numpy(float)
        seg = np.diff(xy, axis=0)
        h = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
        turns = np.abs((np.diff(h) + 180.0) % 360.0 - 180.0)
        bad += bool(np.any(turns > 30.0 + 1e-9))
    return bad > 0, bad


def _convergence_at(directory: Path, axis: str, points: list[int]) -> list[float]:
    """The best objective (inf while infeasible) of the plan at t = 0 at each iteration / evaluation."""
    from metaopt import run_files

    c = run_files.read_table(directory / "convergence.csv", run_files.CONVERGENCE)
    x = c["iteration" if axis == "iteration" else "evaluations"].to_numpy(float)
    f = np.where(c["best_violation"].to_numpy(float) == 0.0, c["best_objective"].to_numpy(float), np.inf)
    out = []
    for p in points:
        k = int(np.searchsorted(x, p, side="right")) - 1
        out.append(float(f[k]) if k >= 0 else math.inf)
    return out


def claims(df: pd.DataFrame) -> list[str]:
    """The paper's claims, each under the paper's planning model and the default one."""
    from scipy.stats import wilcoxon

    rows = []
    for problem in ("paper_literal", "paper"):
        iw = df[(df.optimizer == "iwpa") & (df.problem == problem)].set_index("scenario_seed")
        wp = df[(df.optimizer == "wpa") & (df.problem == problem)].set_index("scenario_seed")
        model = "paper's (literal)" if problem == "paper_literal" else "default"
        if iw.empty or wp.empty:
            continue
        # 1. IWPA ends at 38 s
        ok = iw[iw.success == 1].terminal_time_s.to_numpy(float)
        k, n = len(ok), len(iw)
        if k >= 2 and np.any(ok != 38.0):
            p38 = float(wilcoxon(ok - 38.0).pvalue)
        else:
            p38 = math.nan
        holds = k == n and np.isfinite(p38) and p38 >= 0.05
        rows.append(("IWPA reaches the target at t = 38 s", model,
                     "consistent" if holds else "not reproduced",
                     f"success {wilson(k, n)}; time to success of the successful missions {med_iqr(ok)} s; "
                     f"Wilcoxon signed-rank against 38 s: p = {fmt_p(p38)}, n = {k}"))
        # 2. IWPA never enters a threat disk
        hit = int((iw.outcome == "shot_down").sum())
        rows.append(("IWPA never enters a threat disk", model, "holds" if hit == 0 else "refuted",
                     f"shot down in {wilson(hit, n)}; min clearance {med_iqr(iw.min_threat_clearance_m)} m"))
        # 3. WPA breaks the turn limit (its plans ask for turns above 30 degrees); the flight cannot
        seeds = iw.index.intersection(wp.index)
        bw = [_plan_turns(job_dir(wp.loc[s]))[0] for s in seeds]
        bi = [_plan_turns(job_dir(iw.loc[s]))[0] for s in seeds]
        m = mcnemar_exact(np.array(bw, float), np.array(bi, float))
        flown = int(wp.turn_violations.sum() + iw.turn_violations.sum())
        rows.append(("WPA breaks the turn limit (IWPA does not)", model,
                     "holds for the plans" if m.rate_a > m.rate_b and m.pvalue < 0.05 else
                     ("both break it" if m.rate_b > 0.5 else "not shown"),
                     f"missions with a plan turning more than 30 deg: WPA {m.rate_a:.2f}, "
                     f"IWPA {m.rate_b:.2f} (McNemar p = {fmt_p(m.pvalue)}, b / c = {m.b} / {m.c}, "
                     f"n = {m.n_pairs}); flown: "
                     f"{flown} seconds above the limit in all {2 * len(seeds)} missions (the aircraft turns "
                     "at most 30 deg a second whatever the plan)"))
        # 4. IWPA converges faster at t = 0, by iteration and by evaluation
        for axis, points in (("iteration", [10, 50, 200]), ("evaluation", [20_000, 50_000, 100_000])):
            cells = []
            better = 0
            ci_all = np.array([_convergence_at(job_dir(iw.loc[s]), axis, points) for s in seeds])
            cw_all = np.array([_convergence_at(job_dir(wp.loc[s]), axis, points) for s in seeds])
            for i, p in enumerate(points):
                w = wilcoxon_paired(ci_all[:, i], cw_all[:, i])
                better += w.defined and w.pvalue < 0.05 and w.effect < 0
                cells.append(f"{p:,}: p = {fmt_p(w.pvalue)}, r = {w.effect:+.2f}" if w.defined else
                             f"{p:,}: n/a")
            rows.append((f"IWPA converges faster at t = 0, by {axis}", model,
                         "holds" if better == len(points) else ("partly" if better else "not shown"),
                         "Wilcoxon IWPA - WPA on the best objective (infeasible = worst), n = "
                         f"{len(seeds)} runs of the t = 0 plan: " + "; ".join(cells)))
    lines = ["| claim of the paper | planning model | verdict | evidence (test, p, effect size, n) |",
             "|---|---|---|---|"]
    lines += [f"| {c} | {m} | {v} | {e} |" for c, m, v, e in rows]
    lines += ["", "Runs at t = 0: the enemies have not moved yet, so every scenario seed poses the same "
              "first plan and the optimizer seed (equal to the scenario seed) makes the runs independent; "
              "pairing them by seed is a convention. Effect r < 0: IWPA's best objective lower (better).", ""]
    return lines

