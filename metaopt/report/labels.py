"""Labels as the report shows them, and as file names.

Config values are shown as they are typed in an override (:func:`fmt_value`) and sorted numbers first
(:func:`natural_key`). A label also names files (a figure per arm or group, an IOH folder per arm):
:class:`FileNames` makes each a safe name, short enough for any file system, and distinct for distinct
labels, and keeps the mapping for report.md.
"""

from __future__ import annotations

import hashlib
import math
import re
from typing import Any

#: the longest name part made from a label (file systems allow 255 bytes per name; figure names add a
#: prefix and a suffix)
MAX_NAME = 80


def fmt_value(x: Any) -> str:
    """A config value as it is typed in an override (``true``, ``null``, ``300``, ``0.5``)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if x is None:
        return "null"
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    if isinstance(x, list | tuple):
        return "[" + ",".join(fmt_value(v) for v in x) + "]"
    return str(x)


def natural_key(text: str) -> tuple[int, float, str]:
    """Numbers before text, numbers by value (``0 < 300 < 1000``), text alphabetically."""
    try:
        v = float(text)
        if not math.isnan(v):
            return (0, v, "")
    except ValueError:
        pass
    return (1, 0.0, text)


def display_key(key: str) -> str:
    """The key as arm labels show it: an optimizer's parameter without ``optimizer.``."""
    return key[len("optimizer."):] if key.startswith("optimizer.") else key


class FileNames:
    """Safe, distinct file-name parts for labels, in the order they are asked for.

    A label becomes its runs of letters and digits joined by ``sep``; one longer than :data:`MAX_NAME`
    keeps a readable prefix and ends in 10 hex digits of the label's SHA-256, as does a label whose safe
    form another label already has. The same label always gets the same name."""

    def __init__(self, sep: str = "_", keep: str = "") -> None:
        self.sep = sep
        self._pattern = re.compile(rf"[^A-Za-z0-9{re.escape(keep)}]+")
        self.names: dict[str, str] = {}

    def __call__(self, label: str) -> str:
        if label in self.names:
            return self.names[label]
        name = self._pattern.sub(self.sep, label).strip(self.sep) or "x"
        taken = set(self.names.values())
        if len(name) > MAX_NAME or name in taken:
            h = hashlib.sha256(label.encode()).hexdigest()[:10]
            name = f"{name[:MAX_NAME - 11].rstrip(self.sep)}{self.sep}{h}"
        self.names[label] = name
        return name

    def shortened(self) -> dict[str, str]:
        """``{label: name}`` of the labels whose name is not simply their safe form (hashed)."""
        return {lab: n for lab, n in self.names.items()
                if n != (self._pattern.sub(self.sep, lab).strip(self.sep) or "x")}


#: the longest label a figure shows in full (legends, tick labels, titles)
MAX_SHOWN = 60


def shown(label: str) -> str:
    """A label as a figure shows it: in full up to :data:`MAX_SHOWN` characters, else a prefix, ``~``
    and 6 hex digits of its SHA-256 (report.md lists the long labels with their short form)."""
    if len(label) <= MAX_SHOWN:
        return label
    return f"{label[:MAX_SHOWN - 8]}~{hashlib.sha256(label.encode()).hexdigest()[:6]}"
