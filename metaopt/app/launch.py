"""A run or a sweep launched with its configuration composed once.

Hydra's own ``@hydra.main`` composes a single run's config twice (once to read ``hydra.mode``, once to
run) and a sweep's master config twice, and the command line composed them a third time to check them
before Hydra started. Here the config is composed once, checked, built into a job (a single run reuses
that job) and handed to what ``Hydra.run`` and ``Hydra.multirun`` do after their own composition:
``hydra.core.utils.run_job`` for a run (the run folder, its ``.hydra`` files and logging, exactly as
Hydra makes them), the configured sweeper and launcher for a sweep. Command lines with Hydra flags other
than ``-m`` (``--help``, ``--cfg``, ``--info``, ...) go through ``@hydra.main`` unchanged
(:func:`metaopt.app.cli.main`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict, read_write

from metaopt.app import expand, tuner
from metaopt.app.errors import fail, hydra_message, one_line
from metaopt.core import ConfigError

CONFIG_NAME = "config"
CONFIG_PATH = "pkg://metaopt.conf"  # the package metaopt.app.cli.CONFIG_MODULE


def _hydra(task_function: Callable[..., Any]) -> Any:
    """Hydra's application object as ``@hydra.main`` makes it for ``task_function`` (the same task name
    and config search path), registered as the global Hydra instance."""
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import (
        create_automatic_config_search_path,
        detect_calling_file_or_module_from_task_function,
        detect_task_name,
    )

    calling_file, calling_module = detect_calling_file_or_module_from_task_function(task_function)
    search_path = create_automatic_config_search_path(calling_file, calling_module, CONFIG_PATH)
    return Hydra.create_main_hydra2(task_name=detect_task_name(calling_file, calling_module),
                                    config_search_path=search_path)


def _compose(hydra_app: Any, overrides: list[str], mode: RunMode) -> DictConfig:
    try:
        return hydra_app.compose_config(config_name=CONFIG_NAME, overrides=list(overrides), run_mode=mode,
                                        with_log_configuration=True)
    except Exception as e:
        fail(hydra_message(e, overrides, multirun=mode == RunMode.MULTIRUN))


def _set_mode(cfg: DictConfig, mode: RunMode) -> None:
    """What Hydra's command line does when the config does not set ``hydra.mode`` (or a sweep's config
    says RUN): the mode set as if ``hydra.mode=MODE`` had been typed last, so that ``.hydra/hydra.yaml``
    records the same override."""
    with read_write(cfg.hydra), open_dict(cfg.hydra):
        cfg.hydra.mode = mode
        cfg.hydra.overrides.hydra.append(f"hydra.mode={mode.name}")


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


def check_folder(cfg: DictConfig, key: str) -> None:
    """A one-line error, before anything runs, when ``hydra.<key>`` cannot be written."""
    try:
        folder = Path(str(OmegaConf.select(cfg, f"hydra.{key}")))
    except Exception:  # an interpolation only Hydra's run can resolve: Hydra will report it
        return
    reason = writable(folder)
    if reason is not None:
        fail(f"hydra.{key}={folder}: cannot be written ({reason})")


def run(overrides: list[str], task_function: Callable[..., Any]) -> None:
    """One run of ``overrides``: composed once, built (a bad value is one line, nothing written), then
    run by Hydra's ``run_job`` with the job already built (``task_function(cfg, job)``)."""
    from hydra._internal.callbacks import Callbacks
    from hydra._internal.utils import run_and_report
    from hydra.core import utils as hydra_utils
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import HydraContext

    from metaopt.app.job import build_job

    hydra_app = _hydra(task_function)
    try:
        cfg = _compose(hydra_app, overrides, RunMode.RUN)
        if cfg.hydra.mode == RunMode.MULTIRUN:  # the config asks for a sweep, as Hydra would run it
            GlobalHydra.instance().clear()
            sweep(overrides, task_function)
            return
        if cfg.hydra.mode is None:
            _set_mode(cfg, RunMode.RUN)
        if int(cfg.tune.seeds) != 1:
            fail(f"tune.seeds={cfg.tune.seeds}: seeds per trial of a tuning sweep (-m hydra/sweeper=tune)")
        try:
            job = build_job(cfg)
        except ConfigError as e:
            fail(str(e))
        check_folder(cfg, "run.dir")

        def launch() -> None:
            callbacks = Callbacks(cfg)
            callbacks.on_run_start(config=cfg, config_name=CONFIG_NAME)
            ret = hydra_utils.run_job(  # looked up now: the guard wraps it (metaopt.app.guard)
                hydra_context=HydraContext(config_loader=hydra_app.config_loader, callbacks=callbacks),
                task_function=lambda task_cfg: task_function(task_cfg, job),
                config=cfg, job_dir_key="hydra.run.dir", job_subdir_key=None, configure_logging=True)
            callbacks.on_run_end(config=cfg, config_name=CONFIG_NAME, job_return=ret)
            _ = ret.return_value  # raises the job's exception, as Hydra.run does

        run_and_report(launch)
    finally:
        GlobalHydra.instance().clear()


