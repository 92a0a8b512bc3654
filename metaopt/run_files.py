"""The files of one run, and the only module that knows their layout: a writer and a reader for each.

- ``result.json``: what the run was (optimizer, seeds, problem, parameters, budget, machine) and what it
  gave (a mission's outcome and figures, or a static problem's solution);
- ``trajectory.csv``: a mission's aircraft, one row per time step per aircraft;
- ``plans.csv``: a mission's replans, one row per waypoint of each plan;
- ``convergence.csv``: the best-so-far record of the plan at t = 0 (or of the static solve).

The run writes them, then draws its figures from them (:mod:`metaopt.run_figures`) through the readers
below, which the report, ``resume=true`` and the benchmarks use as well. Each CSV's columns are declared
once (:data:`TRAJECTORY`, :data:`PLANS`, :data:`CONVERGENCE`). Readers accept columns they do not know
(written by newer code) and optional columns that are absent (older runs: read as ``nan``). A file that
is not UTF-8, is not valid JSON or CSV, misses a required column or field, or holds a value of the wrong
type raises :class:`RunFileError`, whose one-line message names the file and what is wrong.

Every file is written to a temporary name and renamed into place, and ``result.json`` is written after
the CSV files, so a directory with a ``result.json`` holds a complete run.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import statistics
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd

    from metaopt.problems.uav import MissionResult, PlanRecord, Scenario

RESULT = "result.json"


class RunFileError(ValueError):
    """A run file that cannot be used; ``str()`` is one line: the file, then what is wrong."""

    def __init__(self, path: Path | str, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)
        self.problem = problem


# --- the CSV files: columns declared once -------------------------------------------------------------


def _g(v: Any) -> str:
    return f"{v:g}"


def _f6(v: Any) -> str:
    return f"{v:.6f}"


def _full(v: Any) -> str:
    """Every digit of a float (``repr``), so that a value read back is the value written."""
    return repr(float(v))


@dataclass(frozen=True)
class Column:
    """One CSV column: its name, how it is read (``float``, ``int``, ``bool`` or ``str``), whether a file
    must have it, how it is written, and what it means (units in the name or the description)."""

    name: str
    kind: type
    description: str
    required: bool = True
    write: Callable[[Any], str] = str


@dataclass(frozen=True)
class CsvFormat:
    """A CSV file of a run: its name and columns. Columns not declared are read as numbers where every
    cell is one (``PlanRecord.extra`` values in plans.csv), else as text."""

    file_name: str
    columns: tuple[Column, ...]

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    def describe(self) -> str:
        """One line per column, for documentation."""
        return "\n".join(f"- `{c.name}`{'' if c.required else ' (optional)'}: {c.description}"
                         for c in self.columns)


TRAJECTORY = CsvFormat("trajectory.csv", (
    Column("t", float, "time (s) since the start of the mission", write=_g),
    Column("aircraft", str, "aircraft name (UAV0 first, then the target, then the threats)"),
    Column("x", float, "east position (m)", write=_f6),
    Column("y", float, "north position (m)", write=_f6),
    Column("heading_deg", float, "track angle flown into this instant, counter-clockwise from +x (deg)",
           write=_f6),
    Column("plan_deviation_m", float, "UAV0's distance from the path it was following (m); empty for the "
           "other aircraft", required=False, write=_f6),
))

PLANS = CsvFormat("plans.csv", (
    Column("t", float, "time of the replan (s)", write=_g),
    Column("index", int, "waypoint number: 0 is UAV0's position, the last is the target's"),
    Column("x", float, "waypoint east position (m)", write=_f6),
    Column("y", float, "waypoint north position (m)", write=_f6),
    Column("objective", float, "the plan's objective (what the optimizer minimised)", write=_full),
    Column("paper_cost", float, "the paper's literal cost of the plan (inf when infeasible)", write=_full),
    Column("violation", float, "total constraint violation of the plan (0: feasible)", write=_full),
    Column("feasible", bool, "1 when the plan satisfies every constraint, else 0",
           write=lambda v: str(int(v))),
    Column("evaluations", int, "objective evaluations spent on this plan"),
    Column("iterations", int, "optimizer iterations spent on this plan"),
    Column("wall_s", float, "wall time of this replan (s)", write=_f6),
    Column("stop_reason", str, "why the optimizer stopped (max_evaluations, max_iterations, ...)"),
    Column("replan_s", float, "wall time of the whole replan: building the plan, the optimizer, the checks "
           "and the fallback (s)", required=False, write=_f6),
    Column("flown", str, "what UAV0 followed until the next replan: plan, or the evasive manoeuvre that "
           "replaced it (e.g. left_60)", required=False),
    Column("robust_feasible", bool, "1 when the plan is feasible under the robust threat model too",
           required=False, write=lambda v: str(int(v))),
    Column("hit_probability", float, "the risk model's estimated probability that the plan is hit within its "
           "check horizon (empty under the other threat models)", required=False, write=_full),
    Column("realised_hit", float, "1 when the true enemies would have hit UAV0 flying the plan as planned "
           "over its check horizon, else 0", required=False, write=_g),
    Column("check_horizon_s", float, "the plan time the hit probability and the realised hit count: the risk "
           "horizon, or less when the target's prediction comes in range sooner (s)", required=False,
           write=_g),
    Column("escape_passed", bool, "under the escape fallback: 1 when some escape manoeuvre stayed clear from "
           "where the plan leaves UAV0 after the control period (empty: not checked)", required=False,
           write=lambda v: str(int(v))),
))
# plans.csv continues with one column per key of the plans' PlanRecord.extra (e.g. lower_bound from the
# convex reference), in first-seen order, empty where a plan has no such value.

CONVERGENCE = CsvFormat("convergence.csv", (
    Column("iteration", int, "iteration (0: after initialisation)"),
    Column("evaluations", int, "evaluations spent by the end of that iteration"),
    Column("best_objective", float, "objective of the best point so far (under the run's ranking)",
           write=_full),
    Column("best_violation", float, "violation of that point (0: feasible)", write=_full),
))


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary name and rename it into place, so a reader never sees half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_csv_atomic(path: Path, header: Sequence[str], rows: Iterable[Sequence[str]]) -> None:
    """A CSV file (header, then rows of cells) written as :func:`write_text_atomic` writes text."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    os.replace(tmp, path)


