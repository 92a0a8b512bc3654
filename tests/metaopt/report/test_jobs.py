"""metaopt.report.jobs, fault injection into the report's input: files that cannot be decoded, result.json
fields of the wrong type, CSV files that miss a column or hold a bad cell.

A job whose files cannot be used is listed as ``unreadable`` with one line naming the file and what is
wrong, and left out of every table, while the other jobs are reported. Grouped by boundary: decoding,
result.json, CSV columns, CSV cells, what must still work. The command line's faults are in
test_cli.py beside this file, the readers' in tests/metaopt/test_run_files.py."""

from __future__ import annotations

import csv
import json
import math

import pytest
from sweep_files import write_static

import metaopt.report as report
from metaopt import run_files
from metaopt.uav import run_files as mission_files

BAD = "wpa seed 0"  # the job every case damages: batch/0




def job0(sweep):
    return sweep / "batch" / "0"


def build(sweep, tmp_path, **kw):
    lines = []
    rep = report.build_report([sweep], tmp_path / "out", figures=False, echo=lines.append, **kw)
    return rep, lines


def assert_skipped(sweep, tmp_path, file_name, *needles):
    """The damaged job is unreadable, its reason one line naming ``file_name`` and each needle; the
    five others are reported."""
    rep, lines = build(sweep, tmp_path)
    bad = [j for j in rep.jobs if not j.ok]
    assert len(bad) == 1 and bad[0].path == job0(sweep) and bad[0].status == "unreadable"
    reason = bad[0].reason
    assert "\n" not in reason and file_name in reason, reason
    for n in needles:
        assert n in reason, reason
    assert sum(j.ok for j in rep.jobs) == 5 and len(rep.summary) == 2
    assert rep.summary.set_index("arm").loc["wpa", "jobs_ok"] == 2
    assert rep.summary.set_index("arm").loc["wpa", "jobs_unreadable"] == 1
    assert any(ln.startswith("  unreadable: ") and reason in ln for ln in lines)
    tidy = list(csv.DictReader((tmp_path / "out" / "tidy.csv").open()))
    row = next(r for r in tidy if r["job"] == "batch/0")
    assert row["status"] == "unreadable" and row["reason"] == reason
    # the anytime table counts the readable runs only (a missing column is not read as nan)
    at = list(csv.DictReader((tmp_path / "out" / "anytime.csv").open()))
    assert {r["runs"] for r in at if r["arm"] == "wpa"} == {"2"}
    return reason


# --- decoding ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["result.json", "trajectory.csv", "plans.csv", "convergence.csv",
                                  ".hydra/config.yaml", ".hydra/overrides.yaml"])
def test_a_file_that_is_not_utf8(sweep, tmp_path, name):
    path = job0(sweep) / name
    path.write_bytes(path.read_bytes()[:20] + b"\xff\xfe caf\xe9 " + path.read_bytes()[20:])
    assert_skipped(sweep, tmp_path, name, "is not UTF-8 text (byte 0xff at offset 20)")


def test_an_error_txt_that_is_not_utf8_is_still_a_failed_job(sweep, tmp_path):
    d = sweep / "batch" / "9"
    d.mkdir()
    (d / "error.txt").write_bytes(b"RuntimeError: bad \xff byte\n")
    rep, _ = build(sweep, tmp_path)
    j = next(j for j in rep.jobs if j.path == d)
    assert j.status == "failed" and j.reason == "RuntimeError: bad \ufffd byte"


