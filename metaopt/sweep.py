"""Sweep support for the Hydra app: resumable jobs, error files, the sweep's log and progress bar, the
guard that keeps one broken job folder from stopping a sweep, and user plugins.

- Every job writes its own directory; ``result.json`` is written last, so its presence means done.
  With ``resume=true`` a job whose directory already holds a ``result.json`` made from the same config
  (same ``config_hash``) is skipped, so rerunning an interrupted sweep into the same
  ``hydra.sweep.dir`` only runs what is missing.
- A job that fails writes ``error.txt`` (one line of what went wrong, then the traceback) into its own
  directory and raises, so Hydra marks it failed while the other jobs keep their results.
- Every job that ends appends one line to the sweep's log, ``SWEEP_DIR/sweep.log`` (time, job number,
  ``finished``/``failed``/``skipped``, its overrides, what came of it); a failure whose ``error.txt``
  cannot be written is recorded there. :class:`ProgressCallback` follows that log from the process that
  launched the sweep and draws one progress bar (finished, failed and skipped counts, ETA), whatever the
  launcher: the jobs may run in this process, in joblib workers or as submitit jobs.
- :func:`install_job_guard`: Hydra creates a job's folder, its log and its ``.hydra`` files before the
  job's code runs; an error there would escape the launcher and end the whole sweep. The guard turns it
  into that job's failure, recorded in the sweep's log. It also runs the job in the directory the sweep
  was launched from (a Ray worker runs where its cluster was started; docs/cluster.md).
- ``METAOPT_PLUGINS`` (comma-separated module names or ``.py`` paths) is imported before the configs are
  built and again, idempotently, at the start of every job (a joblib worker or a submitit job is another
  process), so an optimizer or problem defined in the user's own file is registered wherever it runs.
  A Ray cluster's workers do not inherit the launching shell's environment: conf/hydra/launcher/
  ray_cluster.yaml passes the variable on through Ray's runtime_env.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import itertools
import json
import logging
import os
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.errors import CompactHydraException
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

PLUGINS_ENV = "METAOPT_PLUGINS"
SWEEP_LOG = "sweep.log"
SEED_KEYS = ("seed", "scenario_seed")
log = logging.getLogger("metaopt")


# --- plugins -------------------------------------------------------------------------------------------


def _plugin_items() -> list[str]:
    return [s.strip() for s in os.environ.get(PLUGINS_ENV, "").split(",") if s.strip()]


def absolute_plugin_paths() -> None:
    """Rewrite the ``.py`` paths of ``METAOPT_PLUGINS`` as absolute paths, so that jobs started in
    another directory (submitit, a cluster) load the same files."""
    items = [str(Path(i).resolve()) if i.endswith(".py") else i for i in _plugin_items()]
    if items:
        os.environ[PLUGINS_ENV] = ",".join(items)


def load_plugins() -> list[str]:
    """Import the modules named in ``METAOPT_PLUGINS`` (each once per process: a module already
    imported is not executed again); returns their names."""
    loaded = []
    for item in _plugin_items():
        if item.endswith(".py"):
            path = Path(item).resolve()
            if not path.is_file():
                raise FileNotFoundError(f"{PLUGINS_ENV}: no such file {item!r}")
            digest = hashlib.sha256(str(path).encode()).hexdigest()[:8]
            name = f"metaopt_plugin_{path.stem}_{digest}"  # one module per file, whatever its name
            if name not in sys.modules:
                spec = importlib.util.spec_from_file_location(name, path)
                assert spec is not None and spec.loader is not None
                module = importlib.util.module_from_spec(spec)
                sys.modules[name] = module
                try:
                    spec.loader.exec_module(module)
                except BaseException:
                    del sys.modules[name]  # a broken plugin is not half-loaded for the next job
                    raise
        else:
            importlib.import_module(item)
        loaded.append(item)
    return loaded


class JobFailed(CompactHydraException):
    """A job of a sweep failed; its one-line reason is what Hydra prints at the end of the sweep (the
    traceback is in the job's error.txt)."""


# --- job state -----------------------------------------------------------------------------------------


def config_hash(cfg: DictConfig) -> str:
    """A digest of everything that determines a job's result (the task config minus ``resume``,
    output and tuning options)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(data, dict)
    for key in ("resume", "output", "tune"):
        data.pop(key, None)
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def already_done(out_dir: Path, digest: str) -> bool:
    """Whether ``out_dir`` holds a finished result of the same config (a result.json that cannot be
    read is not one: the job runs again)."""
    from metaopt import run_files

    path = out_dir / run_files.RESULT
    if not path.exists():
        return False
    try:
        return run_files.read_result(path).get("config_hash") == digest
    except run_files.RunFileError:
        return False


def write_error(out_dir: Path, exc: BaseException) -> None:
    """Leave ``error.txt``: the error in one line, then the traceback. Clears a stale result.json.
    Raises ``OSError`` when the directory cannot be written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        (out_dir / "result.json").unlink(missing_ok=True)
    except OSError:  # not a file (a directory in the way): it is no result either, and error.txt says why
        pass
    text = f"{type(exc).__name__}: {exc}\n\n" + "".join(
        traceback.format_exception(type(exc), exc, exc.__traceback__)
    )
    (out_dir / "error.txt").write_text(text)


def one_line(exc: BaseException) -> str:
    """``Type: message`` on one line, with the cause of a wrapped error (logging's "Unable to
    configure handler" hides the OSError that made it)."""
    text = (str(exc).strip().splitlines() or [""])[0]
    line = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    cause = exc.__cause__ or exc.__context__
    if cause is not None and not isinstance(exc, OSError):
        line += f" ({type(cause).__name__}: {(str(cause).strip().splitlines() or [''])[0]})"
    return line


def record_job(sweep_dir: Path | str, num: Any, status: str, overrides: Sequence[str], detail: str) -> bool:
    """Append one line to the sweep's log; returns False when it cannot be written (the sweep goes on)."""
    fields = [time.strftime("%Y-%m-%dT%H:%M:%S"), str(num), status, " ".join(overrides),
              detail.replace("\t", " ").replace("\n", " ")]
    line = "\t".join(fields) + "\n"
    try:
        # One write of one short line in append mode: lines of concurrent jobs do not interleave.
        with open(Path(sweep_dir) / SWEEP_LOG, "a", encoding="utf-8") as fh:
            fh.write(line)
        return True
    except OSError:
        return False


def describe(result: Any) -> str:
    """What a finished job produced, in a few words."""
    if isinstance(result, dict):
        if "outcome" in result:
            return f"{result['outcome']} at t={result['terminal_time_s']:.1f} s"
        if "objective" in result:
            return f"objective {result['objective']}"
    if isinstance(result, float):
        return f"metric {result!r}"
    return "done"


def quiet_console() -> None:
    """In a sweep, metaopt's log lines (the per-replan lines among them) go to each job's log file only;
    the console shows them at DEBUG verbosity (``hydra.verbose=metaopt``). The progress bar of the
    launching process reports every job instead."""
    verbose = logging.getLogger("metaopt").isEnabledFor(logging.DEBUG)
    if verbose:
        return
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler):
            if not any(isinstance(f, _NotMetaopt) for f in handler.filters):
                handler.addFilter(_NotMetaopt())