def write_table(out_dir: Path, fmt: CsvFormat, rows: Iterable[Sequence[Any]],
                extra: Sequence[str] = (), extra_write: Callable[[Any], str] = _full) -> Path:
    """Write ``rows`` (values in the order of ``fmt.columns``, then of ``extra``) as ``fmt.file_name``.

    A value of ``None`` is written as an empty cell (an optional value that is absent)."""
    writers = [c.write for c in fmt.columns] + [extra_write] * len(extra)
    path = out_dir / fmt.file_name
    write_csv_atomic(path, fmt.names + list(extra),
               ([("" if v is None else w(v)) for w, v in zip(writers, row, strict=True)] for row in rows))
    return path


def write_trajectory(out_dir: Path, rows: Iterable[Sequence[Any]]) -> Path:
    """trajectory.csv from ``(t_s, aircraft, x_m, y_m, heading_deg, plan_deviation_m)`` rows (a NaN
    deviation is written as an empty cell)."""
    return write_table(out_dir, TRAJECTORY, ((*r[:5], None if math.isnan(r[5]) else r[5]) for r in rows))


def write_plans(out_dir: Path, plans: Sequence[PlanRecord]) -> Path:
    """plans.csv: one row per waypoint of every plan; every key of the plans' ``extra`` (floats) is a
    column of its own."""
    extra: list[str] = []
    for p in plans:
        extra.extend(k for k in p.extra if k not in extra)
    rows = []
    for p in plans:
        head = [p.t_s]
        tail = [p.objective, p.paper_cost, p.violation, p.feasible, p.evaluations, p.iterations, p.wall_s,
                p.stop_reason, p.replan_s, p.flown, p.robust_feasible,
                None if math.isnan(p.hit_probability) else p.hit_probability,
                None if math.isnan(p.realised_hit) else p.realised_hit,
                None if math.isnan(p.check_horizon_s) else p.check_horizon_s,
                p.escape_passed if p.escape_checked else None] + [p.extra.get(k) for k in extra]
        rows.extend([*head, i, x, y, *tail] for i, (x, y) in enumerate(p.waypoints_m))
    return write_table(out_dir, PLANS, rows, extra)


