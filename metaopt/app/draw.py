"""``python -m metaopt.app.draw DIR [DIR ...]``: draw the figures of finished jobs from their files.

A sweep's jobs draw no figures by default (``output.plots: null``, see :mod:`metaopt.app.job`): the
figures of a small job cost about as much as the job. This command draws them afterwards, for every job
folder (a folder with a ``result.json``) under the given folders: each job's task, rebuilt from the
problem and parameters its result.json records, draws its own figures (:meth:`metaopt.task.Task.draw`)
from the job's files, as the job itself would have drawn them with ``output.plots=true``.

A folder that does not exist, or holds no job, is a one-line error (exit status 2); a job whose files
cannot be read or drawn is named on one line and the others are still drawn (exit status 1).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from metaopt.app.errors import fail, one_line
from metaopt.task import Output


def job_folders(roots: Sequence[Path]) -> list[Path]:
    """Every folder under ``roots`` (each root included) that holds a result.json, sorted."""
    from metaopt.run_files import RESULT

    found = set()
    for root in roots:
        if (root / RESULT).is_file():
            found.add(root)
        found.update(p.parent for p in root.rglob(RESULT) if p.is_file())
    return sorted(found)


def draw_job(folder: Path, output: Output) -> list[Path]:
    """Draw one job's figures into ``folder``; raises with a one-line reason when it cannot."""
    from metaopt import registry, run_files
    from metaopt.app import plugins
    from metaopt.task import task_of

    plugins.load_plugins()  # a plug-in's problem (a worker process of --jobs has not loaded them)
    result = run_files.read_result(folder / run_files.RESULT)
    name = result.get("problem")
    params = result.get("problem_params") or {}
    task = task_of(registry.make_problem(name, **params))
    recorded = result.get("task")
    if recorded is not None and recorded != task.name:
        raise ValueError(f"result.json names task {recorded!r}, but problem={name!r} builds {task.name!r}")
    return task.draw(folder, output)


def _draw_one(args: tuple[Path, Output]) -> tuple[Path, list[Path] | None, str]:
    folder, output = args
    try:
        return folder, draw_job(folder, output), ""
    except Exception as e:  # one job's fault: named, the others are drawn
        return folder, None, one_line(e, typed=True)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m metaopt.app.draw", description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, help="sweep or job folders")
    parser.add_argument("--plans-shown", type=int, default=3, help="map panels of a mission's figure")
    parser.add_argument("--animation", action="store_true", help="also a mission's mission.gif")
    parser.add_argument("--jobs", type=int, default=1, help="processes drawing at once (default 1)")
    args = parser.parse_args(argv)
    prog = "metaopt.app.draw"
    if args.plans_shown < 1:
        fail(f"--plans-shown={args.plans_shown}: must be a positive integer", prog)
    if args.jobs < 1:
        fail(f"--jobs={args.jobs}: must be a positive integer", prog)
    for folder in args.folders:
        if not folder.is_dir():
            fail(f"{folder}: no such folder", prog)
    folders = job_folders(args.folders)
    if not folders:
        fail(f"no job folder (one with a result.json) under {', '.join(map(str, args.folders))}", prog)
    from metaopt.app import plugins

    try:
        plugins.absolute_plugin_paths()
        plugins.load_plugins()
    except Exception as e:
        fail(one_line(e), prog)
    output = Output(True, args.plans_shown, args.animation)
    start = time.perf_counter()
    work = [(f, output) for f in folders]
    if args.jobs == 1 or len(work) == 1:
        outcomes = [_draw_one(w) for w in work]
    else:
        with ProcessPoolExecutor(max_workers=min(args.jobs, len(work))) as pool:
            outcomes = list(pool.map(_draw_one, work))
    failed = [(f, why) for f, files, why in outcomes if files is None]
    drawn = sum(len(files) for _, files, _ in outcomes if files is not None)
    for folder, why in failed:
        print(f"{prog}: {folder}: {why}", file=sys.stderr)
    print(f"{drawn} figures drawn in {len(folders) - len(failed)} of {len(folders)} job folders in "
          f"{time.perf_counter() - start:.1f} s" + (f"; {len(failed)} failed" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
