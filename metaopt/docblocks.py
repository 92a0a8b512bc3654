"""Generated blocks of documentation pages: read one, replace it in place, check that it is up to date.

A block is every line between two marker lines, each alone on its line::

    <!-- BEGIN GENERATED: NAME -->
    ...the block's text...
    <!-- END GENERATED: NAME -->

``NAME`` is one word of letters, digits and ``_ . : / -`` (for example ``bench_convex.t0`` or
``example:docs/examples/my_problem.py``), unique in its page. The text between the markers belongs to
whatever writes the block (a benchmark script, the study) or keeps it in step (a test); nothing else in
the page is touched. A page whose markers are missing, repeated, nested, misspelt or out of order is an
error naming the page and the block, raised before anything is written; a write goes to a temporary file
beside the page and replaces it in one step, so a page is never left half-written.

Standard library only, so that importing it costs nothing.
"""

from __future__ import annotations

import difflib
import os
import re
import tempfile
from collections.abc import Mapping
from pathlib import Path

__all__ = ["DocBlockError", "begin_marker", "block_names", "check_block", "end_marker", "read_block",
           "render_blocks", "replace_block", "replace_blocks"]

_NAME = r"[A-Za-z0-9_.:/-]+"
_MARKER = re.compile(rf"^<!-- (BEGIN|END) GENERATED: ({_NAME}) -->$")
# a line that means to be a marker: checked against the exact form so that a typo is an error, not text
_LOOKS_LIKE_MARKER = re.compile(r"^\s*<!--\s*(BEGIN|END)\s+GENERATED\b", re.IGNORECASE)


class DocBlockError(ValueError):
    """A page's markers are missing, repeated, nested, malformed or out of order (one line, naming the
    page and the block)."""


def begin_marker(name: str) -> str:
    """The line that opens block ``name`` (without its newline)."""
    _check_name(name)
    return f"<!-- BEGIN GENERATED: {name} -->"


def end_marker(name: str) -> str:
    """The line that closes block ``name`` (without its newline)."""
    _check_name(name)
    return f"<!-- END GENERATED: {name} -->"


def _check_name(name: str) -> None:
    if not re.fullmatch(_NAME, name):
        raise DocBlockError(f"block name {name!r}: allowed are letters, digits and _ . : / - (no spaces)")


def _spans(text: str, page: str) -> dict[str, tuple[int, int]]:
    """Every block of ``text``: name -> (index of the first line inside, index of the END line), in
    line numbers of ``text.splitlines(keepends=True)``."""
    spans: dict[str, tuple[int, int]] = {}
    open_name, open_line = None, 0
    for i, line in enumerate(text.splitlines()):
        m = _MARKER.match(line)
        if m is None:
            if _LOOKS_LIKE_MARKER.match(line):
                raise DocBlockError(f"{page}, line {i + 1}: malformed marker {line.strip()!r}; the form is "
                                    "'<!-- BEGIN GENERATED: NAME -->' / '<!-- END GENERATED: NAME -->'")
            continue
        kind, name = m.groups()
        if kind == "BEGIN":
            if open_name is not None:
                raise DocBlockError(f"{page}: block {open_name!r} (line {open_line}) has no END marker "
                                    f"before block {name!r} begins (line {i + 1})")
            if name in spans:
                raise DocBlockError(f"{page}: block {name!r} appears twice (again at line {i + 1})")
            open_name, open_line = name, i + 1
        else:
            if open_name != name:
                where = f"inside block {open_name!r}" if open_name else "with no BEGIN marker before it"
                raise DocBlockError(f"{page}: END marker of block {name!r} (line {i + 1}) {where}")
            spans[name] = (open_line, i)
            open_name = None
    if open_name is not None:
        raise DocBlockError(f"{page}: block {open_name!r} (line {open_line}) has no END marker")
    return spans


def block_names(page: str | os.PathLike[str]) -> list[str]:
    """The names of the page's blocks, in page order (the markers checked)."""
    path = Path(page)
    return list(_spans(_read(path), str(page)))


def read_block(page: str | os.PathLike[str], name: str) -> str:
    """The text between the markers of block ``name`` of ``page``: whole lines, each ending in a newline
    (``""`` for an empty block)."""
    path = Path(page)
    text = _read(path)
    lines = text.splitlines(keepends=True)
    first, end = _span(text, str(page), name)
    return "".join(lines[first:end])


def render_blocks(text: str, blocks: Mapping[str, str], page: str = "<page>") -> str:
    """``text`` with the content of every block named in ``blocks`` replaced (pure; ``page`` names the
    text in errors). A content that does not end in a newline gets one, so the END marker keeps its line.
    """
    for name in blocks:
        _check_name(name)
    lines = text.splitlines(keepends=True)
    spans = _spans(text, page)
    missing = [n for n in blocks if n not in spans]
    if missing:
        found = ", ".join(spans) or "none"
        raise DocBlockError(f"{page}: no block {missing[0]!r} (markers '{begin_marker(missing[0])}' ... "
                            f"'{end_marker(missing[0])}'); blocks there: {found}")
    # replaced from the bottom up so that the line numbers of the blocks above stay valid
    for name in sorted(blocks, key=lambda n: spans[n][0], reverse=True):
        first, end = spans[name]
        body = blocks[name]
        if body and not body.endswith("\n"):
            body += "\n"
        lines[first:end] = [body]
    return "".join(lines)


def replace_blocks(page: str | os.PathLike[str], blocks: Mapping[str, str]) -> None:
    """Replace the content of every block named in ``blocks`` (name -> text) of ``page``, in one atomic
    write; nothing is written when a marker is wrong or a block is missing."""
    path = Path(page)
    text = _read(path)
    new = render_blocks(text, blocks, str(page))
    if new != text:
        _write_atomic(path, new)


def replace_block(page: str | os.PathLike[str], name: str, content: str) -> None:
    """Replace the content of block ``name`` of ``page`` (see :func:`replace_blocks`)."""
    replace_blocks(page, {name: content})


def check_block(page: str | os.PathLike[str], name: str, content: str) -> str:
    """``""`` when block ``name`` of ``page`` holds ``content`` (a newline added as :func:`render_blocks`
    adds it), else a unified diff from the page's block to ``content``, for an assertion message."""
    expected = content if not content or content.endswith("\n") else content + "\n"
    actual = read_block(page, name)
    if actual == expected:
        return ""
    diff = difflib.unified_diff(actual.splitlines(keepends=True), expected.splitlines(keepends=True),
                                f"{page} [{name}]", "expected", n=1)
    return f"{page}: block {name!r} is out of date:\n" + "".join(diff)


def _span(text: str, page: str, name: str) -> tuple[int, int]:
    _check_name(name)
    spans = _spans(text, page)
    if name not in spans:
        found = ", ".join(spans) or "none"
        raise DocBlockError(f"{page}: no block {name!r}; blocks there: {found}")
    return spans[name]


def _read(path: Path) -> str:
    try:
        # newline="" keeps the page's own line endings through a round trip
        with open(path, encoding="utf-8", newline="") as fh:
            return fh.read()
    except OSError as exc:
        raise DocBlockError(f"{path}: cannot read the page ({exc.strerror or exc})") from None


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, os.stat(path).st_mode & 0o777)  # mkstemp creates 0600; keep the page's mode
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
