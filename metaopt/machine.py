"""The machine a result came from: one record for result.json and one line for generated pages.

Why it matters: the numba kernels are compiled for the host's instruction set (llvmlite's host CPU name,
unless ``NUMBA_CPU_NAME`` says otherwise), so fused multiply-adds and the like can change the last bits
of a mission's arithmetic from one CPU to another; wall times depend on the CPU too. Every figure and
every run therefore names the CPU model, the core counts, the library versions and the CPU numba
targets.

Cheap to call: versions come from the installed packages' metadata (numba itself is not imported), and
the slow lookups (git, llvmlite's host CPU, /proc/cpuinfo) are made once per process.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

__all__ = ["git_commit", "machine", "machine_line"]

_ROOT = Path(__file__).resolve().parent.parent  # the checkout when metaopt runs from one


@functools.lru_cache(maxsize=4)
def _cpu_model(cpuinfo: str = "/proc/cpuinfo") -> str:
    """The CPU's marketing name: the "model name" of ``cpuinfo`` on Linux, else platform.processor()."""
    try:
        with open(cpuinfo, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


@functools.lru_cache(maxsize=1)
def _host_cpu_name() -> str:
    """llvmlite's name of the host CPU (what numba compiles for by default), ``unknown`` without it."""
    try:
        import llvmlite.binding as ll

        return str(ll.get_host_cpu_name())
    except Exception:  # a missing or broken llvmlite loses this field only
        return "unknown"


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def _metaopt_version() -> str:
    import metaopt

    return str(metaopt.__version__)


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The short commit of the checkout metaopt runs from, with ``+dirty`` when tracked files have
    uncommitted changes; ``""`` for an installed copy (not inside its own checkout) or without git.
    Looked up once per process."""
    return _commit_of(_ROOT)


def _commit_of(root: Path) -> str:
    """:func:`git_commit` for the checkout whose top folder is ``root`` (``""`` when ``root`` is not the
    top of a git work tree)."""
    def git(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=5)

    try:
        top = git("rev-parse", "--show-toplevel")
        # an installed copy can sit inside some other repository (a virtualenv in a checkout)
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != root.resolve():
            return ""
        head = git("rev-parse", "--short", "HEAD")
        if head.returncode != 0:
            return ""
        dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def _usable_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def machine() -> dict[str, str]:
    """What produced a result, every value a string:

    ``cpu_model``, ``cpu_count`` (logical CPUs of the machine), ``cpu_affinity`` (those this process may
    use), ``architecture`` (``x86_64``, ``arm64``...), ``platform``, ``python``, ``numpy``, ``numba``,
    ``llvmlite``, ``numba_cpu_name`` (the CPU numba's kernels are compiled for: ``NUMBA_CPU_NAME`` when
    set, else llvmlite's host CPU), ``numba_cpu_name_env`` and ``numba_cpu_features_env`` (those
    environment variables, ``unset`` when absent), ``metaopt`` (its version) and ``git_commit`` (see
    :func:`git_commit`). The keys of metaopt's older records (python, platform, numpy, numba, metaopt,
    git_commit) keep their meaning.
    """
    env_name = os.environ.get("NUMBA_CPU_NAME")
    env_features = os.environ.get("NUMBA_CPU_FEATURES")
    return {
        "cpu_model": _cpu_model(),
        "cpu_count": str(os.cpu_count() or 0),
        "cpu_affinity": str(_usable_cores()),
        "architecture": platform.machine() or "unknown",
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "numba": _version("numba"),
        "llvmlite": _version("llvmlite"),
        "numba_cpu_name": env_name or _host_cpu_name(),
        "numba_cpu_name_env": "unset" if env_name is None else env_name,
        "numba_cpu_features_env": "unset" if env_features is None else env_features,
        "metaopt": _metaopt_version(),
        "git_commit": git_commit(),
    }


def machine_line(libraries: Iterable[str] = ()) -> str:
    """One sentence for a generated page, without a final period, e.g. ``Machine: AMD EPYC 7B13, 2
    cores, x86_64, Linux-6.1-x86_64-with-glibc2.36, Python 3.11.7, numpy 2.4.6, numba 0.61.2
    (llvmlite 0.44.0, kernels for znver3), metaopt 0.1.0 at commit abc1234``; ``libraries`` adds the
    installed versions of those packages (``cvxpy 1.6.0``). The usable cores are named only where the
    process may use fewer than the machine has."""
    m = machine()
    cores = f"{m['cpu_count']} cores" + ("" if m["cpu_affinity"] == m["cpu_count"] else
                                         f" ({m['cpu_affinity']} usable)")
    target = m["numba_cpu_name"] + (" from NUMBA_CPU_NAME" if m["numba_cpu_name_env"] != "unset" else "")
    extra = "".join(f", {name} {_version(name)}" for name in libraries)
    commit = f" at commit {m['git_commit']}" if m["git_commit"] else ""
    return (f"Machine: {m['cpu_model']}, {cores}, {m['architecture']}, {m['platform']}, Python "
            f"{m['python']}, numpy {m['numpy']}, numba {m['numba']} (llvmlite {m['llvmlite']}, kernels for "
            f"{target}){extra}, metaopt {m['metaopt']}{commit}")


if __name__ == "__main__":  # python -m metaopt.machine: the record, for a bug report
    for key, value in machine().items():
        sys.stdout.write(f"{key}: {value}\n")