def write_convergence(out_dir: Path, history: Any) -> Path:
    """convergence.csv from an optimizer's :class:`metaopt.History`."""
    h = history
    return write_table(out_dir, CONVERGENCE, zip(h.iteration.tolist(), h.evaluations.tolist(),
                                                 h.best_objective.tolist(), h.best_violation.tolist(),
                                                 strict=True))


# --- reading -------------------------------------------------------------------------------------------


def read_text(path: Path) -> str:
    """The file as UTF-8 text; :class:`RunFileError` when it is absent, unreadable or not UTF-8."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise RunFileError(path, "no such file") from None
    except OSError as e:
        raise RunFileError(path, f"cannot be read ({e.strerror or e})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise RunFileError(path, f"is not UTF-8 text (byte 0x{data[e.start]:02x} at offset "
                                 f"{e.start})") from None


_TRUE, _FALSE = {"1", "true", "True", "TRUE"}, {"0", "false", "False", "FALSE"}


def _column(path: Path, name: str, cells: list[str], kind: type, required: bool) -> Any:
    """Cells of one column converted to ``kind``; an empty cell is ``nan`` in an optional column and an
    error in a required one."""
    out: list[Any] = []
    for row, raw in enumerate(cells, start=2):  # row 1 is the header
        s = raw.strip()
        if s == "":
            if required:
                raise RunFileError(path, f"column {name!r}, line {row}: empty cell")
            out.append(math.nan if kind is not str else "")
            continue
        if kind is str:
            out.append(raw)
        elif kind is bool:
            if s not in _TRUE and s not in _FALSE:
                raise RunFileError(path, f"column {name!r}, line {row}: {raw!r} is not 0/1 or true/false")
            out.append(s in _TRUE)
        else:
            try:
                v = float(s)
            except ValueError:
                raise RunFileError(path, f"column {name!r}, line {row}: {raw!r} is not a number") from None
            if kind is int:
                if not math.isfinite(v) or not v.is_integer():
                    raise RunFileError(path, f"column {name!r}, line {row}: {raw!r} is not an integer")
                v = int(v)
            out.append(v)
    return out


def read_table(path: Path, fmt: CsvFormat) -> pd.DataFrame:
    """A run's CSV file as a DataFrame with every declared column (absent optional ones as ``nan``)
    typed, and undeclared columns kept (as numbers when every cell is one, else as text)."""
    import pandas as pd

    text = read_text(path)
    if not text.strip():
        raise RunFileError(path, "is empty (no header line)")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        rows = [r for r in reader if r]
    except csv.Error as e:
        raise RunFileError(path, f"is not a CSV table ({e})") from None
    header, body = [h.strip() for h in rows[0]], rows[1:]
    missing = [c.name for c in fmt.columns if c.required and c.name not in header]
    if missing:
        raise RunFileError(path, f"misses column(s) {', '.join(missing)} (it has {', '.join(header)})")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise RunFileError(path, f"has column(s) {', '.join(dup)} twice")
    for n, r in enumerate(body, start=2):
        if len(r) != len(header):
            raise RunFileError(path, f"line {n} has {len(r)} cells, the header {len(header)}")
    cells = {h: [r[i] for r in body] for i, h in enumerate(header)}
    data: dict[str, Any] = {}
    for c in fmt.columns:
        data[c.name] = (_column(path, c.name, cells[c.name], c.kind, c.required) if c.name in cells
                        else [math.nan if c.kind is not str else ""] * len(body))
    for h in header:
        if h in data:
            continue
        try:
            data[h] = _column(path, h, cells[h], float, required=False)
        except RunFileError:
            data[h] = cells[h]
    df = pd.DataFrame(data)
    for c in fmt.columns:
        if c.kind is int and c.name in cells:
            df[c.name] = df[c.name].astype("int64")
        elif c.kind is bool and c.name in cells:
            df[c.name] = df[c.name].astype(bool)
    return df


def read_trajectory(path: Path) -> pd.DataFrame:
    """trajectory.csv (see :data:`TRAJECTORY`)."""
    return read_table(path, TRAJECTORY)


def read_plans(path: Path) -> pd.DataFrame:
    """plans.csv (see :data:`PLANS`), one row per waypoint, extra columns as floats."""
    return read_table(path, PLANS)


@dataclass
class Convergence:
    """The best-so-far record of one solve: arrays of shape ``(records,)``, sorted by evaluations."""

    evaluations: NDArray[np.float64]
    best_objective: NDArray[np.float64]
    best_violation: NDArray[np.float64]

    def feasible_objective(self) -> NDArray[np.float64]:
        """Best objective where the best point is feasible, ``+inf`` where it is not (Deb's order)."""
        return np.where(self.best_violation == 0, self.best_objective, np.inf)


def read_convergence(path: Path) -> Convergence:
    """convergence.csv (see :data:`CONVERGENCE`); at least one record."""
    df = read_table(path, CONVERGENCE)
    if df.empty:
        raise RunFileError(path, "holds no record")
    df = df.sort_values("evaluations", kind="stable")  # keeps step interpolation valid
    return Convergence(df["evaluations"].to_numpy(float), df["best_objective"].to_numpy(float),
                       df["best_violation"].to_numpy(float))


# --- result.json --------------------------------------------------------------------------------------

_NUMBER = "a number"
_INT = "an integer"
_STR = "a string"
_BOOL = "true or false"
_DICT = "an object"
_LIST = "a list of numbers"


def _is(value: Any, kind: str) -> bool:
    if kind == _NUMBER:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind == _INT:
        return (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, float) and value.is_integer())
    if kind == _STR:
        return isinstance(value, str)
    if kind == _BOOL:
        return isinstance(value, bool)
    if kind == _DICT:
        return isinstance(value, dict)
    if kind == _LIST:
        return isinstance(value, list) and all(_is(v, _NUMBER) for v in value)
    raise AssertionError(kind)


