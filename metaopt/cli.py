"""``python -m metaopt``: the Hydra entry point, with user errors reported in one line.

Before Hydra starts, the config is composed and every object built once, so that a bad name or value
exits with status 2 and one line on stderr, with nothing written. A sweep (``-m``) gets the same for
every job's config (:func:`metaopt.sweep.job_overrides`) before any job is launched, and a folder that
cannot be written is named before anything runs.

This module is imported in every process that runs a job (Hydra's launchers pickle the task function
by reference to it), which installs the guard of the jobs' setup (:func:`metaopt.sweep.install_job_guard`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, NoReturn

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from metaopt import sweep
from metaopt.config import register_configs
from metaopt.core import ConfigError

CONFIG_MODULE = "metaopt.conf"
sweep.install_job_guard()


def _fail(message: str) -> NoReturn:
    print(f"metaopt: error: {message}", file=sys.stderr)
    sys.exit(2)


def _cannot_write(e: OSError) -> str:
    name = e.filename2 or e.filename  # a rename names its destination second
    where = f" {name}" if name else ""
    return f"cannot write{where}: {e.strerror or e} (choose another folder with hydra.run.dir=...)"


@hydra.main(version_base="1.3", config_path="pkg://" + CONFIG_MODULE, config_name="config")
def _hydra_main(cfg: DictConfig) -> Any:
    from metaopt import run_files
    from metaopt.app import build_job, log, run_job

    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    overrides = list(hc.overrides.task)
    num = hc.job.num if multirun else None

    def record(status: str, detail: str) -> None:
        if multirun:
            sweep.record_job(hc.sweep.dir, num, status, overrides, detail)

    if multirun:
        sweep.quiet_console()
    try:
        sweep.load_plugins()  # a worker process of a sweep has not imported them yet
        digest = sweep.config_hash(cfg)
        if cfg.resume and sweep.already_done(out_dir, digest):
            log.info("already done, skipped: %s", out_dir)
            summary = {**run_files.read_result(out_dir / run_files.RESULT), "skipped": True}
            record("skipped", "already done")
        else:
            job = build_job(cfg)
            job.meta["config_hash"] = digest
            (out_dir / "error.txt").unlink(missing_ok=True)
            summary = run_job(job, out_dir)
            record("finished", sweep.describe(summary))
        return _returned(cfg, summary, out_dir)
    except ConfigError as e:
        if not multirun:
            _fail(str(e))
        raise _job_failed(out_dir, num, e, record) from None
    except OSError as e:
        if not multirun:
            _fail(_cannot_write(e))
        raise _job_failed(out_dir, num, e, record) from None
    except Exception as e:
        if not multirun:
            raise
        raise _job_failed(out_dir, num, e, record) from None


def _returned(cfg: DictConfig, summary: dict[str, Any], out_dir: Path) -> Any:
    """The job's return value: its result dict, or with ``tune.metric`` that metric as a float."""
    metric = cfg.tune.metric
    if metric is None:
        return summary
    from metaopt import tune
    from metaopt.report.tables import t0_lower_bound

    bound = None
    if cfg.tune.lower_bound is None and "outcome" in summary:
        from metaopt.report.jobs import read_job

        bound = t0_lower_bound(read_job(out_dir, out_dir))
    return tune.metric_value(summary, metric, cfg.tune.lower_bound, bound)


def _job_failed(out_dir: Path, num: Any, e: BaseException, record: Any) -> sweep.JobFailed:
    """Record a failed job (error.txt, else the sweep's log only) and return the one-line error that
    Hydra then reports for it (the traceback is in error.txt)."""
    from metaopt.app import log

    try:
        sweep.write_error(out_dir, e)
        where = f"see {out_dir / 'error.txt'}"
    except OSError as write_error:
        where = f"error.txt cannot be written ({sweep.one_line(write_error)})"
    record("failed", f"{sweep.one_line(e)}; {where}")
    log.error("job failed: %s (%s)", sweep.one_line(e), where)
    return sweep.JobFailed(f"job #{num} failed: {sweep.one_line(e)} ({where})")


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


def one_line(ex: BaseException, argv: list[str] = ()) -> str:  # type: ignore[assignment]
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
            from metaopt.registry import problem_parameters

            head = f"{head}; allowed: {', '.join(problem_parameters(chosen))}"
        except Exception:  # an unknown problem: its own message comes first
            pass
    if "hydra/sweeper/optuna" in text or "hydra/sweeper: optuna" in text:
        head += ' (the Optuna sweeper is an optional extra: pip install -e ".[tune]")'
    if "'hydra/launcher/ray'" in text:
        head += ' (the Ray launcher is an optional extra: pip install -e ".[cluster]")'
    if "Could not override 'optimizer'" in text:
        typed = next((a for a in argv if a.startswith("optimizer=")), "optimizer=NAME")
        head = (f"{typed}: the optimizer is added to the config, not replaced: write +{typed} "
                f"(with a plus)")
    return head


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
        _fail(one_line(e, argv))


def _check_folder(cfg: DictConfig, key: str) -> None:
    """A one-line error, before anything runs, when ``hydra.<key>`` cannot be written."""
    from omegaconf import OmegaConf

    try:
        folder = Path(str(OmegaConf.select(cfg, f"hydra.{key}")))
    except Exception:  # an interpolation only Hydra's run can resolve: Hydra will report it
        return
    reason = sweep.writable(folder)
    if reason is not None:
        _fail(f"hydra.{key}={folder}: cannot be written ({reason})")


def _prevalidate(overrides: list[str]) -> None:
    from hydra import initialize_config_module

    from metaopt.app import build_job

    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        cfg = _compose(overrides, overrides, hydra_config=True)
        try:
            build_job(cfg)
        except ConfigError as e:
            _fail(str(e))
        _check_folder(cfg, "run.dir")


def _prevalidate_sweep(args: list[str]) -> None:
    """Compose and build every job of the sweep (one per distinct config but the seeds, plus one per
    seed value: :func:`metaopt.sweep.representatives`) before it is launched."""
    from hydra import initialize_config_module

    from metaopt.app import build_job

    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        master = _compose(args, args, RunMode.MULTIRUN)
        try:
            jobs = sweep.job_overrides(master)
        except Exception as e:
            _fail(one_line(e, args))
        for job in sweep.representatives(jobs):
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


def main() -> None:
    try:
        sweep.absolute_plugin_paths()
        sweep.load_plugins()
    except Exception as e:
        _fail(f"{type(e).__name__}: {e}")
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
