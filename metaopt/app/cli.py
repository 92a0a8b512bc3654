"""``python -m metaopt``: the Hydra entry point, with user errors reported in one line.

Before Hydra starts, the config is composed and every object built once, so that a bad name or value
exits with status 2 and one line on stderr, with nothing written. A sweep (``-m``) gets the same for
every job's config (:func:`metaopt.app.expand.job_overrides`) before any job is launched, and a folder that
cannot be written is named before anything runs.

This module is imported in every process that runs a job (Hydra's launchers pickle the task function
by reference to it), which installs the guard of the jobs' setup (:func:`metaopt.app.guard.install`).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from metaopt.app import expand, guard, plugins, progress
from metaopt.app.errors import cannot_write, hydra_message, one_line
from metaopt.app.errors import fail as _fail
from metaopt.app.job import JobFailed, already_done, config_hash, write_error
from metaopt.app.schema import register_configs
from metaopt.core import ConfigError

CONFIG_MODULE = "metaopt.conf"
guard.install()


@hydra.main(version_base="1.3", config_path="pkg://" + CONFIG_MODULE, config_name="config")
def _hydra_main(cfg: DictConfig) -> Any:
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
            job = build_job(cfg)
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


def _is_multirun(argv: list[str]) -> bool:
    return any(a in ("-m", "--multirun") for a in argv)


def _task_args(argv: list[str]) -> list[str] | None:
    """The overrides of a sweep (``-m`` removed), or None when other flags are present (--help,
    --cfg, ...: Hydra handles those)."""
    rest = [a for a in argv if a not in ("-m", "--multirun")]
    return None if any(a.startswith("-") for a in rest) else rest


def _check_optimizer_names(argv: list[str]) -> None:
    """Name a wrong ``+optimizer=NAME`` in one line, in single runs and sweeps alike."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from metaopt.registry import available

    parser = OverridesParser.create()
    for arg in argv:
        if arg.startswith("-"):
            continue
        try:
            (o,) = parser.parse_overrides([arg])
        except Exception:  # a flag's value (--cfg hydra) or a syntax error: Hydra will say
            continue
        if o.key_or_group != "optimizer":
            continue
        if o.is_sweep_override():
            values = list(o.sweep_string_iterator())
        else:
            values = [o.get_value_element_as_str()]
        for v in values:
            if v not in available():
                _fail(f"optimizer={v!r} is not registered; available: {', '.join(available())}")


def _compose(overrides: list[str], argv: list[str], run_mode: RunMode = RunMode.RUN,
             hydra_config: bool = False) -> DictConfig:
    from hydra import compose
    from hydra.core.global_hydra import GlobalHydra

    try:
        if run_mode == RunMode.MULTIRUN:
            gh = GlobalHydra.instance().hydra
            assert gh is not None
            return gh.compose_config("config", overrides, run_mode=RunMode.MULTIRUN,
                                     with_log_configuration=False)
        return compose(config_name="config", overrides=overrides, return_hydra_config=hydra_config)
    except Exception as e:
        _fail(hydra_message(e, argv))


def _check_folder(cfg: DictConfig, key: str) -> None:
    """A one-line error, before anything runs, when ``hydra.<key>`` cannot be written."""
    from omegaconf import OmegaConf

    try:
        folder = Path(str(OmegaConf.select(cfg, f"hydra.{key}")))
    except Exception:  # an interpolation only Hydra's run can resolve: Hydra will report it
        return
    reason = writable(folder)
    if reason is not None:
        _fail(f"hydra.{key}={folder}: cannot be written ({reason})")


def _prevalidate(overrides: list[str]) -> None:
    from hydra import initialize_config_module

    from metaopt.app.job import build_job

    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        cfg = _compose(overrides, overrides, hydra_config=True)
        try:
            build_job(cfg)
        except ConfigError as e:
            _fail(str(e))
        _check_folder(cfg, "run.dir")


def _prevalidate_sweep(args: list[str]) -> None:
    """Compose and build every job of the sweep (one per distinct config but the seeds, plus one per
    seed value: :func:`metaopt.app.expand.representatives`) before it is launched."""
    from hydra import initialize_config_module

    from metaopt.app.job import build_job

    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        master = _compose(args, args, RunMode.MULTIRUN)
        try:
            jobs = expand.job_overrides(master)
        except Exception as e:
            _fail(hydra_message(e, args))
        for job in expand.representatives(jobs):
            cfg = _compose(job, job)
            try:
                build_job(cfg)
            except ConfigError as e:
                _fail(f"{e} (in the sweep's job {' '.join(job)})")
        _check_folder(master, "sweep.dir")


def _multirun_optimizer_overrides(argv: list[str]) -> list[str]:
    """In a sweep, ``optimizer.X=V`` becomes ``++optimizer.X=V``.

    Hydra composes a sweep's master config before any job adds the swept ``+optimizer`` group, so a
    plain override of one of its keys fails there. ``++`` defers the check to each job, where the
    structured schema still types the value and :func:`metaopt.make` still rejects an unknown name.
    """
    if not _is_multirun(argv):
        return argv
    return ["++" + a if a.startswith("optimizer.") else a for a in argv]


def writable(path: Path) -> str | None:
    """Why files cannot be created in directory ``path`` (it need not exist yet), or None. Probes with a
    temporary file, so permissions, read-only file systems and files in the way all count (as root too);
    nothing is left behind."""
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    if not p.is_dir():
        return f"{p} is not a directory"
    try:
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as e:
        return f"{p}: {e.strerror or e}"
    return None


def main() -> None:
    try:
        plugins.absolute_plugin_paths()
        plugins.load_plugins()
    except plugins.PluginError as e:
        _fail(str(e))
    except ConfigError as e:  # a registration the registry refuses (a taken name)
        _fail(f"{plugins.PLUGINS_ENV}: {one_line(e)}")
    register_configs()
    sys.argv[1:] = _multirun_optimizer_overrides(sys.argv[1:])
    argv = sys.argv[1:]
    _check_optimizer_names(argv)
    if _is_multirun(argv):
        args = _task_args(argv)
        if args is not None:
            _prevalidate_sweep(args)
    else:
        plain = _overrides(argv)
        if plain is not None:
            _prevalidate(plain)
    _hydra_main()
