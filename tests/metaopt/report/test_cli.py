"""``python -m metaopt.report``'s command line: a bad option or place is one line with exit status 2 and
nothing written, an existing report is replaced whole, a failing report leaves the old one."""

from __future__ import annotations

import os

import pytest
from sweep_files import JOBS, write_job

import metaopt.report as report

# --- faults: the command line (one line, exit 2, nothing written) -------------------------------------------


OPTIONS = {
    "lower-bound nan": (["--lower-bound", "nan"], "--lower-bound=nan: must be a finite number"),
    "lower-bound inf": (["--lower-bound", "inf"], "--lower-bound=inf: must be a finite number"),
    "lower-bound -inf": (["--lower-bound=-inf"], "--lower-bound=-inf: must be a finite number"),
    "lower-bound text": (["--lower-bound", "low"], "--lower-bound='low': not a number"),
    "target-gap 0": (["--target-gap", "0"], "--target-gap=0: must be a finite number > 0"),
    "target-gap negative": (["--target-gap=-1"], "--target-gap=-1: must be a finite number > 0"),
    "target-gap nan": (["--target-gap", "nan"], "--target-gap=nan"),
    "target-gap inf": (["--target-gap", "inf"], "--target-gap=inf"),
    "seed negative": (["--seed-for-figures=-1"], "--seed-for-figures=-1: must be >= 0"),
    "seed text": (["--seed-for-figures", "x"], "--seed-for-figures='x': not an integer"),
    "arm-by unknown": (["--arm-by", "optimizer.nope"], "--arm-by optimizer.nope: not a configuration key"),
    "arm-by empty": (["--arm-by", ","], "--arm-by ',': name at least one configuration key"),
    "unknown option": (["--colour", "red"], "unrecognized arguments: --colour red"),
}


@pytest.mark.parametrize("case", list(OPTIONS))
def test_a_bad_option_is_one_line_and_writes_nothing(sweep, tmp_path, capsys, case):
    args, needle = OPTIONS[case]
    out = tmp_path / "out"
    assert report.main([str(sweep), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and needle in err, err
    assert "Traceback" not in err and not out.exists()


def _file(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    return f


PLACES = {
    "out is a file": (lambda t, s: ["--out", str(_file(t))], "--out {}: exists and is not a directory"),
    "out below a file": (lambda t, s: ["--out", str(_file(t) / "report")], "is not a writable directory"),
    "ioh is a file": (lambda t, s: ["--out", str(t / "out"), "--ioh", str(_file(t))],
                      "--ioh {}: exists and is not a directory"),
    "sweep missing": (lambda t, s: [str(t / "nope")], "sweep directory {} does not exist"),
    "sweep is a file": (lambda t, s: [str(_file(t))], "is not a directory"),
    "sweep empty": (lambda t, s: [str((t / "empty").mkdir() or t / "empty")], "holds no job"),
    "second sweep missing": (lambda t, s: [str(t / "gone")], "sweep directory {} does not exist"),
}


@pytest.mark.parametrize("case", list(PLACES))
def test_a_bad_place_is_one_line_and_writes_nothing(sweep, tmp_path, capsys, case):
    make, needle = PLACES[case]
    extra = make(tmp_path, sweep)
    args = [str(sweep), *extra] if case.startswith(("out", "ioh", "second")) else list(extra)
    if not any(a == "--out" for a in args):
        args += ["--out", str(tmp_path / "out")]
    assert report.main(args) == 2
    err = capsys.readouterr().err.strip()
    path = next((a for a in reversed(extra) if a.startswith(str(tmp_path))), "")
    assert err.count("\n") == 0 and needle.format(path) in err, err
    assert not (tmp_path / "out").exists() and not (sweep / "report").exists()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_out_directory(sweep, tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert report.main([str(sweep), "--out", str(ro / "report")]) == 2
        assert "is not a writable directory" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_an_existing_report_is_replaced_whole_and_other_directories_are_refused(sweep, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("an old report")
    (out / "old.txt").write_text("of the old report")
    assert report.main([str(sweep), "--out", str(out), "--no-figures"]) == 0
    assert not (out / "old.txt").exists() and "# metaopt report" in (out / "report.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "sweep"]  # nothing staged is left
    # a directory that is not a report (here: the sweep itself, and a folder of other files) is never replaced
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    for target in (other, sweep):
        assert report.main([str(sweep), "--out", str(target), "--no-figures"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "exists and is not a report" in err, err
    assert (other / "notes.txt").read_text() == "keep" and (sweep / "batch" / "0" / "result.json").is_file()


def test_a_report_that_fails_leaves_the_old_one_and_nothing_half_written(sweep, tmp_path, monkeypatch):
    from metaopt.report import figures

    out, ioh_dir = tmp_path / "out", tmp_path / "ioh"
    assert report.main([str(sweep), "--out", str(out), "--no-figures", "--ioh", str(ioh_dir)]) == 0
    before = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()
              and not p.is_relative_to(sweep)}

    def boom(*args, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(figures, "all_figures", boom)
    assert report.main([str(sweep), "--out", str(out), "--ioh", str(ioh_dir)]) == 2
    after = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()
             and not p.is_relative_to(sweep)}
    assert after == before  # the old report and export as they were, no staging folder left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ioh", "out", "sweep"]


def test_every_job_unreadable_exits_1_and_lists_them(tmp_path, capsys):
    for n, seed in enumerate((0, 1)):
        d = write_job(tmp_path / "s" / str(n), "wpa", seed, JOBS[("wpa", seed)])
        (d / "result.json").write_text("{")
    assert report.main([str(tmp_path / "s"), "--no-figures"]) == 1
    md = (tmp_path / "s" / "report" / "report.md").read_text()
    assert md.count("is not valid JSON") == 2 and "0 ok, 0 failed, 2 unreadable" in md