def sweep(args: list[str], task_function: Callable[..., Any]) -> None:
    """A sweep of ``args``: the master config composed once; every job's config composed and built
    before any is launched (one per distinct config but the seeds, whose literal values are checked as
    numbers: :func:`metaopt.app.expand.representatives`); then the configured sweeper, as
    ``Hydra.multirun`` runs it."""
    from hydra._internal.callbacks import Callbacks
    from hydra._internal.utils import run_and_report
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.plugins import Plugins
    from hydra.types import HydraContext

    from metaopt.app.job import build_job

    hydra_app = _hydra(task_function)
    try:
        master = _compose(hydra_app, args, RunMode.MULTIRUN)
        if master.hydra.mode != RunMode.MULTIRUN:
            _set_mode(master, RunMode.MULTIRUN)
        try:
            jobs = expand.job_overrides(master)
        except Exception as e:
            fail(hydra_message(e, args))
        try:
            if tuner.is_tuning(master):
                tuner.check(master, args)
            elif int(master.tune.seeds) != 1:
                raise ConfigError(f"tune.seeds={master.tune.seeds}: seeds per trial of a tuning sweep "
                                  "(hydra/sweeper=tune); a plain sweep sweeps seed=... itself")
        except ConfigError as e:
            fail(str(e))
        bad_seed = expand.check_literal_seeds(jobs)
        if bad_seed is not None:
            fail(bad_seed)
        for job in expand.representatives(jobs):
            try:
                cfg = hydra_app.config_loader.load_sweep_config(master, list(job))
            except Exception as e:
                fail(f"{hydra_message(e, job)} (in the sweep's job {' '.join(job)})")
            try:
                build_job(cfg, multirun=True)
            except ConfigError as e:
                fail(f"{one_line(e)} (in the sweep's job {' '.join(job)})")
        check_folder(master, "sweep.dir")

        callbacks = Callbacks(master)
        context = HydraContext(config_loader=hydra_app.config_loader, callbacks=callbacks)
        tuned = None
        if tuner.is_tuning(master):  # not a Hydra plug-in: made here, its study opened before anything runs
            try:
                tuned = tuner.make_sweeper(master, context, task_function)
            except ConfigError as e:
                fail(str(e))

        def launch() -> Any:
            callbacks.on_multirun_start(config=master, config_name=CONFIG_NAME)
            sweeper = tuned or Plugins.instance().instantiate_sweeper(
                config=master, hydra_context=context, task_function=task_function)
            if expand.is_basic(master.hydra):
                # Its check composes every job's config in this process before the launcher composes it
                # again; the jobs were checked above (every distinct config composed, the seeds read).
                sweeper.validate_batch_is_legal = lambda batch: None  # type: ignore[method-assign]
            task_overrides = OmegaConf.to_container(master.hydra.overrides.task, resolve=False)
            assert isinstance(task_overrides, list)
            ret = sweeper.sweep(arguments=task_overrides)
            callbacks.on_multirun_end(config=master, config_name=CONFIG_NAME)
            return ret

        run_and_report(launch)
    finally:
        GlobalHydra.instance().clear()
