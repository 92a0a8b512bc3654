"""``python -m metaopt``: the Hydra entry point, with user errors reported in one line.

The config is composed once and every object built before anything is written
(:mod:`metaopt.app.launch`), so that a bad name or value exits with status 2 and one line on stderr, with
nothing written; a single run then runs the job it built. A sweep (``-m``) gets the same for every job's
config (:func:`metaopt.app.expand.job_overrides`) before any job is launched, and a folder that cannot be
written is named before anything runs.

This module is imported in every process that runs a job (Hydra's launchers pickle the task function
by reference to it), which installs the guard of the jobs' setup (:func:`metaopt.app.guard.install`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from metaopt.app import figure_worker, guard, launch, plugins, progress
from metaopt.app.errors import cannot_write, one_line
from metaopt.app.errors import fail as _fail
from metaopt.app.job import Job, JobFailed, already_done, config_hash, write_error
from metaopt.app.launch import writable  # noqa: F401  (part of this module's interface)
from metaopt.app.schema import register_configs
from metaopt.core import ConfigError
from metaopt.problems.numerics import numba_switch

CONFIG_MODULE = "metaopt.conf"
guard.install()


def _task(cfg: DictConfig, job: Job | None = None) -> Any:
    """The task function of every job: ``cfg`` is the job's composed config (without ``hydra``);
    ``job`` the job already built from it (a single run), else it is built here."""
    from metaopt.app.job import build_job, run_job
    from metaopt.registry import task_for
    from metaopt.task import log

    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    overrides = list(hc.overrides.task)
    num = hc.job.num if multirun else None

    def record(status: str, detail: str) -> None:
        if multirun:
            progress.record_job(hc.sweep.dir, num, status, overrides, detail)

    if multirun:
        progress.quiet_console()
    try:
        plugins.load_plugins()  # a worker process of a sweep has not imported them yet
        digest = config_hash(cfg)
        done = already_done(out_dir, digest) if cfg.resume else None
        if done is not None:
            log.info("already done, skipped: %s", out_dir)
            summary = {**done, "skipped": True}
            record("skipped", "already done")
        else:
            job = job if job is not None else build_job(cfg, multirun=multirun)
            job.meta["config_hash"] = digest
            (out_dir / "error.txt").unlink(missing_ok=True)
            summary = run_job(job, out_dir)
            record("finished", task_for(summary).describe(summary))
        return _returned(cfg, summary)
    except ConfigError as e:
        if not multirun:
            _fail(str(e))
        raise _job_failed(out_dir, num, e, record) from None
    except OSError as e:
        if not multirun:
            _fail(cannot_write(e))
        raise _job_failed(out_dir, num, e, record) from None
    except Exception as e:
        if not multirun:
            raise
        raise _job_failed(out_dir, num, e, record) from None


# Command lines with Hydra's own flags (--help, --cfg, --info, ...) go through Hydra's entry point.
_hydra_main = hydra.main(version_base="1.3", config_path=launch.CONFIG_PATH,
                         config_name=launch.CONFIG_NAME)(_task)


def _returned(cfg: DictConfig, summary: dict[str, Any]) -> Any:
    """The job's return value: its result dict, or with ``tune.metric`` that metric as a float."""
    metric = cfg.tune.metric
    if metric is None:
        return summary
    from metaopt.app import tune
    from metaopt.registry import task_for
    from metaopt.task import num

    task = task_for(summary)
    bound = num(task.first_solve(summary).get("lower_bound"))
    return tune.metric_value(summary, metric, task, cfg.tune.lower_bound, bound if bound == bound else None)


def _job_failed(out_dir: Path, num: Any, e: BaseException, record: Any) -> JobFailed:
    """Record a failed job (error.txt, else the sweep's log only) and return the one-line error that
    Hydra then reports for it (the traceback is in error.txt)."""
    from metaopt.task import log

    try:
        write_error(out_dir, e)
        where = f"see {out_dir / 'error.txt'}"
    except OSError as write_err:
        where = f"error.txt cannot be written ({one_line(write_err, typed=True)})"
    record("failed", f"{one_line(e, typed=True)}; {where}")
    log.error("job failed: %s (%s)", one_line(e, typed=True), where)
    return JobFailed(f"job #{num} failed: {one_line(e, typed=True)} ({where})")