# Every field the code reads, with its type; ``None`` (JSON null) is allowed where the second item is
# True: JSON has no inf or nan, so an infinite cost or an undefined clearance is written as null.
# Fields not listed here are kept as they are: newer runs may record more.
RESULT_FIELDS: dict[str, tuple[str, bool]] = {
    "optimizer": (_STR, False), "seed": (_INT, False), "scenario_seed": (_INT, False),
    "problem": (_STR, False), "constraint_rule": (_STR, False), "reference_lower_bound": (_BOOL, False),
    "optimizer_params": (_DICT, False), "budget": (_DICT, False), "machine": (_DICT, False),
    "config_hash": (_STR, False), "mission_wall_s": (_NUMBER, False),
    # a mission
    "outcome": (_STR, False), "terminal_time_s": (_NUMBER, False), "replans": (_INT, False),
    "min_threat_clearance_m": (_NUMBER, True), "max_turn_deg": (_NUMBER, False),
    "turn_violations": (_INT, False), "flown_length_m": (_NUMBER, False), "evaluations": (_INT, False),
    "evaluations_per_plan_median": (_NUMBER, False), "plan_seconds_median": (_NUMBER, False),
    "plan_seconds_max": (_NUMBER, False), "infeasible_plans": (_INT, False), "deadline_hits": (_INT, False),
    "first_plan": (_DICT, True), "scenario": (_DICT, False), "seconds_outside_airspace": (_NUMBER, False),
    "viability_overrides": (_INT, False), "escape_checked_plans": (_INT, False),
    "escape_passed_plans": (_INT, False),
    # a static problem
    "objective": (_NUMBER, True), "violation": (_NUMBER, True), "feasible": (_BOOL, False),
    "iterations": (_INT, False), "stop_reason": (_STR, False), "wall_s": (_NUMBER, False),
    "x": (_LIST, False), "paper_cost": (_NUMBER, True), "optimum_value": (_NUMBER, True),
    "lower_bound": (_NUMBER, True), "upper_bound": (_NUMBER, True),
}
FIRST_PLAN_FIELDS: dict[str, tuple[str, bool]] = {
    "objective": (_NUMBER, True), "paper_cost": (_NUMBER, True), "feasible": (_BOOL, False),
    "evaluations": (_INT, False), "iterations": (_INT, False), "wall_s": (_NUMBER, False),
    "x": (_LIST, False),
}
SCENARIO_FIELDS: dict[str, tuple[str, bool]] = {
    "half_width_m": (_NUMBER, False), "threat_radius_m": (_DICT, False), "uav": (_STR, False),
    "target": (_STR, False), "uav_range_m": (_NUMBER, False), "max_turn_deg": (_NUMBER, False),
}
REQUIRED_FIELDS = ("optimizer", "seed", "scenario_seed", "problem")


