"""A second process that draws a single run's figures, started before the run is composed.

matplotlib takes most of a second to import (docs/performance.md), as long as composing and solving a
small job. So on a machine with a second core a single run (``python -m metaopt ...`` without ``-m``)
forks this worker as it starts: the worker imports matplotlib while the run composes its config and
solves, then draws the figures from the run's files once the run has written them
(:func:`metaopt.app.draw.draw_job`, the same drawing as the job's own), and the run waits for it before
it ends, so that the figures are there when the command returns; where the worker cannot draw them,
the run draws them itself (and raises what drawing raises). A worker the run does not use (figures
off, a resumed run already done, an error) is told to stop. With one core, without ``os.fork``
(Windows) or off Linux (macOS's system libraries are not safe to fork), or with
``METAOPT_FIGURE_WORKER=0``, the run draws in its own process, as a sweep's jobs do.
"""

from __future__ import annotations

import os
import pickle
import sys
from pathlib import Path

from metaopt.task import Output

ENV = "METAOPT_FIGURE_WORKER"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _read_all(fd: int) -> bytes:
    chunks = []
    while True:
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _serve(commands: int, replies: int) -> None:
    """The worker: import the figures' library, wait for one folder to draw, draw it, reply."""
    try:
        import metaopt.figures  # noqa: F401  (the point: imported while the run composes and solves)
    except Exception:  # drawing below reports it, as the run's own process would
        pass
    data = _read_all(commands)
    if not data:  # the run draws nothing
        return
    folder, output = pickle.loads(data)
    from metaopt.app.draw import draw_job

    try:
        payload = pickle.dumps([str(p) for p in draw_job(Path(folder), output)])
    except Exception:  # the run draws itself, so that the error is raised there with its own traceback
        return
    _write_all(replies, payload)


class FigureWorker:
    """The forked worker, seen from the run: :meth:`draw` once, or :meth:`close`."""

    def __init__(self, pid: int, commands: int, replies: int) -> None:
        self.pid, self._commands, self._replies = pid, commands, replies
        self._open = True

    @classmethod
    def start(cls) -> FigureWorker | None:
        """Fork the worker; None where it would not help (see the module docstring). A value of
        ``METAOPT_FIGURE_WORKER`` other than 0 or 1 is a ValueError."""
        switch = os.environ.get(ENV, "1")
        if switch not in ("0", "1"):
            raise ValueError(f"{ENV}={switch!r}: allowed values are 1 (the default: a single run draws its "
                             "figures in a worker process where it helps) and 0 (in its own process)")
        if switch == "0" or sys.platform != "linux" or not hasattr(os, "fork"):
            return None
        if _cores() < 2:
            return None
        commands_r, commands_w = os.pipe()
        replies_r, replies_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the worker: never returns into the run's code
            status = 0
            try:
                os.close(commands_w)
                os.close(replies_r)
                _serve(commands_r, replies_w)
            except BaseException:  # noqa: BLE001  (Ctrl-C included: the run reports what it sees)
                status = 1
            finally:
                os._exit(status)
        os.close(commands_r)
        os.close(replies_w)
        return cls(pid, commands_w, replies_r)

    def draw(self, folder: Path, output: Output) -> list[Path] | None:
        """Have the worker draw the figures of the run folder ``folder``: the files written, or None when
        it could not (it died, or drawing failed), so that the caller draws them itself and an error is
        raised where the run would raise it."""
        if not self._open:
            return None
        self._open = False
        try:
            _write_all(self._commands, pickle.dumps((str(Path(folder).resolve()), output)))
        except OSError:  # the worker is gone
            pass
        finally:
            os.close(self._commands)
        try:
            data = _read_all(self._replies)
        finally:
            os.close(self._replies)
            self._reap()
        return [Path(p) for p in pickle.loads(data)] if data else None

    def close(self) -> None:
        """Stop a worker that has nothing to draw (idempotent)."""
        if self._open:
            self._open = False
            os.close(self._commands)
            os.close(self._replies)
            self._reap()

    def _reap(self) -> None:
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass


_worker: FigureWorker | None = None


def start() -> None:
    """Start the single run's worker (:meth:`FigureWorker.start`), if it helps here."""
    global _worker
    stop()
    _worker = FigureWorker.start()


def take() -> FigureWorker | None:
    """The worker started for this run, handed over once (None if there is none)."""
    global _worker
    worker, _worker = _worker, None
    return worker


def stop() -> None:
    """Stop the worker if the run did not use it."""
    worker = take()
    if worker is not None:
        worker.close()
