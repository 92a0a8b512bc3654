"""The files of a run: the one module that knows the generic part of their layout, a writer and a reader
for each, and the engine that a task's own files are declared with.

- ``result.json``: what the run was (optimizer, seeds, task, problem and its parameters, budget, machine)
  and what it gave (a static problem's solution, or a task's figures: see the task's module);
- ``convergence.csv``: the best-so-far record of the static solve (or of a task's first solve).

A task declares its own CSV files with :class:`CsvFormat` (e.g. the UAV mission's trajectory.csv and
plans.csv: :mod:`metaopt.uav.run_files`) and reads them back into :attr:`Run.tables`. The run writes its
files, then draws its figures from them through the readers below, which the report, ``resume=true`` and
the benchmarks use as well. Readers accept columns they do not know (written by newer code) and optional
columns that are absent (older runs: read as ``nan``). A file that is not UTF-8, is not valid JSON or CSV,
misses a required column or field, or holds a value of the wrong type raises :class:`RunFileError`,
whose one-line message names the file and what is wrong.

Every file is written to a temporary name and renamed into place, and ``result.json`` is written after
the other files, so a directory with a ``result.json`` holds a complete run.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd

RESULT = "result.json"


class RunFileError(ValueError):
    """A run file that cannot be used; ``str()`` is one line: the file, then what is wrong."""

    def __init__(self, path: Path | str, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)
        self.problem = problem


# --- the CSV files: columns declared once -------------------------------------------------------------


def write_g(v: Any) -> str:
    """A number in ``%g`` form (times in whole or simple seconds)."""
    return f"{v:g}"


def write_f6(v: Any) -> str:
    """A number with six decimals (positions in metres: micrometres)."""
    return f"{v:.6f}"


def write_full(v: Any) -> str:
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


CONVERGENCE = CsvFormat("convergence.csv", (
    Column("iteration", int, "iteration (0: after initialisation)"),
    Column("evaluations", int, "evaluations spent by the end of that iteration"),
    Column("best_objective", float, "objective of the best point so far (under the run's ranking)",
           write=write_full),
    Column("best_violation", float, "violation of that point (0: feasible)", write=write_full),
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
                extra: Sequence[str] = (), extra_write: Callable[[Any], str] = write_full) -> Path:
    """Write ``rows`` (values in the order of ``fmt.columns``, then of ``extra``) as ``fmt.file_name``.

    A value of ``None`` is written as an empty cell (an optional value that is absent)."""
    writers = [c.write for c in fmt.columns] + [extra_write] * len(extra)
    path = out_dir / fmt.file_name
    write_csv_atomic(path, fmt.names + list(extra),
               ([("" if v is None else w(v)) for w, v in zip(writers, row, strict=True)] for row in rows))
    return path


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


def read_columns(path: Path, fmt: CsvFormat) -> dict[str, list[Any]]:
    """A run's CSV file as ``{column: cells}``, every declared column typed (absent optional ones as
    ``nan``) and undeclared columns kept (as numbers when every cell is one, else as text), without
    pandas (a run's own figures read its files this way: pandas costs a quarter of a second to import)."""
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
    return data


def read_table(path: Path, fmt: CsvFormat) -> pd.DataFrame:
    """A run's CSV file as a DataFrame (:func:`read_columns`); integer and boolean columns typed so."""
    import pandas as pd

    data = read_columns(path, fmt)
    present = set(_header(path))
    df = pd.DataFrame(data)
    for c in fmt.columns:
        if c.kind is int and c.name in present:
            df[c.name] = df[c.name].astype("int64")
        elif c.kind is bool and c.name in present:
            df[c.name] = df[c.name].astype(bool)
    return df


def _header(path: Path) -> list[str]:
    first = read_text(path).splitlines()[0]
    return [h.strip() for h in next(csv.reader([first]))]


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
    data = read_columns(path, CONVERGENCE)
    if not data["evaluations"]:
        raise RunFileError(path, "holds no record")
    evaluations = np.asarray(data["evaluations"], dtype=float)
    order = np.argsort(evaluations, kind="stable")  # keeps step interpolation valid
    return Convergence(evaluations[order], np.asarray(data["best_objective"], dtype=float)[order],
                       np.asarray(data["best_violation"], dtype=float)[order])


# --- result.json --------------------------------------------------------------------------------------

# The types a field of result.json may have (the names are what an error message says).
NUMBER = "a number"
INT = "an integer"
STR = "a string"
BOOL = "true or false"
DICT = "an object"
LIST = "a list of numbers"


def _is(value: Any, kind: str) -> bool:
    if kind == NUMBER:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind == INT:
        return (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, float) and value.is_integer())
    if kind == STR:
        return isinstance(value, str)
    if kind == BOOL:
        return isinstance(value, bool)
    if kind == DICT:
        return isinstance(value, dict)
    if kind == LIST:
        return isinstance(value, list) and all(_is(v, NUMBER) for v in value)
    raise AssertionError(kind)


#: A result.json schema: ``{field: (type, nullable)}``. JSON has no inf or nan, so an infinite cost or an
#: undefined value is written as null where ``nullable``. Fields not listed are kept as they are (newer
#: runs may record more).
Fields = Mapping[str, tuple[str, bool]]