def _overrides(argv: list[str]) -> list[str] | None:
    """The plain overrides of ``argv``, or None when it holds Hydra flags (--help, -m, --cfg...)."""
    return None if any(a.startswith("-") for a in argv) else list(argv)


def _plots_off(argv: list[str]) -> bool:
    return any(a.replace(" ", "").lower() in ("output.plots=false", "++output.plots=false") for a in argv)


def _is_multirun(argv: list[str]) -> bool:
    return any(a in ("-m", "--multirun") for a in argv)


def _task_args(argv: list[str]) -> list[str] | None:
    """The overrides of a sweep (``-m`` removed), or None when other flags are present (--help,
    --cfg, ...: Hydra handles those)."""
    rest = [a for a in argv if a not in ("-m", "--multirun")]
    return None if any(a.startswith("-") for a in rest) else rest


def _check_names(argv: list[str]) -> None:
    """Name a wrong ``+optimizer=NAME`` or ``problem=NAME`` in one line, with the closest registered name
    and the way to register one's own, in single runs and sweeps alike."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from metaopt.app.errors import unknown_name
    from metaopt.registry import available, available_problems

    parser = OverridesParser.create()
    for arg in argv:
        if arg.startswith("-"):
            continue
        try:
            (o,) = parser.parse_overrides([arg])
        except Exception:  # a flag's value (--cfg hydra) or a syntax error: Hydra will say
            continue
        if o.key_or_group not in ("optimizer", "problem") or o.is_delete():
            continue
        if o.key_or_group == "problem" and o.is_add():
            continue  # +problem=...: Hydra says the group is already there
        if o.is_sweep_override():
            if not o.is_discrete_sweep():
                continue  # a glob: Hydra expands it from the registered names themselves
            values = list(o.sweep_string_iterator())
        else:
            values = [o.get_value_element_as_str()]
        names = available() if o.key_or_group == "optimizer" else available_problems()
        for v in values:
            if v not in names:
                _fail(unknown_name(o.key_or_group, v, names))


def _sweeps_group(argv: list[str], group: str) -> bool:
    """Whether the command line sweeps over the config group ``group`` (``problem=a,b``, a glob...)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    for arg in argv:
        if arg.lstrip("+~").startswith(f"{group}="):
            try:
                (o,) = parser.parse_overrides([arg])
            except Exception:  # Hydra will name the syntax error
                continue
            if o.is_sweep_override():
                return True
    return False


def _sweep_overrides(argv: list[str]) -> list[str]:
    """In a sweep, ``optimizer.X=V`` becomes ``++optimizer.X=V``, and so does ``problem.X=V`` when the
    command line sweeps over problems.

    Hydra composes a sweep's master config before any job adds the swept ``+optimizer`` group (and with
    the default problem when the problems are swept), so a plain override of one of their keys fails
    there. ``++`` defers the check to each job, where the structured schema still types the value and
    the job still rejects a key its optimizer or problem does not have (in one line, before the sweep is
    launched: :func:`metaopt.app.launch.sweep`).
    """
    if not _is_multirun(argv):
        return argv
    prefixes = ("optimizer.", "problem.") if _sweeps_group(argv, "problem") else ("optimizer.",)
    return ["++" + a if a.startswith(prefixes) else a for a in argv]


def main() -> None:
    try:
        numba_switch()  # the UAV physics refuses a bad value at import, with a traceback
    except ValueError as e:
        _fail(one_line(e))
    try:
        plugins.absolute_plugin_paths()
        plugins.load_plugins()
    except plugins.PluginError as e:
        _fail(str(e))
    except ConfigError as e:  # a registration the registry refuses (a taken name)
        _fail(f"{plugins.PLUGINS_ENV}: {one_line(e)}")
    argv = sys.argv[1:]
    if not _is_multirun(argv) and _overrides(argv) is not None and not _plots_off(argv):
        try:
            figure_worker.start()  # imports matplotlib on the other core while the run composes and solves
        except ValueError as e:
            _fail(one_line(e))
    register_configs()
    sys.argv[1:] = _sweep_overrides(sys.argv[1:])
    argv = sys.argv[1:]
    _check_names(argv)
    if _is_multirun(argv):
        args = _task_args(argv)
        if args is not None:
            launch.sweep(args, _task)
            return
    else:
        plain = _overrides(argv)
        if plain is not None:
            try:
                launch.run(plain, _task)
            finally:
                figure_worker.stop()
            return
    _hydra_main()
