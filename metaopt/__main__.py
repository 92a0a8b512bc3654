"""``python -m metaopt``: the Hydra entry point, with user errors reported in one line.

Before Hydra starts a single run, the config is composed and every object built once, so that a bad
name or value exits non-zero with one line on stderr and nothing written. Multirun sweeps get the
optimizer names checked up front and the rest per job.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from metaopt.config import register_configs
from metaopt.core import ConfigError

CONFIG_MODULE = "conf"


def _fail(message: str) -> None:
    print(f"metaopt: error: {message}", file=sys.stderr)
    sys.exit(2)


@hydra.main(version_base="1.3", config_path="pkg://" + CONFIG_MODULE, config_name="config")
def _hydra_main(cfg: DictConfig) -> dict[str, Any]:
    from metaopt import run_files, sweep
    from metaopt.app import build_job, log, run_job

    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    digest = sweep.config_hash(cfg)
    if cfg.resume and sweep.already_done(out_dir, digest):
        log.info("already done, skipped: %s", out_dir)
        return {**run_files.read_result(out_dir / run_files.RESULT), "skipped": True}
    try:
        job = build_job(cfg)
        job.meta["config_hash"] = digest
        (out_dir / "error.txt").unlink(missing_ok=True)
        return run_job(job, out_dir)
    except ConfigError as e:
        if not multirun:
            _fail(str(e))
        sweep.write_error(out_dir, e)
        log.error("job failed: %s (see %s)", e, out_dir / "error.txt")
        raise
    except Exception as e:
        sweep.write_error(out_dir, e)
        log.error("job failed: %s: %s (see %s)", type(e).__name__, e, out_dir / "error.txt")
        raise


def _overrides(argv: list[str]) -> list[str] | None:
    """The plain overrides of ``argv``, or None when it holds Hydra flags (--help, -m, --cfg...)."""
    return None if any(a.startswith("-") for a in argv) else list(argv)


def _one_line(ex: BaseException) -> str:
    """Hydra and OmegaConf errors span several lines; keep what names the value and the rule."""
    text = str(ex).strip()
    cause = ex.__cause__
    head = text.splitlines()[0] if text else type(ex).__name__
    if head.startswith("Error merging override "):
        head = head[len("Error merging override "):]
    if cause is not None and str(cause).strip():
        head = f"{head}: {str(cause).strip().splitlines()[0]}"
    if "Could not find" in text and "Available options" in text:
        options = [ln.strip() for ln in text.splitlines()[2:] if ln.strip() and ":" not in ln]
        head = f"{head}; available: {', '.join(options)}"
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


def _prevalidate(overrides: list[str]) -> None:
    from hydra import compose, initialize_config_module

    from metaopt.app import build_job

    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            cfg = compose(config_name="config", overrides=overrides)
    except Exception as e:
        _fail(_one_line(e))
    try:
        build_job(cfg)
    except ConfigError as e:
        _fail(str(e))


def _multirun_optimizer_overrides(argv: list[str]) -> list[str]:
    """In a sweep, ``optimizer.X=V`` becomes ``++optimizer.X=V``.

    Hydra composes a sweep's master config before any job adds the swept ``+optimizer`` group, so a
    plain override of one of its keys fails there. ``++`` defers the check to each job, where the
    structured schema still types the value and :func:`metaopt.make` still rejects an unknown name.
    """
    if not any(a in ("-m", "--multirun") for a in argv):
        return argv
    return ["++" + a if a.startswith("optimizer.") else a for a in argv]


def main() -> None:
    from metaopt.sweep import load_plugins

    try:
        load_plugins()
    except Exception as e:
        _fail(f"{type(e).__name__}: {e}")
    register_configs()
    sys.argv[1:] = _multirun_optimizer_overrides(sys.argv[1:])
    argv = sys.argv[1:]
    _check_optimizer_names(argv)
    plain = _overrides(argv)
    if plain is not None:
        _prevalidate(plain)
    _hydra_main()


if __name__ == "__main__":
    main()
