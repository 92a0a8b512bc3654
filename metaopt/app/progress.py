"""The progress of a sweep: every job that ends appends one line to the sweep's log,
``SWEEP_DIR/sweep.log`` (time, job number, ``finished``/``failed``/``skipped``, its overrides, what came of
it); :class:`ProgressCallback` follows that log from the process that launched the sweep and draws one
progress bar (finished, failed and skipped counts, ETA), whatever the launcher: the jobs may run in this
process, in joblib workers or as submitit jobs. In a sweep, metaopt's own log lines go to each job's log
file only (:func:`quiet_console`).
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

SWEEP_LOG = "sweep.log"
#: Hydra's launcher modules, whose line per launched job the bar replaces
LAUNCHER_LOGGERS = (
    "hydra._internal.core_plugins.basic_launcher",
    "hydra_plugins.hydra_joblib_launcher._core",
    "hydra_plugins.hydra_submitit_launcher.submitit_launcher",
    "hydra_plugins.hydra_ray_launcher._core",
    "hydra_plugins.hydra_ray_launcher._launcher_util",
)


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
            for name in LAUNCHER_LOGGERS:  # their line per launched job: the bar counts them instead
                logging.getLogger(name).setLevel(logging.WARNING)
        sweep_dir = Path(str(config.hydra.sweep.dir))
        try:
            sweep_dir.mkdir(parents=True, exist_ok=True)
            from metaopt.app.expand import sweep_size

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