class _NotMetaopt(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not (record.name == "metaopt" or record.name.startswith("metaopt."))


# --- the jobs of a sweep, before it runs ---------------------------------------------------------------


def _is_basic(hydra_cfg: Any) -> bool:
    target = str(OmegaConf.select(hydra_cfg, "sweeper._target_", default="") or "")
    return target.endswith("BasicSweeper")


def job_overrides(master: DictConfig) -> list[list[str]]:
    """The task overrides of every job a sweep will launch, composed as Hydra's basic sweeper does (the
    sweeper's ``params`` then the command line's overrides, their cartesian product). For a tuning
    sweeper's search space, whose points are drawn as it runs, each interval contributes its two ends
    and each choice or range every value, so every value a trial can take is checked."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import IntervalSweep

    params = OmegaConf.select(master, "hydra.sweeper.params", default=None) or {}
    args = [f"{k}={v}" for k, v in params.items()] + list(master.hydra.overrides.task)
    final: dict[str, list[str]] = {}
    for o in OverridesParser.create().parse_overrides(args):
        key = o.get_key_element()
        if not o.is_sweep_override():
            final[key] = [f"{key}={o.get_value_element_as_str()}"]
        elif isinstance(o.value(), IntervalSweep):
            iv = o.value()
            final[key] = [f"{key}={iv.start!r}", f"{key}={iv.end!r}"]
        elif o.is_discrete_sweep():
            final[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
        # a glob sweep's values depend on the config; Hydra checks them itself
    return [list(x) for x in itertools.product(*final.values())]


def sweep_size(master: DictConfig) -> int:
    """How many jobs the sweep launches: the product of the swept values, or a tuning sweeper's
    ``n_trials``."""
    if not _is_basic(master.hydra):
        n = OmegaConf.select(master, "hydra.sweeper.n_trials", default=None)
        if isinstance(n, int):
            return n
    return len(job_overrides(master))


def representatives(jobs: Sequence[Sequence[str]]) -> list[list[str]]:
    """The jobs to compose and build so that every job's config is checked: one per distinct set of
    overrides other than the seeds, and one more for each seed value not met yet (a seed is checked on
    its own: any non-negative integer works with any config)."""
    seen_rest: set[tuple[str, ...]] = set()
    seen_seeds: set[str] = set()
    out = []
    for job in jobs:
        rest = tuple(o for o in job if o.lstrip("+~").split("=")[0] not in SEED_KEYS)
        seeds = [o for o in job if o not in rest]
        if rest not in seen_rest or any(s not in seen_seeds for s in seeds):
            out.append(list(job))
            seen_rest.add(rest)
            seen_seeds.update(seeds)
    return out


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


# --- the guard of a job's setup ------------------------------------------------------------------------

_LAUNCHER_MODULES = (
    # Hydra's plugin scan executes the launcher modules again, which then import run_job afresh from
    # hydra.core.utils: so the guard is installed there first, and in the modules already imported.
    "hydra.core.utils",
    "hydra._internal.hydra",  # a single run
    "hydra._internal.core_plugins.basic_launcher",
    "hydra_plugins.hydra_joblib_launcher._core",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher",
)
# Importing the Ray launcher's job module imports ray (a second of start-up): it is patched only where it
# is already imported (a Ray worker unpickles it with the job), since an import after the guard is installed
# takes the guarded run_job from hydra.core.utils anyway.
_RAY_JOB_MODULE = "hydra_plugins.hydra_ray_launcher._launcher_util"
# The launchers' loggers that write a line per launched job (the progress bar counts the jobs instead).
_QUIET_LOGGERS = _LAUNCHER_MODULES[2:] + ("hydra_plugins.hydra_ray_launcher._core", _RAY_JOB_MODULE)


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
                print(f"metaopt: error: the run folder {run_dir} cannot be set up: {one_line(e)}",
                      file=sys.stderr)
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
    reason = f"the job folder {out_dir} cannot be set up: {one_line(exc)}"
    try:
        write_error(out_dir, RuntimeError(reason))
        where = "error.txt"
    except OSError as e:
        where = f"error.txt cannot be written either ({one_line(e)})"
    record_job(sweep_dir, num, "failed", overrides, f"{reason}; {where}")
    ret = JobReturn()
    ret.overrides = overrides
    ret.status = JobStatus.FAILED
    ret.return_value = JobFailed(f"job #{num} failed: {reason}")
    ret.working_dir = os.getcwd()
    return ret


def install_job_guard() -> None:
    """Wrap ``run_job`` in every launcher module that is installed (idempotent; see the module
    docstring). Called when :mod:`metaopt.cli` is imported, which happens in every process that runs a
    job of ours (a worker unpickles the task function from there)."""
    for name in _LAUNCHER_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        module.run_job = _guarded(module.run_job)  # type: ignore[attr-defined]
    ray_jobs = sys.modules.get(_RAY_JOB_MODULE)
    if ray_jobs is not None:
        ray_jobs.run_job = _guarded(ray_jobs.run_job)  # type: ignore[attr-defined]


# --- progress ------------------------------------------------------------------------------------------


class _Follower:
    """Follows the sweep's log from where it ended when the sweep started, and draws the bar."""

    def __init__(self, sweep_dir: Path, total: int | None) -> None:
        from tqdm import tqdm

        self.path = sweep_dir / SWEEP_LOG
        self.offset = self.path.stat().st_size if self.path.exists() else 0
        self.counts = {"finished": 0, "failed": 0, "skipped": 0}
        self.failures: list[str] = []
        self.start = time.perf_counter()
        self.bar = tqdm(total=total, desc="sweep", unit="job", file=sys.stderr, dynamic_ncols=True,
                        mininterval=0.5 if sys.stderr.isatty() else 2.0)
        self._postfix()
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="metaopt-progress", daemon=True)
        self.thread.start()

    def _postfix(self) -> None:
        self.bar.set_postfix_str(", ".join(f"{k}={v}" for k, v in self.counts.items()), refresh=False)

    def _run(self) -> None:
        while not self._stop.wait(0.25):
            self.poll()

    def poll(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self.offset)
                data = fh.read()
        except OSError:
            return
        end = data.rfind(b"\n") + 1
        self.offset += end
        for raw in data[:end].splitlines():
            parts = raw.decode("utf-8", errors="replace").split("\t")
            if len(parts) < 5 or parts[2] not in self.counts:
                continue
            _, num, status, overrides, detail = parts[:5]
            self.counts[status] += 1
            if status == "failed":
                line = f"job #{num} failed: {detail}" + (f" ({overrides})" if overrides else "")
                self.failures.append(line)
                self.bar.write(line, file=sys.stderr)
            self._postfix()
            self.bar.update(1)

    def close(self) -> str:
        self._stop.set()
        self.thread.join(timeout=2)
        self.poll()
        self.bar.close()
        c = self.counts
        return (f"sweep {self.path.parent}: {sum(c.values())} jobs ended in "
                f"{time.perf_counter() - self.start:.1f} s: {c['finished']} finished, {c['failed']} failed, "
                f"{c['skipped']} skipped (log: {self.path})")


class ProgressCallback(Callback):
    """The progress bar of a sweep, drawn by the process that launched it (see the module docstring);
    the summary line is printed when the sweep ends, also when a job failed."""

    # The callback travels to the workers with Hydra's context: the bar (a thread) stays in this process.
    _follower: _Follower | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if not logging.getLogger("metaopt").isEnabledFor(logging.DEBUG):
            for name in _QUIET_LOGGERS:
                logging.getLogger(name).setLevel(logging.WARNING)
        sweep_dir = Path(str(config.hydra.sweep.dir))
        try:
            sweep_dir.mkdir(parents=True, exist_ok=True)
            total: int | None = sweep_size(config)
        except Exception:  # progress is a convenience; Hydra reports what is wrong with the sweep
            total = None
        ProgressCallback._follower = _Follower(sweep_dir, total)
        import atexit

        atexit.register(self._finish)  # a failed job ends the sweep by an exception, past on_multirun_end

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._finish()

    @staticmethod
    def _finish() -> None:
        follower, ProgressCallback._follower = ProgressCallback._follower, None
        if follower is not None:
            print(follower.close(), flush=True)
