"""Sweep support for the Hydra app: resumable jobs, error files, progress lines, user plugins.

- Every job writes its own directory; ``result.json`` is written last, so its presence means done.
  With ``resume=true`` a job whose directory already holds a ``result.json`` made from the same config
  (same ``config_hash``) is skipped, so rerunning an interrupted sweep into the same
  ``hydra.sweep.dir`` only runs what is missing.
- A job that fails writes ``error.txt`` (one line of what went wrong, then the traceback) into its own
  directory and raises, so Hydra marks it failed while the other jobs keep their results.
- :class:`ProgressCallback` prints one line per finished job and the overall count.
- ``METAOPT_PLUGINS`` (comma-separated module names or ``.py`` paths) is imported before the configs are
  built, so an optimizer defined in the user's own file is registered and selectable as ``+optimizer``.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import os
import sys
import traceback
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

PLUGINS_ENV = "METAOPT_PLUGINS"


def load_plugins() -> list[str]:
    """Import the modules named in ``METAOPT_PLUGINS``; returns their names."""
    loaded = []
    for item in filter(None, (s.strip() for s in os.environ.get(PLUGINS_ENV, "").split(","))):
        if item.endswith(".py"):
            path = Path(item).resolve()
            if not path.exists():
                raise FileNotFoundError(f"{PLUGINS_ENV}: no such file {item!r}")
            spec = importlib.util.spec_from_file_location(f"metaopt_plugin_{path.stem}", path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module
            spec.loader.exec_module(module)
        else:
            importlib.import_module(item)
        loaded.append(item)
    return loaded


def config_hash(cfg: DictConfig) -> str:
    """A digest of everything that determines a job's result (the task config minus ``resume`` and
    output options)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(data, dict)
    for key in ("resume", "output"):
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
    """Leave ``error.txt``: the error in one line, then the traceback. Clears a stale result.json."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "result.json").unlink(missing_ok=True)
    text = f"{type(exc).__name__}: {exc}\n\n" + "".join(
        traceback.format_exception(type(exc), exc, exc.__traceback__)
    )
    (out_dir / "error.txt").write_text(text)


def _sweep_total(sweep_dir: Path) -> int | None:
    """Number of jobs of the sweep: the sweeper's params (from an experiment config) overridden by the
    command line's sweeps, both as saved in multirun.yaml."""
    try:
        from hydra.core.override_parser.overrides_parser import OverridesParser

        hydra_cfg = OmegaConf.load(sweep_dir / "multirun.yaml").hydra
        params = hydra_cfg.sweeper.get("params") or {}
        parser = OverridesParser.create()
        counts: dict[str, int] = {}
        args = [f"{k}={v}" for k, v in params.items()] + list(hydra_cfg.overrides.task)
        for o in parser.parse_overrides(args):
            n = len(list(o.sweep_string_iterator())) if o.is_sweep_override() else 1
            counts[o.key_or_group] = n
        total = 1
        for n in counts.values():
            total *= n
        return total
    except Exception:  # progress is a convenience; never fail a job over it
        return None


class ProgressCallback(Callback):
    """One line per finished job (its number, overrides and outcome) and the overall count."""

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        hc = config.hydra
        if str(hc.mode) != "RunMode.MULTIRUN":
            return
        sweep_dir = Path(hc.sweep.dir)
        finished = sum(1 for p in sweep_dir.rglob("*") if p.name in ("result.json", "error.txt"))
        total = _sweep_total(sweep_dir)
        count = f"{finished}/{total}" if total else f"{finished}"
        overrides = " ".join(hc.overrides.task)
        if job_return.status == JobStatus.COMPLETED:
            res = job_return.return_value or {}
            if "outcome" in res:
                what = f"{res['outcome']} at t={res['terminal_time_s']:.1f} s"
            elif "objective" in res:
                what = f"objective {res['objective']}"
            else:
                what = "done"
            if res.get("skipped"):
                what += " (already done, skipped)"
        else:
            # return_value re-raises a failed job's exception; the stored one is what to print
            what = f"FAILED: {job_return._return_value} (see error.txt)"
        print(f"[{count} jobs] #{hc.job.num} {overrides}: {what}", flush=True)
