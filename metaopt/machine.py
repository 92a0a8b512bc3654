"""What machine a run ran on, as result.json records it."""

from __future__ import annotations

import platform
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np


def machine() -> dict[str, str]:
    """Python, platform, numpy, metaopt's version and the checkout's commit."""
    from metaopt import __version__

    return {"python": sys.version.split()[0], "platform": platform.platform(), "numpy": np.__version__,
            "metaopt": __version__, "git_commit": git_commit()}


@lru_cache(maxsize=1)
def git_commit() -> str:
    """The checkout's commit (with ``+dirty`` for uncommitted changes), or ``""`` outside a checkout."""
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=5)
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return ""