def _kind_of(v: Any) -> str:
    return {bool: "true/false", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "an object", type(None): "null"}.get(type(v), type(v).__name__)


def _check_fields(path: Path, data: Mapping[str, Any], fields: Mapping[str, tuple[str, bool]],
                  prefix: str = "") -> None:
    for key, (kind, nullable) in fields.items():
        if key not in data:
            continue
        v = data[key]
        if v is None and nullable:
            continue
        if not _is(v, kind):
            raise RunFileError(path, f"field '{prefix}{key}' is {v!r} ({_kind_of(v)}); expected {kind}")


def check_result(path: Path, data: Any) -> dict[str, Any]:
    """``data`` (a parsed result.json) if every known field has its type, else :class:`RunFileError`."""
    if not isinstance(data, dict):
        raise RunFileError(path, f"holds {_kind_of(data)}, not a JSON object")
    missing = [k for k in REQUIRED_FIELDS if k not in data]
    if missing:
        raise RunFileError(path, f"misses field(s) {', '.join(missing)}")
    _check_fields(path, data, RESULT_FIELDS)
    if isinstance(data.get("first_plan"), dict):
        _check_fields(path, data["first_plan"], FIRST_PLAN_FIELDS, "first_plan.")
    if isinstance(data.get("scenario"), dict):
        _check_fields(path, data["scenario"], SCENARIO_FIELDS, "scenario.")
        radii = data["scenario"].get("threat_radius_m", {})
        for k, v in radii.items():
            if not _is(v, _NUMBER):
                raise RunFileError(path, f"field 'scenario.threat_radius_m.{k}' is {v!r}; expected a number")
    return data


def read_result(path: Path) -> dict[str, Any]:
    """result.json as a dict, its known fields checked (see :data:`RESULT_FIELDS`)."""
    text = read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        what = ("is empty" if not text.strip()
                else f"is not valid JSON ({e.msg}, line {e.lineno} column {e.colno})")
        raise RunFileError(path, what) from None
    return check_result(path, data)


def _finite(x: float) -> float | None:
    """JSON has no inf or nan: such values are written as null."""
    return float(x) if math.isfinite(x) else None


def write_result(out_dir: Path, summary: Mapping[str, Any]) -> Path:
    """result.json; written last by a run, so that its presence means the run is complete."""
    path = out_dir / RESULT
    write_text_atomic(path, json.dumps(summary, indent=2) + "\n")
    return path


# --- a run, as written by the app ----------------------------------------------------------------------


