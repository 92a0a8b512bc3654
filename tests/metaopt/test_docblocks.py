"""metaopt.docblocks: blocks read, replaced in place (and nothing else touched), bad markers refused with
the page and the block named and the page left as it was; every page of the repository parses."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import ROOT

from metaopt import docblocks as db

PAGE = """# Title

Hand-written text.

<!-- BEGIN GENERATED: first -->
old line 1
old line 2
<!-- END GENERATED: first -->

More hand-written text: <!-- BEGIN GENERATED: first --> inside a line is text, not a marker.

<!-- BEGIN GENERATED: bench.second:x/y-z -->
<!-- END GENERATED: bench.second:x/y-z -->
tail without newline"""


@pytest.fixture
def page(tmp_path: Path) -> Path:
    p = tmp_path / "page.md"
    p.write_text(PAGE)
    return p


def test_read_and_list(page):
    assert db.block_names(page) == ["first", "bench.second:x/y-z"]
    assert db.read_block(page, "first") == "old line 1\nold line 2\n"
    assert db.read_block(page, "bench.second:x/y-z") == ""


def test_replace_changes_only_the_block(page):
    db.replace_block(page, "first", "new 1\n\nnew 3")  # no final newline: one is added
    text = page.read_text()
    assert text == PAGE.replace("old line 1\nold line 2\n", "new 1\n\nnew 3\n")
    assert db.read_block(page, "first") == "new 1\n\nnew 3\n"
    db.replace_blocks(page, {"bench.second:x/y-z": "a\n", "first": ""})
    assert db.read_block(page, "first") == "" and db.read_block(page, "bench.second:x/y-z") == "a\n"
    assert page.read_text().endswith("<!-- END GENERATED: bench.second:x/y-z -->\ntail without newline")
    assert page.read_text().startswith("# Title\n\nHand-written text.\n\n<!-- BEGIN GENERATED: first -->\n"
                                       "<!-- END GENERATED: first -->\n")


def test_replace_round_trips_and_keeps_crlf_and_mode(tmp_path):
    p = tmp_path / "win.md"
    p.write_bytes(b"a\r\n<!-- BEGIN GENERATED: b -->\r\nx\r\n<!-- END GENERATED: b -->\r\nz\r\n")
    os.chmod(p, 0o644)
    assert db.read_block(p, "b") == "x\r\n"
    db.replace_block(p, "b", db.read_block(p, "b"))
    assert p.read_bytes() == b"a\r\n<!-- BEGIN GENERATED: b -->\r\nx\r\n<!-- END GENERATED: b -->\r\nz\r\n"
    db.replace_block(p, "b", "y\n")
    assert p.read_bytes() == b"a\r\n<!-- BEGIN GENERATED: b -->\r\ny\n<!-- END GENERATED: b -->\r\nz\r\n"
    assert os.stat(p).st_mode & 0o777 == 0o644
    assert [f.name for f in tmp_path.iterdir()] == ["win.md"]  # no temporary file left


def test_check_block(page):
    assert db.check_block(page, "first", "old line 1\nold line 2") == ""
    stale = db.check_block(page, "first", "old line 1\nnew line 2\n")
    assert "block 'first' is out of date" in stale and "-old line 2" in stale and "+new line 2" in stale


BAD = {
    "missing END": ("<!-- BEGIN GENERATED: a -->\nx\n", "block 'a' (line 1) has no END marker"),
    "END without BEGIN": ("x\n<!-- END GENERATED: a -->\n", "END marker of block 'a' (line 2) with no BEGIN"),
    "END of another block": ("<!-- BEGIN GENERATED: a -->\n<!-- END GENERATED: b -->\n",
                             "END marker of block 'b' (line 2) inside block 'a'"),
    "nested": ("<!-- BEGIN GENERATED: a -->\n<!-- BEGIN GENERATED: b -->\n<!-- END GENERATED: b -->\n"
               "<!-- END GENERATED: a -->\n", "block 'a' (line 1) has no END marker before block 'b'"),
    "twice": ("<!-- BEGIN GENERATED: a -->\n<!-- END GENERATED: a -->\n<!-- BEGIN GENERATED: a -->\n"
              "<!-- END GENERATED: a -->\n", "block 'a' appears twice"),
    "old unnamed END": ("<!-- BEGIN GENERATED: a -->\n<!-- END GENERATED -->\n", "line 2: malformed marker"),
    "space in the name": ("<!-- BEGIN GENERATED: bench seeds -->\n", "line 1: malformed marker"),
    "other spelling": ("<!-- BEGIN EXAMPLE a -->\n<!--  begin generated: a -->\n", "line 2: malformed"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_markers_are_refused_naming_page_and_line_and_nothing_is_written(tmp_path, case):
    text, message = BAD[case]
    p = tmp_path / "bad.md"
    p.write_text(text)
    for call in (lambda: db.read_block(p, "a"), lambda: db.replace_block(p, "a", "new\n"),
                 lambda: db.block_names(p)):
        with pytest.raises(db.DocBlockError) as err:
            call()
        assert str(p) in str(err.value) and message in str(err.value)
        assert "\n" not in str(err.value)
    assert p.read_text() == text


def test_missing_block_is_refused_before_any_block_is_written(page):
    with pytest.raises(db.DocBlockError, match=r"page.md: no block 'third'.*blocks there: first, bench"):
        db.replace_blocks(page, {"first": "changed\n", "third": "x\n"})
    assert page.read_text() == PAGE
    with pytest.raises(db.DocBlockError, match="no block 'third'"):
        db.read_block(page, "third")
    with pytest.raises(db.DocBlockError, match="cannot read the page"):
        db.read_block(page.with_name("absent.md"), "first")
    with pytest.raises(db.DocBlockError, match="block name 'two words'"):
        db.replace_block(page, "two words", "x\n")


def test_a_failed_write_leaves_the_page_whole(page, monkeypatch):
    def broken(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        db.replace_block(page, "first", "new\n")
    assert page.read_text() == PAGE
    assert [f.name for f in page.parent.iterdir()] == ["page.md"]


def test_every_page_of_the_repository_parses_with_the_one_marker_style():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    names = {p.relative_to(ROOT).as_posix(): db.block_names(p) for p in pages}
    # the blocks the benchmark scripts write are where the scripts write them (pages may gain others)
    assert {"run_experiments.study", "run_experiments.planning"} <= set(names["docs/results.md"])
    assert names["README.md"] == ["bench_realtime"]
    assert {"bench_realtime", "bench_sweep"} <= set(names["docs/performance.md"])
    assert names["docs/ceiling.md"] == ["bench_ceiling.seeds", "bench_ceiling.sweep"]
    assert {"bench_baselines.peers", "bench_baselines.wrappers", "coco"} <= set(names["docs/baselines.md"])
    assert names["docs/cluster.md"] == ["bench_sweep.model"]
    assert len(names["docs/reproducibility.md"]) == 5
    assert names["docs/convex.md"] == [f"bench_convex.{k}" for k in ("machine", "t0", "gaps", "missions",
                                                                      "random")]
    for page in pages:  # no marker of an older style left over
        for old in ("<!-- BEGIN EXAMPLE", "<!-- END EXAMPLE", "<!-- BEGIN COLUMNS", "<!-- END COLUMNS"):
            assert old not in page.read_text(), (page, old)


def test_imports_without_numpy():
    """The module itself uses the standard library only (the package's __init__ is not its concern)."""
    code = ("import importlib.util, sys; spec = importlib.util.spec_from_file_location('d', sys.argv[1]); "
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); "
            "print('numpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "metaopt" / "docblocks.py")],
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
