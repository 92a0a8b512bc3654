"""What the benchmark scripts share when they write their generated blocks of the docs pages: the command
line that made a block, the provenance line (machine, date, command), and one write of several blocks
into several pages that checks every page before it writes any."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from datetime import date
from pathlib import Path

from metaopt import docblocks
from metaopt.machine import machine_line

ROOT = Path(__file__).resolve().parent.parent


def command(argv: list[str] | None = None, drop: Iterable[str] = ()) -> str:
    """``python benchmarks/SCRIPT.py ARGS`` as this process was started, without the arguments in
    ``drop`` (options that only say where the output goes)."""
    argv = sys.argv if argv is None else argv
    skip = set(drop)
    script = Path(argv[0]).name
    return " ".join(["python", f"benchmarks/{script}", *(a for a in argv[1:] if a not in skip)])


def provenance(cmd: str, libraries: Iterable[str] = ()) -> str:
    """``Machine: ...; run on DATE, `CMD`.``: the sentence that opens a generated block."""
    return f"{machine_line(libraries)}; run on {date.today().isoformat()}, `{cmd}`."


def write_blocks(pages: Mapping[Path, Mapping[str, str]]) -> None:
    """Replace the named blocks (name -> text) of each page; every page is checked first, so that a
    missing or broken marker anywhere writes nothing and exits with status 2 and one line."""
    try:
        for page, blocks in pages.items():
            docblocks.render_blocks(page.read_text(), blocks, _shown(page))
        for page, blocks in pages.items():
            docblocks.replace_blocks(page, blocks)
    except (docblocks.DocBlockError, OSError) as exc:
        print(f"{Path(sys.argv[0]).name}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    for page in pages:
        print(f"wrote {_shown(page)}", file=sys.stderr)


def _shown(page: Path) -> str:
    try:
        return str(page.resolve().relative_to(ROOT))
    except ValueError:
        return str(page)
