"""One-line messages for user errors: the command line prints them and exits with status 2."""

from __future__ import annotations

import dataclasses
import difflib
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from metaopt.registry import available, optimizer_class, problem_parameters

PLUGINS_HINT = "a plug-in's {what} is registered through METAOPT_PLUGINS=path/to/file.py (docs/extending.md)"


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


def closest(word: str, choices: Sequence[str]) -> str:
    """`` (did you mean 'X'?)`` for the choice closest to ``word`` (difflib), or ``""`` if none is."""
    match = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def unknown_key(prefix: str, key: str, owner: str, allowed: Sequence[str]) -> str:
    """``prefix.key: not a parameter of OWNER (did you mean ...?); allowed: ...``."""
    return f"{prefix}.{key}: not a parameter of {owner}{closest(key, allowed)}; allowed: {', '.join(allowed)}"


def unknown_name(group: str, name: str, names: Sequence[str]) -> str:
    """A name that is not registered in ``group`` (optimizer, problem): the closest, what is, and how a
    plug-in registers one."""
    return (f"{group}={name!r} is not registered{closest(name, names)}; available: {', '.join(names)}; "
            + PLUGINS_HINT.format(what=group))


def cannot_write(e: OSError) -> str:
    """What an OSError while writing a run says, with the way out."""
    name = e.filename2 or e.filename  # a rename names its destination second
    where = f" {name}" if name else ""
    return f"cannot write{where}: {e.strerror or e} (choose another folder with hydra.run.dir=...)"


def hydra_message(ex: BaseException, argv: Sequence[str] = (), multirun: bool = False) -> str:
    """Hydra and OmegaConf errors span several lines; keep what names the value and the rule.
    ``multirun``: the error is the master config's of a sweep."""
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
        missing = re.search(r"Could not find '(optimizer|problem)/([^']+)'", head)
        near = closest(missing.group(2), options) if missing else ""
        head = f"{head}{near}; available: {', '.join(options)}"
        if missing:
            head += "; " + PLUGINS_HINT.format(what=missing.group(1))
    key = _unknown_key(text, cause)
    if key is not None:
        head = key
        chosen = any(a.lstrip("+").startswith("problem=") for a in argv)
        if key.startswith("problem.") and multirun and not chosen:
            # the master config of a sweep over problems (an experiment's) has the default problem
            name = key.split(":")[0]
            head += (f" (a sweep over problems sets a key in each job's problem with ++{name}=VALUE; "
                     "the command line does it for problem=a,b)")
    if "'hydra/launcher/ray_cluster'" in text or "hydra/launcher/ray'" in text:
        head += ' (the Ray launcher is an optional extra: pip install -e ".[cluster]")'
    if "hydra/sweeper/optuna" in text or "hydra/sweeper: optuna" in text:
        head += (" (hydra/sweeper=optuna is hydra-optuna-sweeper, which needs optuna < 3; metaopt's own "
                 'is hydra/sweeper=tune on current Optuna: pip install -e ".[tune]", docs/extending.md)')
    if "Could not override 'optimizer'" in text:
        typed = next((a for a in argv if a.startswith("optimizer=")), "optimizer=NAME")
        head = (f"{typed}: the optimizer is added to the config, not replaced: write +{typed} "
                f"(with a plus)")
    return head


def _unknown_key(text: str, cause: BaseException | None) -> str | None:
    """Hydra's "Could not override 'optimizer.KEY'" (or ``problem.KEY``) as :func:`unknown_key`'s line,
    the optimizer or problem read from the schema OmegaConf names (``DEConfig``, ``problem_sphere``)."""
    where = re.search(r"Could not override '(optimizer|problem)\.([^']+)'", text)
    missing = re.search(r"Key '([^']+)' not in '([^']+)'", str(cause or ""))
    if where is None or missing is None:
        return None
    group, key, schema = where.group(1), where.group(2), missing.group(2)
    try:
        if group == "problem":
            name = schema.removeprefix("problem_")
            allowed = list(problem_parameters(name))
        else:
            name = next(n for n in available() if f"{optimizer_class(n).__name__}Config" == schema)
            allowed = [f.name for f in dataclasses.fields(optimizer_class(name))
                       if f.init and f.name != "constraint_rule"]
    except Exception:  # a schema of no registered name: Hydra's own words
        return None
    return unknown_key(group, key, f"{group} {name!r}", allowed)