# Every field the generic code reads, with its type; a task adds its own (Task.result_fields).
RESULT_FIELDS: dict[str, tuple[str, bool]] = {
    "optimizer": (STR, False), "seed": (INT, False), "scenario_seed": (INT, False),
    "problem": (STR, False), "task": (STR, False), "problem_params": (DICT, False),
    "constraint_rule": (STR, False), "reference_lower_bound": (BOOL, False),
    "optimizer_params": (DICT, False), "budget": (DICT, False), "machine": (DICT, False),
    "config_hash": (STR, False),
    # a static problem
    "objective": (NUMBER, True), "violation": (NUMBER, True), "feasible": (BOOL, False),
    "evaluations": (INT, False), "iterations": (INT, False), "stop_reason": (STR, False),
    "wall_s": (NUMBER, False), "x": (LIST, False), "paper_cost": (NUMBER, True),
    "optimum_value": (NUMBER, True), "lower_bound": (NUMBER, True), "upper_bound": (NUMBER, True),
}
REQUIRED_FIELDS = ("optimizer", "seed", "scenario_seed", "problem")


def _kind_of(v: Any) -> str:
    return {bool: "true/false", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "an object", type(None): "null"}.get(type(v), type(v).__name__)


def check_fields(path: Path, data: Mapping[str, Any], fields: Fields, prefix: str = "") -> None:
    """:class:`RunFileError` naming the first field of ``data`` listed in ``fields`` whose value has
    another type (``prefix`` names the enclosing object in the message: ``first_plan.``)."""
    for key, (kind, nullable) in fields.items():
        if key not in data:
            continue
        v = data[key]
        if v is None and nullable:
            continue
        if not _is(v, kind):
            raise RunFileError(path, f"field '{prefix}{key}' is {v!r} ({_kind_of(v)}); expected {kind}")


def check_result(path: Path, data: Any) -> dict[str, Any]:
    """``data`` (a parsed result.json) if every generic field has its type, else :class:`RunFileError`."""
    if not isinstance(data, dict):
        raise RunFileError(path, f"holds {_kind_of(data)}, not a JSON object")
    missing = [k for k in REQUIRED_FIELDS if k not in data]
    if missing:
        raise RunFileError(path, f"misses field(s) {', '.join(missing)}")
    check_fields(path, data, RESULT_FIELDS)
    return data


def read_result(path: Path) -> dict[str, Any]:
    """result.json as a dict, its generic fields checked (see :data:`RESULT_FIELDS`)."""
    text = read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        what = ("is empty" if not text.strip()
                else f"is not valid JSON ({e.msg}, line {e.lineno} column {e.colno})")
        raise RunFileError(path, what) from None
    return check_result(path, data)


def finite(x: float) -> float | None:
    """JSON has no inf or nan: such values are written as null."""
    return float(x) if math.isfinite(x) else None


def write_result(out_dir: Path, summary: Mapping[str, Any]) -> Path:
    """result.json; written last by a run, so that its presence means the run is complete."""
    path = out_dir / RESULT
    write_text_atomic(path, json.dumps(summary, indent=2) + "\n")
    return path


# --- a static run -------------------------------------------------------------------------------------


def static_summary(res: Any, problem: Any, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The content of result.json for a static problem: ``meta``, the solution, and the problem's known
    optimum (``optimum_value``) where it has one."""
    summary: dict[str, Any] = {
        **meta,
        "objective": finite(res.objective),
        "violation": finite(res.violation),
        "feasible": bool(res.feasible),
        "evaluations": int(res.evaluations),
        "iterations": int(res.iterations),
        "stop_reason": res.stop_reason,
        "wall_s": float(res.wall_time_s),
        "x": [float(v) for v in res.x],
    }
    if hasattr(problem, "paper_cost"):
        summary["paper_cost"] = finite(float(problem.paper_cost(np.asarray(res.x).reshape(1, -1))[0]))
    if getattr(problem, "optimum_value", None) is not None:
        summary["optimum_value"] = finite(float(problem.optimum_value))
    summary.update({k: finite(float(v)) for k, v in res.extra.items()})
    return summary


def write_static(out_dir: Path, res: Any, problem: Any, meta: Mapping[str, Any]) -> dict[str, Any]:
    """convergence.csv and result.json of a static run; returns result.json's content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_convergence(out_dir, res.history)
    summary = static_summary(res, problem, meta)
    write_result(out_dir, summary)
    return summary


# --- a run, as read back ------------------------------------------------------------------------------


@dataclass
class Run:
    """A run directory read back through the readers above: its result.json, its convergence.csv
    (``None`` where the run solved nothing) and the task's own tables (``{file name: DataFrame}``)."""

    path: Path
    result: dict[str, Any]
    convergence: Convergence | None
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)


def read_run(run_dir: Path, result: dict[str, Any] | None = None) -> Run:
    """result.json (read here unless given) and convergence.csv of a run directory, checked;
    :class:`RunFileError` for the first one that cannot be used. A task's own files are read by the
    task (:meth:`metaopt.task.Task.read_run`)."""
    run_dir = Path(run_dir)
    if result is None:
        result = read_result(run_dir / RESULT)
    conv_path = run_dir / CONVERGENCE.file_name
    return Run(run_dir, result, read_convergence(conv_path) if conv_path.exists() else None)
