"""``python -m metaopt.uav.ceiling``: the clairvoyant ceiling of the paper's mission, per scenario seed.

    python -m metaopt.uav.ceiling --scenario-seeds 0 1 2 --out DIR
    python -m metaopt.uav.ceiling --scenario-seeds 0-99 --out DIR          # 0 to 99, both included
    python -m metaopt.uav.ceiling --scenario-seeds 'range(100)' --out DIR  # Python's range: 0 to 99

For every seed, :func:`metaopt.problems.uav.ceiling.ceiling` searches for the earliest success knowing the
enemies' future and flies the path through the mission's simulator; ``DIR/seed_<n>/`` receives the
replayed flight as ``result.json`` and ``trajectory.csv``, in the formats of a mission run (``optimizer``
is ``ceiling``; ``seed`` is null: the search draws nothing at random), with the search's figures under
``ceiling``. ``DIR/summary.csv`` and ``DIR/summary.md`` list every seed of the command. A seed whose
``result.json`` already holds the same search settings is not searched again (``resumed``), so an
interrupted run picks up where it stopped. Bad input (a seed that is not one of the forms above, no seed,
an output folder that cannot be written, a bad setting) exits with status 2 and one line, before anything
is written.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from metaopt import run_files
from metaopt.machine import machine
from metaopt.problems.uav import Scenario, UavOnlinePathProblem
from metaopt.problems.uav.ceiling import CeilingResult, CeilingSettings, ceiling
from metaopt.uav import run_files as mission_files

PROG = "metaopt.uav.ceiling"
SCENARIOS = {"paper": Scenario.paper}
SEED_FORMS = "N, A-B (A to B, both included), range(STOP) or range(START, STOP[, STEP])"


def _write_run(out_dir: Path, flown: Any, scenario: Scenario, meta: dict[str, Any]) -> dict[str, Any]:
    """result.json (written last) and trajectory.csv of one flight, as a mission run writes them."""
    return mission_files.write_mission(out_dir, flown, scenario, meta)


# ---------------------------------------------------------------------------------------------- input


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage block
        _fail(message)


def _fail(message: str) -> NoReturn:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    sys.exit(2)


_RANGE = re.compile(r"^range\(\s*(\d+)\s*(?:,\s*(\d+)\s*(?:,\s*(\d+)\s*)?)?\)$")
_SPAN = re.compile(r"^(\d+)-(\d+)$")


def parse_seeds(tokens: list[str]) -> list[int]:
    """Scenario seeds from the command line, in the order given, each once.

    A token is ``N``, ``A-B`` (A to B, both included) or ``range(STOP)`` / ``range(START, STOP[, STEP])``
    (Python's range, STOP excluded); tokens may also be separated by commas. Raises ``ValueError`` with
    one line naming the bad token.
    """
    text = " ".join(tokens)
    items = re.findall(r"range\([^)]*\)|[^\s,]+", text)
    seeds: list[int] = []
    for item in items:
        if item.isdigit():
            seeds.append(int(item))
        elif m := _SPAN.match(item):
            a, b = int(m.group(1)), int(m.group(2))
            if b < a:
                raise ValueError(f"--scenario-seeds: {item!r} is empty (the end is below the start)")
            seeds.extend(range(a, b + 1))
        elif m := _RANGE.match(item):
            args = [int(g) for g in m.groups() if g is not None]
            if len(args) == 3 and args[2] == 0:
                raise ValueError(f"--scenario-seeds: {item!r}: the step must be positive")
            seeds.extend(range(*args))
        else:
            raise ValueError(f"--scenario-seeds: {item!r} is not a seed; allowed: {SEED_FORMS}, seeds >= 0")
    if not seeds:
        raise ValueError(f"--scenario-seeds: no seeds in {text!r}; allowed: {SEED_FORMS}")
    return list(dict.fromkeys(seeds))


def _cell(text: str) -> float | None:
    if text.lower() in ("none", "off"):
        return None
    return float(text)


def _parser() -> argparse.ArgumentParser:
    d = CeilingSettings()
    p = _Parser(prog=PROG, description="The clairvoyant ceiling per scenario seed: the earliest success "
                "a search finds knowing the enemies' future, flown through the mission's simulator.")
    p.add_argument("--scenario-seeds", nargs="+", required=True, metavar="SEEDS",
                   help=f"seeds: {SEED_FORMS}")
    p.add_argument("--out", required=True, type=Path, help="output folder (created if missing)")
    p.add_argument("--problem", default="paper", choices=sorted(SCENARIOS), help="the scenario")
    p.add_argument("--max-time-s", type=float, default=300.0, help="mission time limit, s (300)")
    p.add_argument("--turn-step-deg", type=float, default=d.turn_step_deg,
                   help=f"resolution of the heading changes, degrees ({d.turn_step_deg:g})")
    p.add_argument("--cell-m", type=_cell, default=d.cell_m,
                   help=f"position merge cell, metres, or none ({d.cell_m:g})")
    p.add_argument("--heading-cell-deg", type=float, default=None,
                   help="heading merge cell, degrees (default: the turn step)")
    p.add_argument("--margin-m", type=float, default=d.margin_m,
                   help=f"safety margin on threat radii and missile range, metres ({d.margin_m:g})")
    p.add_argument("--max-states", type=int, default=d.max_states,
                   help=f"most states kept per layer ({d.max_states})")
    p.add_argument("--allow-outside", action="store_true",
                   help="let UAV0 leave the airspace (default: it stays inside)")
    p.add_argument("--kernel", default=d.kernel, choices=["numba", "numpy"], help="search kernel")
    return p


def _as_option(message: str) -> str:
    """``turn_step_deg=0: ...`` (a library's message) as ``--turn-step-deg=0: ...`` (the option typed)."""
    name, sep, rest = message.partition("=")
    if message.startswith("--") or not sep or not name.isidentifier():
        return message
    return "--" + name.replace("_", "-") + sep + rest


def _check_out(out: Path) -> list[Path]:
    """Create ``out`` if it is missing and check that files can be written there; returns the folders it
    created (to remove again on failure). Raises ``ValueError`` with one line."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r}: exists and is not a folder")
    base = out
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise ValueError(f"--out {str(out)!r}: {str(base)!r} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ValueError(f"--out {str(out)!r}: {str(base)!r} is not writable")
    created = []
    probe = out / f".write_check_{os.getpid()}"
    try:
        for folder in reversed([out, *out.parents]):
            if not folder.exists():
                folder.mkdir()
                created.append(folder)
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        for folder in reversed(created):
            folder.rmdir()
        raise ValueError(f"--out {str(out)!r}: cannot write there ({e.strerror or e})") from None
    return created


# -------------------------------------------------------------------------------------------- running


def _search_settings(settings: CeilingSettings, problem: str, max_time_s: float) -> dict[str, Any]:
    """What a resumed seed must match: every setting that changes the result (the kernel does not)."""
    d = settings.as_dict()
    d.pop("kernel")
    return {"problem": problem, "max_time_s": float(max_time_s), **d}


def _meta(seed: int, problem: str, res: CeilingResult, key: dict[str, Any]) -> dict[str, Any]:
    from metaopt.registry import problem_defaults

    # the problem as a mission of it would record it (its planning settings are a planner's, unused here)
    params = {**problem_defaults(problem), "max_time_s": float(key["max_time_s"])}
    return {
        "optimizer": "ceiling", "seed": int(seed), "scenario_seed": int(seed), "task": "mission",
        "problem": problem, "problem_params": {k: list(v) if isinstance(v, tuple) else v
                                               for k, v in params.items()},
        "found": bool(res.found), "ceiling_time_s": res.time_s,
        "ceiling": {**res.thoroughness(), "search_settings": key}, "machine": machine(),
    }


def _row(seed: int, summary: dict[str, Any], resumed: bool) -> dict[str, Any]:
    c = summary["ceiling"]
    return {
        "scenario_seed": seed, "found": bool(summary["found"]), "ceiling_time_s": summary["ceiling_time_s"],
        "lower_bound_s": c["lower_bound_s"], "proven_earliest": bool(c["proven_earliest"]),
        "replay_outcome": summary["outcome"], "replay_time_s": summary["terminal_time_s"],
        "min_threat_clearance_m": summary["min_threat_clearance_m"], "stop_reason": c["stop_reason"],
        "passes": len(c["passes"]), "states_explored": c["states_explored"],
        "max_states_in_a_layer": c["max_states_in_a_layer"], "candidates": c["candidates"],
        "truncated_layers": c["truncated_layers"], "search_seconds": c["search_seconds"], "resumed": resumed,
    }


def _describe(row: dict[str, Any]) -> str:
    if row["found"]:
        head = f"found: success at {row['ceiling_time_s']:g} s"
        head += " (= the lower bound: the earliest possible)" if row["proven_earliest"] else \
            f" (lower bound {row['lower_bound_s']:g} s)"
    else:
        head = f"not found ({row['stop_reason']})"
    passes = f"{row['passes']} pass" + ("es" if row["passes"] != 1 else "")
    return (f"{head}, {row['states_explored']} states in {passes}, "
            f"{row['search_seconds']:.2f} s")


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}" if math.isfinite(v) else ""
    return str(v)


def write_summary(out: Path, rows: list[dict[str, Any]], key: dict[str, Any]) -> None:
    """summary.csv (one row per seed) and summary.md (the table, the totals and what they mean)."""
    if not rows:
        return
    header = list(rows[0])
    run_files.write_csv_atomic(out / "summary.csv", header, [[_fmt(r[k]) for k in header] for r in rows])
    found = [r for r in rows if r["found"]]
    times = [r["ceiling_time_s"] for r in found]
    lines = [
        "# Clairvoyant ceiling", "",
        "The earliest success a search finds for each scenario seed, knowing the enemies' future, flown "
        "through the mission's simulator (`python -m metaopt.uav.ceiling`). *Not found* means that this "
        "search, "
        "at these settings, found no success by the time limit, not that none exists. A success at the "
        "lower bound (the earliest time any flight at UAV0's speed could have the target in range, threats "
        "and turn limit ignored) is the earliest possible.", "",
        "Settings: " + ", ".join(f"`{k}={v}`" for k, v in key.items()), "",
        "| seed | found | ceiling time (s) | lower bound (s) | replay | clearance (m) | passes | states "
        "explored | most in a layer | layers cut | search (s) |",
        "|---:|:---|---:|---:|:---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        found_text = "found" if r["found"] else "not found"
        lines.append(
            f"| {r['scenario_seed']} | {found_text} | {_fmt(r['ceiling_time_s'])} "
            f"| {_fmt(r['lower_bound_s'])} | {r['replay_outcome']} at {_fmt(r['replay_time_s'])} s "
            f"| {_fmt(r['min_threat_clearance_m'])} | {r['passes']} | {r['states_explored']} "
            f"| {r['max_states_in_a_layer']} | {r['truncated_layers']} | {r['search_seconds']:.2f} |")
    lines += [
        "",
        f"Totals: {len(rows)} seeds, {len(found)} found, {len(rows) - len(found)} not found; "
        f"{sum(r['proven_earliest'] for r in found)} at their lower bound; ceiling time median "
        f"{_fmt(float(np.median(times))) if times else '-'} s, range "
        f"{_fmt(min(times)) if times else '-'}-{_fmt(max(times)) if times else '-'} s; "
        f"{sum(r['states_explored'] for r in rows)} states explored; "
        f"{sum(r['search_seconds'] for r in rows):.1f} s of search "
        f"(resumed seeds: the time of their own run).", "",
    ]
    run_files.write_text_atomic(out / "summary.md", "\n".join(lines))


def _resumable(path: Path, key: dict[str, Any]) -> dict[str, Any] | None:
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("optimizer") != "ceiling":
        return None
    if (summary.get("ceiling") or {}).get("search_settings") != key:
        return None
    return summary


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        seeds = parse_seeds(args.scenario_seeds)
        settings = CeilingSettings(turn_step_deg=args.turn_step_deg, cell_m=args.cell_m,
                                   heading_cell_deg=args.heading_cell_deg, margin_m=args.margin_m,
                                   stay_inside=not args.allow_outside, max_states=args.max_states,
                                   kernel=args.kernel)
        mission = UavOnlinePathProblem(SCENARIOS[args.problem](), max_time_s=args.max_time_s)
        _check_out(args.out)
    except ValueError as e:
        _fail(_as_option(str(e)))
    key = _search_settings(settings, args.problem, mission.max_time_s)
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    try:
        for seed in seeds:
            seed_dir = args.out / f"seed_{seed}"
            summary = _resumable(seed_dir / "result.json", key)
            resumed = summary is not None
            if summary is None:
                res, flown = ceiling(mission, seed, settings)
                summary = _write_run(seed_dir, flown, mission.scenario, _meta(seed, args.problem, res, key))
            rows.append(_row(seed, summary, resumed))
            print(f"seed {seed}: {'resumed, ' if resumed else ''}{_describe(rows[-1])}", flush=True)
            write_summary(args.out, rows, key)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted after {len(rows)} of {len(seeds)} seeds; the same command resumes",
              file=sys.stderr)
        return 130
    found = sum(r["found"] for r in rows)
    print(f"{len(rows)} seeds: {found} found, {len(rows) - found} not found, "
          f"{time.perf_counter() - t0:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
