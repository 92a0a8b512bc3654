"""Run the documented sweeps, report them, and write docs/results.md from the reports.

    python benchmarks/run_experiments.py [--only paper,ablation,compare] [--launcher parallel]

Each experiment is ``python -m metaopt -m +experiment=NAME`` (configs in conf/experiment/) into
``sweeps/NAME`` with ``resume=true``, so an interrupted run picks up where it stopped; then
``python -m metaopt.report sweeps/NAME --out docs/results/NAME``. docs/results.md embeds the reports'
tables and figures and states the commands, the commit and the machine that produced them.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import shutil
import subprocess
import sys
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = {
    "paper": "WPA and IWPA as the paper ran them (Table 1: 200 iterations per replan), 10 scenario seeds",
    "ablation": "IWPA's phase factors switched on and off (both off is WPA), 10 optimizer seeds",
    "compare": "all six optimizers at 20 000 evaluations per replan, 10 scenario seeds",
    "margin": "the convex reference planning with enlarged threat disks (0 to 1000 m), 10 scenario seeds",
}


def sh(args: list[str]) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run(args, cwd=ROOT, check=True)


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()


def _embed(path: Path) -> list[str]:
    """A report's markdown file, its own headings made sub-headings of this page's section."""
    text = path.read_text().strip()
    return [("#" + ln) if ln.startswith("#") else ln for ln in text.splitlines()] + [""]


def section(name: str, command: str, report_cmd: str) -> str:
    out = ROOT / "docs" / "results" / name
    parts = [f"## {name}: {EXPERIMENTS[name]}", "",
             f"Sweep: `{command}`  ", f"Report: `{report_cmd}` ([full report](results/{name}/report.md))",
             ""]
    parts += _embed(out / "summary.md")
    # Two arms: the paired tests themselves (Wilcoxon, McNemar); more: Friedman with average ranks, the
    # pairwise post-hoc tests being in the full report.
    arms = len(list(csv.DictReader((out / "summary.csv").open())))
    if arms >= 3:
        parts += _embed(out / "friedman.md")
        parts += ["Pairwise post-hoc tests (Wilcoxon, McNemar; Holm): "
                  f"[pairwise.md](results/{name}/pairwise.md).", ""]
    else:
        parts += _embed(out / "pairwise.md")
    parts += _outcomes_by_feasibility(out / "tidy.csv")
    for fig, caption in (("success_rate.png", "success rate per arm with its Wilson 95 % interval"),
                         ("terminal_time.png", "terminal time per arm, each mission marked by outcome"),
                         ("paths.png", "UAV0's flown path in every mission, per arm, coloured by outcome"),
                         ("convergence_median.png", "convergence at t = 0 against evaluations: median "
                          "and interquartile band of the gap to the reference"),
                         ("ecdf.png", "runtime ECDF at t = 0: fraction of runs within the target gap "
                          "to the reference"),
                         ("factor_grid.png", "median convergence per combination of the two factors")):
        if (out / fig).exists():
            parts += [f"![{caption}](results/{name}/{fig})", "", f"*{caption}*", ""]
    missions = sorted(out.glob("mission_seed*.png"))[:6]
    if missions:
        parts += ["Missions (t = 0, middle, end; clearance and heading change below) for one seed:", ""]
        parts += [f"![{p.stem}](results/{name}/{p.name})" for p in missions] + [""]
    return "\n".join(parts)


def _outcomes_by_feasibility(tidy: Path) -> list[str]:
    """Per arm: missions by outcome, and of the shot-down ones how many flew only feasible plans
    (feasible for the threats where they were at planning time), from the report's tidy table."""
    if not tidy.exists():
        return []
    rows = [r for r in csv.DictReader(tidy.open()) if r.get("outcome")]
    if not rows:
        return []
    arms: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        arms.setdefault(r["arm"], []).append(r)
    lines = ["Outcomes, and shoot-downs of missions whose every plan was feasible when it was made:", "",
             "| arm | success | timeout | shot down | shot down with every plan feasible |",
             "|---|---:|---:|---:|---:|"]
    for arm, rs in arms.items():
        count = {o: sum(r["outcome"] == o for r in rs) for o in ("success", "timeout", "shot_down")}
        clean = sum(r["outcome"] == "shot_down" and float(r["infeasible_plans"]) == 0 for r in rs)
        lines.append(f"| `{arm}` | {count['success']} | {count['timeout']} | {count['shot_down']} "
                     f"| {clean} |")
    return [*lines, ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(EXPERIMENTS))
    ap.add_argument("--launcher", default="parallel")
    args = ap.parse_args()
    names = [n for n in args.only.split(",") if n]
    # Every sweep starts from the same plan at t = 0: its certified lower bound is the gap reference
    # of every report, also of the sweeps that do not run the convex optimizer.
    from problems.catalog import paper_t0
    from problems.uav.convex import ConvexReference

    lower_bound = ConvexReference().solve(paper_t0()).lower_bound
    print(f"lower bound of the t = 0 plan: {lower_bound!r}", flush=True)
    commit = git("rev-parse", "--short", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    started = time.perf_counter()
    sections = []
    for name in names:
        command = (f"python -m metaopt -m +experiment={name} hydra/launcher={args.launcher} "
                   f"hydra.sweep.dir=sweeps/{name} resume=true")
        sh([sys.executable, "-m", "metaopt", "-m", f"+experiment={name}",
            f"hydra/launcher={args.launcher}", f"hydra.sweep.dir=sweeps/{name}", "resume=true"])
        # A fresh report directory: files of an older report (other figure names) must not linger.
        shutil.rmtree(ROOT / "docs" / "results" / name, ignore_errors=True)
        report_cmd = (f"python -m metaopt.report sweeps/{name} --out docs/results/{name} "
                      f"--lower-bound {lower_bound!r}")
        sh([sys.executable, "-m", "metaopt.report", f"sweeps/{name}", "--out", f"docs/results/{name}",
            "--lower-bound", repr(lower_bound)])
        sections.append(section(name, command, report_cmd))
    minutes = (time.perf_counter() - started) / 60
    header = [
        "# Results",
        "",
        "Everything on this page was produced by `python benchmarks/run_experiments.py`, which runs the "
        "sweeps below and renders their reports with `metaopt.report`; nothing here is typed by hand. "
        "To rerun, check out the commit named here and run the same command (a few minutes on two "
        "cores).",
        "",
        f"- commit: `{commit}`{' (with uncommitted changes)' if dirty else ''}",
        f"- machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, "
        f"Python {platform.python_version()}",
        f"- date: {date.today().isoformat()}; the sweeps and reports took {minutes:.1f} minutes "
        f"(jobs ran two at a time, so wall times per replan include that contention)",
        "",
        "How to read the tables: cells are medians with the interquartile range in brackets; success "
        "rates carry a Wilson 95 % interval. A shot-down mission ends early, so a short terminal time is "
        "only good for successful missions; `time to success` counts shot down or timed out as worst.",
        "",
        f"Gaps at t = 0 are measured against the convex reference's certified lower bound of that plan, "
        f"{lower_bound:.3f} (`problems.uav.convex.ConvexReference`, docs/convex.md). `convex` counts only "
        "its true-cost evaluations (about 7 per plan); its cone programs are not evaluations, so on the "
        "evaluation axis (anytime curves, ECDF) it is not comparable with the metaheuristics: compare it "
        "by wall time per replan instead.",
        "",
    ]
    (ROOT / "docs" / "results.md").write_text("\n".join(header + sections) + "\n")
    print("wrote docs/results.md")


if __name__ == "__main__":
    main()
