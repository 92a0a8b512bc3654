"""One-line messages for user errors: the command line prints them and exits with status 2."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import NoReturn

from metaopt.registry import problem_parameters


def fail(message: str, prog: str = "metaopt") -> NoReturn:
    """Print ``prog: error: message`` on stderr and exit with status 2 (a user error)."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    sys.exit(2)


def one_line(exc: BaseException, typed: bool = False) -> str:
    """An exception on one line: its first line (its type's name if it has none), ``Type: `` before it
    with ``typed``, and the first line of the exception it was raised from or during, when that says more
    (logging's "Unable to configure handler" hides the OSError that made it)."""
    text = (str(exc).strip().splitlines() or [""])[0]
    if typed:
        line = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
        cause = exc.__cause__ or exc.__context__
        if cause is not None and not isinstance(exc, OSError):
            line += f" ({type(cause).__name__}: {(str(cause).strip().splitlines() or [''])[0]})"
        return line
    return text or type(exc).__name__


def cannot_write(e: OSError) -> str:
    """What an OSError while writing a run says, with the way out."""
    name = e.filename2 or e.filename  # a rename names its destination second
    where = f" {name}" if name else ""
    return f"cannot write{where}: {e.strerror or e} (choose another folder with hydra.run.dir=...)"


def hydra_message(ex: BaseException, argv: Sequence[str] = ()) -> str:
    """Hydra and OmegaConf errors span several lines; keep what names the value and the rule."""
    text = str(ex).strip()
    cause = ex.__cause__
    head = text.splitlines()[0] if text else type(ex).__name__
    if head.startswith("Error merging override "):
        head = head[len("Error merging override "):]
    more = [ln.strip() for ln in text.splitlines()[1:] if ln.strip()]
    if head.endswith(":") and more:  # "... raised while composing config:" then what was raised
        head = f"{head} {more[0]}"
    if cause is not None and str(cause).strip():
        head = f"{head}: {str(cause).strip().splitlines()[0]}"
    if "Could not find" in text and "Available options" in text:
        options = [ln.strip() for ln in text.splitlines()[2:] if ln.strip() and ":" not in ln]
        head = f"{head}; available: {', '.join(options)}"
    if "Could not override 'problem." in head and " not in " in head:
        chosen = next((a.split("=", 1)[1] for a in argv if a.startswith("problem=")), "paper")
        try:
            head = f"{head}; allowed: {', '.join(problem_parameters(chosen))}"
        except Exception:  # an unknown problem: its own message comes first
            pass
    if "hydra/sweeper/optuna" in text or "hydra/sweeper: optuna" in text:
        head += ' (the Optuna sweeper is an optional extra: pip install -e ".[tune]")'
    if "Could not override 'optimizer'" in text:
        typed = next((a for a in argv if a.startswith("optimizer=")), "optimizer=NAME")
        head = (f"{typed}: the optimizer is added to the config, not replaced: write +{typed} "
                f"(with a plus)")
    return head
