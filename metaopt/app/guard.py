"""The guard of a job's setup: Hydra creates a job's folder, its log and its ``.hydra`` files before the
job's code runs; an error there would escape the launcher and end the whole sweep. The guard turns it into
that job's failure, recorded in the sweep's log. It also runs the job in the directory the sweep was
launched from (a Ray worker runs where its cluster was started; docs/cluster.md). It patches ``run_job``
in Hydra's launcher modules, the one place this package reaches into Hydra's internals.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from omegaconf import DictConfig, OmegaConf

from metaopt.app.errors import one_line
from metaopt.app.job import JobFailed, write_error
from metaopt.app.progress import record_job

#: Where Hydra's ``run_job`` is called from: Hydra's own module first (a launcher imported after the guard
#: is installed takes the guarded function from there), then every module that may have imported it
#: before: a single run, Hydra's basic launcher and each launcher plug-in. A new launcher is one line.
_LAUNCHER_MODULES = (
    "hydra.core.utils",
    "hydra._internal.hydra",  # a single run
    "hydra._internal.core_plugins.basic_launcher",
    "hydra_plugins.hydra_joblib_launcher._core",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher",
    "hydra_plugins.hydra_ray_launcher._launcher_util",  # a Ray worker unpickles it with the job
)


def _guarded(run_job: Callable[..., JobReturn]) -> Callable[..., JobReturn]:
    if getattr(run_job, "_metaopt_guard", False):
        return run_job

    def guarded_run_job(*args: Any, **kwargs: Any) -> JobReturn:
        _enter_launch_dir(kwargs.get("config", args[1] if len(args) > 1 else None))
        try:
            return run_job(*args, **kwargs)
        except Exception as e:  # the job's own errors are caught inside run_job: this is its setup
            config = kwargs.get("config", args[1] if len(args) > 1 else None)
            if config is None:
                raise
            if kwargs.get("job_subdir_key", args[3] if len(args) > 3 else None) is None:
                run_dir = OmegaConf.select(config, "hydra.run.dir", default="?")
                print(f"metaopt: error: the run folder {run_dir} cannot be set up: "
                      f"{one_line(e, typed=True)}", file=sys.stderr)
                sys.exit(2)
            return _failed_setup(config, e)

    guarded_run_job._metaopt_guard = True  # type: ignore[attr-defined]
    return guarded_run_job


def _enter_launch_dir(config: DictConfig | None) -> None:
    """Run the job in the directory its sweep was launched from (``hydra.runtime.cwd``), where the basic,
    joblib and submitit launchers run it anyway: a Ray worker runs where its cluster was started, and
    Hydra would resolve a relative ``hydra.sweep.dir`` (the default) against that."""
    cwd = OmegaConf.select(config, "hydra.runtime.cwd", default=None) if config is not None else None
    if not cwd or os.path.realpath(cwd) == os.path.realpath(os.getcwd()):
        return
    try:
        os.chdir(cwd)
    except OSError as e:
        raise RuntimeError(f"the sweep was launched from {cwd}, which this worker cannot enter "
                           f"({one_line(e)}): the cluster's nodes need the launching machine's file "
                           f"system at the same path") from e


def _failed_setup(config: DictConfig, exc: Exception) -> JobReturn:
    """A job whose folder, log or .hydra files could not be made: failed, with the reason in error.txt
    if it can be written, else in the sweep's log (written in either case)."""
    hc = config.hydra
    num = OmegaConf.select(config, "hydra.job.num", default="?")
    overrides = [str(o) for o in (OmegaConf.select(config, "hydra.overrides.task", default=None) or [])]
    sweep_dir = Path(str(hc.sweep.dir))
    out_dir = sweep_dir / str(OmegaConf.select(config, "hydra.sweep.subdir", default=num))
    reason = f"the job folder {out_dir} cannot be set up: {one_line(exc, typed=True)}"
    try:
        write_error(out_dir, RuntimeError(reason))
        where = "error.txt"
    except OSError as e:
        where = f"error.txt cannot be written either ({one_line(e, typed=True)})"
    record_job(sweep_dir, num, "failed", overrides, f"{reason}; {where}")
    ret = JobReturn()
    ret.overrides = overrides
    ret.status = JobStatus.FAILED
    ret.return_value = JobFailed(f"job #{num} failed: {reason}")
    ret.working_dir = os.getcwd()
    return ret


def install() -> None:
    """Wrap ``run_job`` in Hydra's module and in every launcher module already imported (idempotent; see
    the module docstring). Called when :mod:`metaopt.app.cli` is imported, which happens in every process
    that runs a job of ours (a worker unpickles the task function from there, after the launcher module
    that calls it). Nothing is imported here: a launcher module imported later (Hydra's plug-in scan runs
    them again, a sweep imports its launcher when it starts) takes ``run_job`` from ``hydra.core.utils``,
    wrapped by then."""
    import hydra.core.utils  # noqa: F401  (imported by hydra itself in any case)

    for name in _LAUNCHER_MODULES:
        module = sys.modules.get(name)
        if module is not None and hasattr(module, "run_job"):
            module.run_job = _guarded(module.run_job)  # type: ignore[attr-defined]