def mission_summary(result: MissionResult, scenario: Scenario, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The content of result.json for a mission: ``meta`` (optimizer, seeds, config), the mission's
    figures, and what the figures need to know of the scenario (disks, airspace, roles, limits)."""
    walls = [p.wall_s for p in result.plans]
    evals = [p.evaluations for p in result.plans]
    fp, fprob = result.first_plan, result.first_problem
    first = None
    if fp is not None and fprob is not None:
        x = np.asarray(fp.x, dtype=float).reshape(1, -1)
        first = {
            "objective": _finite(fp.objective),
            "paper_cost": _finite(float(fprob.paper_cost(x)[0])),
            "feasible": bool(fp.feasible),
            "evaluations": int(fp.evaluations),
            "iterations": int(fp.iterations),
            "wall_s": float(result.plans[0].wall_s),
            "x": [float(v) for v in x[0]],
        }
    options = getattr(fprob, "options", {}) or {}
    scen: dict[str, Any] = {
        "half_width_m": float(scenario.half_width_m),
        "threat_radius_m": {a.name: float(a.radius_m) for a in scenario.threats},
        "uav": scenario.uav.name, "target": scenario.target.name,
        "uav_range_m": float(scenario.uav.radius_m),
    }
    if "max_turn_deg" in options:
        scen["max_turn_deg"] = float(options["max_turn_deg"])
    return {
        **meta,
        "outcome": result.outcome,
        "terminal_time_s": float(result.terminal_time_s),
        "replans": result.replans,
        "min_threat_clearance_m": _finite(result.min_threat_clearance_m),
        "max_turn_deg": float(result.max_turn_deg),
        "turn_violations": int(result.turn_violations),
        "flown_length_m": float(result.flown_length_m),
        "max_plan_deviation_m": float(result.max_plan_deviation_m),
        "mean_plan_deviation_m": float(result.mean_plan_deviation_m),
        "guidance_saturated_s": int(result.guidance_saturated_s),
        "fallback_plans": int(result.fallbacks),
        "robust_feasible_plans": sum(p.robust_feasible for p in result.plans),
        "seconds_outside_airspace": float(result.seconds_outside_airspace),
        "viability_overrides": int(result.viability_overrides),
        "escape_checked_plans": int(result.escape_checks),
        "escape_passed_plans": int(result.escape_passes),
        "planning": dict(result.planning),
        "evaluations": int(result.evaluations),
        "evaluations_per_plan_median": float(statistics.median(evals)) if evals else 0.0,
        "plan_seconds_median": float(statistics.median(walls)) if walls else 0.0,
        "plan_seconds_max": float(max(walls)) if walls else 0.0,
        "replan_seconds_median": float(statistics.median(p.replan_s for p in result.plans))
        if result.plans else 0.0,
        "infeasible_plans": sum(not p.feasible for p in result.plans),
        "deadline_hits": sum(p.stop_reason == "max_seconds" for p in result.plans),
        "first_plan": first,
        "scenario": scen,
    }


def write_mission(out_dir: Path, result: MissionResult, scenario: Scenario,
                  meta: Mapping[str, Any]) -> dict[str, Any]:
    """Every data file of a mission run into ``out_dir`` (result.json last); returns result.json's
    content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_trajectory(out_dir, result.trajectory)
    write_plans(out_dir, result.plans)
    if result.first_plan is not None:
        write_convergence(out_dir, result.first_plan.history)
    summary = mission_summary(result, scenario, meta)
    write_result(out_dir, summary)
    return summary


def static_summary(res: Any, problem: Any, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The content of result.json for a static problem: ``meta``, the solution, and the problem's known
    optimum (``optimum_value``) where it has one."""
    summary: dict[str, Any] = {
        **meta,
        "objective": _finite(res.objective),
        "violation": _finite(res.violation),
        "feasible": bool(res.feasible),
        "evaluations": int(res.evaluations),
        "iterations": int(res.iterations),
        "stop_reason": res.stop_reason,
        "wall_s": float(res.wall_time_s),
        "x": [float(v) for v in res.x],
    }
    if hasattr(problem, "paper_cost"):
        summary["paper_cost"] = _finite(float(problem.paper_cost(np.asarray(res.x).reshape(1, -1))[0]))
    if getattr(problem, "optimum_value", None) is not None:
        summary["optimum_value"] = _finite(float(problem.optimum_value))
    summary.update({k: _finite(float(v)) for k, v in res.extra.items()})
    return summary


def write_static(out_dir: Path, res: Any, problem: Any, meta: Mapping[str, Any]) -> dict[str, Any]:
    """convergence.csv and result.json of a static run; returns result.json's content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_convergence(out_dir, res.history)
    summary = static_summary(res, problem, meta)
    write_result(out_dir, summary)
    return summary


# --- a run, as read back ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Plan:
    """One replan read back: its time (s), waypoints ``(K, 2)`` in metres, and whether it was feasible."""

    t_s: float
    waypoints_m: NDArray[np.float64]
    feasible: bool


@dataclass
class Run:
    """A run directory read back through the readers above. ``trajectory``/``plans`` are ``None`` for a
    static problem, ``convergence`` for a mission that never planned."""

    path: Path
    result: dict[str, Any]
    trajectory: pd.DataFrame | None
    plans: pd.DataFrame | None
    convergence: Convergence | None

    @property
    def is_mission(self) -> bool:
        return self.trajectory is not None

    @property
    def scenario(self) -> dict[str, Any]:
        return self.result.get("scenario") or {}

    @property
    def aircraft(self) -> list[str]:
        """Aircraft names in file order (UAV0, target, threats)."""
        return list(dict.fromkeys(self.trajectory["aircraft"])) if self.trajectory is not None else []

    @property
    def uav(self) -> str:
        """UAV0's name (result.json's ``scenario.uav``; older runs: the first aircraft)."""
        return str(self.scenario.get("uav") or self.aircraft[0])

    @property
    def target(self) -> str:
        return str(self.scenario.get("target") or self.aircraft[1])

    def tracks(self) -> dict[str, NDArray[np.float64]]:
        """Every aircraft's rows ``(t_s, x_m, y_m, heading_deg)``, sorted by time, in file order."""
        if self.trajectory is None:
            return {}
        df = self.trajectory
        return {name: g.sort_values("t", kind="stable")[["t", "x", "y", "heading_deg"]].to_numpy(float)
                for name, g in df.groupby("aircraft", sort=False)}

    def plan_list(self) -> list[Plan]:
        """The replans in time order, waypoints in index order."""
        if self.plans is None:
            return []
        out = []
        for t, g in self.plans.groupby("t", sort=True):
            g = g.sort_values("index", kind="stable")
            out.append(Plan(float(t), g[["x", "y"]].to_numpy(float), bool(g["feasible"].iloc[0])))
        return out

    def replans(self) -> pd.DataFrame:
        """plans.csv reduced to one row per replan (the waypoint columns dropped)."""
        if self.plans is None:
            import pandas as pd

            return pd.DataFrame()
        df = self.plans.drop(columns=["index", "x", "y"])
        return df.groupby("t", sort=True, as_index=False).first()


def read_run(run_dir: Path) -> Run:
    """Every file of a run directory, checked; :class:`RunFileError` for the first one that cannot be
    used. trajectory.csv and plans.csv are read where they exist (missions), convergence.csv where it
    exists (every run that solved at least one plan)."""
    run_dir = Path(run_dir)
    result = read_result(run_dir / RESULT)

    def optional(name: str, reader: Callable[[Path], Any]) -> Any:
        p = run_dir / name
        return reader(p) if p.exists() else None

    traj = optional(TRAJECTORY.file_name, read_trajectory)
    plans = optional(PLANS.file_name, read_plans)
    if "outcome" in result and traj is None:
        raise RunFileError(run_dir / TRAJECTORY.file_name, "no such file (result.json is a mission's)")
    return Run(run_dir, result, traj, plans, optional(CONVERGENCE.file_name, read_convergence))