def test_a_multirun_yaml_that_is_not_utf8_is_one_line(sweep, tmp_path, capsys):
    (sweep / "multirun.yaml").write_bytes(b"hydra: \xff\n")
    assert report.main([str(sweep), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "multirun.yaml" in err and "not UTF-8" in err


@pytest.mark.parametrize("text, needle", [
    ('{"optimizer": "wpa", "seed": 0', "is not valid JSON"),
    ("", "is empty"),
    ("   \n", "is empty"),
    ("[1, 2]", "holds a list, not a JSON object"),
    ('"wpa"', "holds a string, not a JSON object"),
    ("null", "holds null, not a JSON object"),
    ('{"optimizer": "wpa", "seed": NaN, "scenario_seed": 0, "problem": "paper"}', "field 'seed'"),
])
def test_result_json_that_is_not_an_object(sweep, tmp_path, text, needle):
    (job0(sweep) / "result.json").write_text(text)
    assert_skipped(sweep, tmp_path, "result.json", needle)


def test_a_truncated_result_json(sweep, tmp_path):
    path = job0(sweep) / "result.json"
    path.write_text(path.read_text()[: len(path.read_text()) // 2])
    assert_skipped(sweep, tmp_path, "result.json", "is not valid JSON")


# --- result.json: fields of the wrong type ----------------------------------------------------------------


def _set(d, dotted, value):
    *head, last = dotted.split(".")
    for k in head:
        d = d[k]
    if value is KeyError:
        del d[last]
    else:
        d[last] = value


@pytest.mark.parametrize("field, value, needle", [
    ("seed", "abc", "field 'seed' is 'abc' (a string); expected an integer"),
    ("seed", 1.5, "expected an integer"),
    ("seed", True, "field 'seed' is True (true/false)"),
    ("scenario_seed", None, "field 'scenario_seed' is None (null)"),
    ("optimizer", 3, "field 'optimizer' is 3 (an integer); expected a string"),
    ("problem", ["paper"], "field 'problem'"),
    ("outcome", 7, "field 'outcome'"),
    ("terminal_time_s", "fast", "field 'terminal_time_s' is 'fast'"),
    ("terminal_time_s", True, "field 'terminal_time_s' is True"),
    ("terminal_time_s", None, "field 'terminal_time_s' is None"),
    ("replans", 2.5, "field 'replans'"),
    ("min_threat_clearance_m", "far", "field 'min_threat_clearance_m'"),
    ("turn_violations", "2", "field 'turn_violations'"),
    ("evaluations_per_plan_median", [1], "field 'evaluations_per_plan_median'"),
    ("optimizer_params", [], "field 'optimizer_params' is [] (a list); expected an object"),
    ("budget", 5, "field 'budget'"),
    ("machine", "x", "field 'machine'"),
    ("first_plan", [], "field 'first_plan'"),
    ("first_plan.feasible", "yes", "field 'first_plan.feasible' is 'yes'"),
    ("first_plan.objective", "x", "field 'first_plan.objective'"),
    ("first_plan.evaluations", -0.5, "field 'first_plan.evaluations'"),
    ("first_plan.x", ["a"], "field 'first_plan.x'"),
    ("scenario", "paper", "field 'scenario'"),
    ("scenario.half_width_m", None, "field 'scenario.half_width_m'"),
    ("scenario.threat_radius_m", [3000], "field 'scenario.threat_radius_m'"),
    ("scenario.threat_radius_m.threat1", "big", "field 'scenario.threat_radius_m.threat1'"),
    ("scenario.uav", 0, "field 'scenario.uav'"),
    ("seed", KeyError, "misses field(s) seed"),
    ("optimizer", KeyError, "misses field(s) optimizer"),
    ("problem", KeyError, "misses field(s) problem"),
])
def test_result_json_with_a_mistyped_or_missing_field(sweep, tmp_path, field, value, needle):
    path = job0(sweep) / "result.json"
    r = json.loads(path.read_text())
    _set(r, field, value)
    path.write_text(json.dumps(r))
    assert_skipped(sweep, tmp_path, "result.json", needle)


@pytest.mark.parametrize("field, value, needle", [
    ("objective", "x", "field 'objective'"),
    ("feasible", 1, "field 'feasible' is 1 (an integer); expected true or false"),
    ("x", "abc", "field 'x'"),
    ("optimum_value", "zero", "field 'optimum_value'"),
    ("stop_reason", None, "field 'stop_reason'"),
])
def test_a_static_result_with_a_mistyped_field(tmp_path, field, value, needle):
    for seed in range(3):
        write_static(tmp_path / "s" / str(seed), "de", seed, 0.5 + seed)
    path = tmp_path / "s" / "0" / "result.json"
    r = json.loads(path.read_text())
    r[field] = value
    path.write_text(json.dumps(r))
    rep = report.build_report([tmp_path / "s"], tmp_path / "out", figures=False, echo=lambda s: None)
    bad = [j for j in rep.jobs if not j.ok]
    assert len(bad) == 1 and needle in bad[0].reason and "result.json" in bad[0].reason
    assert rep.summary.set_index("arm").loc["de", "jobs_ok"] == 2


# --- CSV files: a required column missing ----------------------------------------------------------------


def _rewrite(path, fn):
    rows = list(csv.reader(path.open(newline="")))
    rows = fn(rows)
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)


COLUMNS = [(f.file_name, c.name) for f in (mission_files.TRAJECTORY, mission_files.PLANS, run_files.CONVERGENCE)
           for c in f.columns if c.required]


@pytest.mark.parametrize("name, column", COLUMNS, ids=[f"{n}-{c}" for n, c in COLUMNS])
def test_a_csv_missing_a_required_column(sweep, tmp_path, name, column):
    def drop(rows):
        i = rows[0].index(column)
        return [r[:i] + r[i + 1:] for r in rows]

    _rewrite(job0(sweep) / name, drop)
    assert_skipped(sweep, tmp_path, name, f"misses column(s) {column}")


# --- CSV files: bad cells and shapes ---------------------------------------------------------------------


def _cell(name, column, value):
    def fn(rows):
        rows[1][rows[0].index(column)] = value
        return rows

    return name, fn


CELLS = {
    "not a number": (*_cell("trajectory.csv", "x", "abc"), "column 'x', line 2: 'abc' is not a number"),
    "not an integer": (*_cell("plans.csv", "evaluations", "1.5"), "'1.5' is not an integer"),
    "integer inf": (*_cell("convergence.csv", "iteration", "inf"), "'inf' is not an integer"),
    "not a bool": (*_cell("plans.csv", "feasible", "maybe"), "'maybe' is not 0/1 or true/false"),
    "empty required cell": (*_cell("convergence.csv", "best_violation", ""), "column 'best_violation', line 2: "
                                                                             "empty cell"),
    "empty text cell": (*_cell("trajectory.csv", "aircraft", " "), "column 'aircraft', line 2: empty cell"),
    "short row": ("convergence.csv", lambda rows: rows[:-1] + [rows[-1][:2]], "has 2 cells, the header 4"),
    "long row": ("plans.csv", lambda rows: rows[:2] + [rows[2] + ["x"]] + rows[3:], "line 3 has 13 cells"),
    "duplicate column": ("trajectory.csv", lambda rows: [r + [r[2]] for r in rows], "has column(s) x twice"),
    "no record": ("convergence.csv", lambda rows: rows[:1], "holds no record"),
    "empty file": ("plans.csv", lambda rows: [], "is empty (no header line)"),
}


@pytest.mark.parametrize("case", list(CELLS))
def test_a_csv_with_a_bad_cell_or_shape(sweep, tmp_path, case):
    name, fn, needle = CELLS[case]
    _rewrite(job0(sweep) / name, fn)
    assert_skipped(sweep, tmp_path, name, needle)


def test_a_mission_without_its_trajectory(sweep, tmp_path):
    (job0(sweep) / "trajectory.csv").unlink()
    assert_skipped(sweep, tmp_path, "trajectory.csv", "no such file (result.json is a mission's)")


def test_a_csv_that_is_a_directory(sweep, tmp_path):
    (job0(sweep) / "plans.csv").unlink()
    (job0(sweep) / "plans.csv").mkdir()
    assert_skipped(sweep, tmp_path, "plans.csv", "cannot be read")


def test_a_hydra_config_that_is_not_yaml(sweep, tmp_path):
    (job0(sweep) / ".hydra" / "config.yaml").write_text("optimizer: [unclosed\n")
    assert_skipped(sweep, tmp_path, "config.yaml", "is not valid YAML")


# --- what still works: newer and older files -------------------------------------------------------------


def test_extra_columns_and_keys_are_kept_not_refused(sweep, tmp_path):
    _rewrite(job0(sweep) / "trajectory.csv",
             lambda rows: [rows[0] + ["bank_angle_deg"]] + [r + ["1.5" if r[1] == "uav0" else ""] for r in rows[1:]])
    _rewrite(job0(sweep) / "plans.csv",
             lambda rows: [rows[0] + ["fallback"]] + [r + ["turn_left"] for r in rows[1:]])
    path = job0(sweep) / "result.json"
    r = json.loads(path.read_text())
    r.update({"max_plan_deviation_m": 3.5, "planning": {"threat_model": "static", "horizon_m": None}})
    path.write_text(json.dumps(r))
    rep, _ = build(sweep, tmp_path)
    assert all(j.ok for j in rep.jobs)
    run = rep.jobs[0].run
    assert run.plans["fallback"].tolist()[0] == "turn_left"  # text, since not every cell is a number
    assert rep.tidy.set_index("job").loc["batch/0", "planning_threat_model"] == "static"


def test_a_job_without_convergence_is_reported_without_it(sweep, tmp_path):
    (job0(sweep) / "convergence.csv").unlink()
    rep, _ = build(sweep, tmp_path)
    assert all(j.ok for j in rep.jobs)
    assert rep.anytime[0].spent["wpa"].size == 2


def test_nulls_where_json_has_no_inf(sweep, tmp_path):
    path = job0(sweep) / "result.json"
    r = json.loads(path.read_text())
    r["min_threat_clearance_m"], r["first_plan"]["paper_cost"], r["first_plan"] = None, None, None
    path.write_text(json.dumps(r))
    rep, _ = build(sweep, tmp_path)
    assert all(j.ok for j in rep.jobs)
    assert math.isnan(rep.tidy.set_index("job").loc["batch/0", "t0_feasible"])
