"""The jobs of a sweep, before it runs: the overrides of every job Hydra's sweeper will launch, how many,
and which of them to build so that every job's config is checked before any is launched."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig, OmegaConf

SEED_KEYS = ("seed", "scenario_seed")


def is_basic(hydra_cfg: Any) -> bool:
    """Whether ``hydra_cfg`` (a config's ``hydra`` node) selects Hydra's basic sweeper."""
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
    ``n_trials`` (times ``tune.seeds`` for ``hydra/sweeper=tune``)."""
    if not is_basic(master.hydra):
        n = OmegaConf.select(master, "hydra.sweeper.n_trials", default=None)
        if isinstance(n, int):
            from metaopt.app import tuner

            return n * int(master.tune.seeds) if tuner.is_tuning(master) else n
    return len(job_overrides(master))


def _literal_seed(override: str) -> int | None:
    """The value of a seed override written as a plain integer (``seed=7``), else None."""
    value = override.split("=", 1)[1].strip() if "=" in override else ""
    try:
        return int(value, 10)
    except ValueError:
        return None


def _is_seed(override: str) -> bool:
    return override.lstrip("+~").split("=")[0] in SEED_KEYS


def check_literal_seeds(jobs: Sequence[Sequence[str]]) -> str | None:
    """The one-line error of the first seed override written as a negative integer, else None. Seeds
    written as plain integers need no composition to be checked (any integer >= 0 works with any
    config), so :func:`representatives` leaves them out."""
    for job in jobs:
        for o in job:
            if _is_seed(o):
                value = _literal_seed(o)
                if value is not None and value < 0:
                    return f"{o}: seeds must be integers >= 0 (in the sweep's job {' '.join(job)})"
    return None


def representatives(jobs: Sequence[Sequence[str]]) -> list[list[str]]:
    """The jobs to compose and build so that every job's config is checked: one per distinct set of
    overrides other than the seeds, and one more for each seed value not met yet that is not a plain
    integer (those are checked by :func:`check_literal_seeds`, without composing anything)."""
    seen_rest: set[tuple[str, ...]] = set()
    seen_seeds: set[str] = set()
    out = []
    for job in jobs:
        rest = tuple(o for o in job if not _is_seed(o))
        seeds = [o for o in job if _is_seed(o) and _literal_seed(o) is None]
        if rest not in seen_rest or any(s not in seen_seeds for s in seeds):
            out.append(list(job))
            seen_rest.add(rest)
            seen_seeds.update(seeds)
    return out
