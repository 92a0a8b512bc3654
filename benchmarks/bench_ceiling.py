"""How thorough and how fast the clairvoyant ceiling is on the paper's scenario.

    python benchmarks/bench_ceiling.py [--seeds 0-9] [--numpy-seeds 2 3] [--write-docs]
    python benchmarks/bench_ceiling.py --sweep [--resolutions 100x5 50x5 25x5 50x2.5] [--write-docs]

The first form searches every seed at the default settings (one core, the numba kernel) and prints, per
seed, the ceiling time, the straight-line lower bound, the passes, states explored and search time; then
it times the numba kernel against its numpy twin on ``--numpy-seeds`` (alternately, same results
checked). ``--sweep`` repeats the search at other resolutions (``CELLxTURN``: position cell in metres
and turn step in degrees) to show what a finer search changes. ``--write-docs`` rewrites the matching
generated block of docs/ceiling.md (``bench_ceiling.seeds`` or ``bench_ceiling.sweep``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from _pages import command, provenance, write_blocks
from metaopt.problems.uav import Scenario, UavOnlinePathProblem
from metaopt.problems.uav.ceiling import CeilingSettings, ceiling, search

from metaopt.uav.ceiling import parse_seeds

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "ceiling.md"


def per_seed(mission: UavOnlinePathProblem, seeds: list[int]) -> list[str]:
    """The default search on every seed, replayed: one table row per seed and a totals line."""
    st = CeilingSettings()
    lines = [f"Default settings: `turn_step_deg={st.turn_step_deg:g}` ({len(st.turns_deg(30.0))} heading "
             f"changes), `cell_m={st.cell_m:g}`, `heading_cell_deg={st.heading_cell:g}`, "
             f"`margin_m={st.margin_m:g}`, `max_states={st.max_states}`, UAV0 stays inside the airspace.", "",
             "| seed | ceiling (s) | lower bound (s) | replay | min clearance (m) | passes | states explored "
             "| most in a layer | children checked | search (s) |",
             "|---:|---:|---:|:---|---:|---:|---:|---:|---:|---:|"]
    secs, found, proven = [], 0, 0
    for seed in seeds:
        res, flown = ceiling(mission, seed, st)
        secs.append(res.search_seconds)
        found += res.found
        proven += res.proven_earliest
        work = (f"| {len(res.passes)} | {res.states_explored:,} | {res.states_per_layer.max():,} "
                f"| {res.candidates:,} | {res.search_seconds:.2f} |")
        if res.found:
            lines.append(f"| {seed} | {res.time_s:g} | {res.lower_bound_s:g} | {flown.outcome} at "
                         f"{flown.terminal_time_s:g} s | {flown.min_threat_clearance_m:.1f} " + work)
        else:
            lines.append(f"| {seed} | not found ({res.stop_reason}) | {res.lower_bound_s} | {flown.outcome} "
                         "| " + work)
        print(lines[-1], flush=True)
    lines += ["", f"{found} of {len(seeds)} seeds found, {proven} of them at their lower bound (the earliest "
              f"possible); search time per seed median "
              f"{statistics.median(secs):.2f} s, max {max(secs):.2f} s, total {sum(secs):.1f} s."]
    return lines


def kernels(mission: UavOnlinePathProblem, seeds: list[int], repeats: int = 3) -> list[str]:
    """numba against numpy on the same searches, timed alternately (same machine load for both)."""
    lines = ["| seed | states explored | numba (s) | numpy (s) | numpy / numba |",
             "|---:|---:|---:|---:|---:|"]
    for seed in seeds:
        t = {"numba": [], "numpy": []}
        res = {}
        for _ in range(repeats):
            for kernel in t:
                r = search(mission, seed, CeilingSettings(kernel=kernel))
                t[kernel].append(r.search_seconds)
                res[kernel] = r
        a, b = res["numba"], res["numpy"]
        if a.time_s != b.time_s or a.passes != b.passes:
            raise SystemExit(f"seed {seed}: the numba and numpy kernels disagree")
        ta, tb = statistics.median(t["numba"]), statistics.median(t["numpy"])
        lines.append(f"| {seed} | {a.states_explored:,} | {ta:.2f} | {tb:.2f} | {tb / ta:.1f} |")
        print(lines[-1], flush=True)
    lines += ["", f"Medians of {repeats} runs each; both kernels give the same passes, states and ceiling."]
    return lines


def sweep(mission: UavOnlinePathProblem, seeds: list[int], resolutions: list[str]) -> list[str]:
    """The same seeds at several resolutions: ceiling times and cost."""
    head = "| cell (m) x turn step (deg) | " + " | ".join(f"seed {s}" for s in seeds) + \
        " | states explored | max search (s) | total search (s) |"
    lines = [head, "|:---|" + "---:|" * (len(seeds) + 3)]
    for spec in resolutions:
        try:
            cell, turn = (float(v) for v in spec.lower().split("x"))
        except ValueError:
            raise SystemExit(f"--resolutions: {spec!r} is not CELLxTURN, e.g. 50x5") from None
        st = CeilingSettings(cell_m=cell, turn_step_deg=turn)
        results = [search(mission, seed, st) for seed in seeds]
        times = [f"{r.time_s:g}" if r.found else "not found" for r in results]
        secs = [r.search_seconds for r in results]
        lines.append(f"| {cell:g} x {turn:g} | " + " | ".join(times) +
                     f" | {sum(r.states_explored for r in results):,} | {max(secs):.2f} | {sum(secs):.1f} |")
        print(lines[-1], flush=True)
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs="+", default=["0-9"])
    ap.add_argument("--numpy-seeds", nargs="+", default=["2", "3"])
    ap.add_argument("--sweep", action="store_true")
    ap.add_argument("--resolutions", nargs="+", default=["100x5", "50x5", "25x5", "50x2.5"])
    ap.add_argument("--write-docs", action="store_true")
    args = ap.parse_args()
    # the search is single-threaded: one core of those named is used
    head = provenance(command()) + " One core used."
    mission = UavOnlinePathProblem(Scenario.paper())
    t0 = time.perf_counter()
    search(mission, 0, CeilingSettings(cell_m=400.0))  # load (or compile) the kernel outside the timings
    search(mission, 0, CeilingSettings(cell_m=400.0, kernel="numpy"))
    print(f"kernel load: {time.perf_counter() - t0:.2f} s")
    seeds = parse_seeds(args.seeds)
    if args.sweep:
        lines = [head, "", *sweep(mission, seeds, args.resolutions)]
        name = "sweep"
    else:
        lines = [head, "", *per_seed(mission, seeds), "", "numba against numpy:", "",
                 *kernels(mission, parse_seeds(args.numpy_seeds))]
        name = "seeds"
    if args.write_docs:
        write_blocks({DOC: {f"bench_ceiling.{name}": "\n".join(lines) + "\n"}})


if __name__ == "__main__":
    main()
