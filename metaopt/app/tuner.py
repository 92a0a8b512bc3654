"""``hydra/sweeper=tune``: parameter tuning with Optuna's ask-and-tell interface, several seeds per trial.

Hydra's own Optuna sweeper (``hydra-optuna-sweeper``, 1.3.0 its newest release) requires optuna < 3, whose
SQL storage fails on SQLAlchemy 2 and which pip cannot install beside a current Optuna. This sweeper runs
on current Optuna (4 and 5) through ``study.ask`` and ``study.tell``, launching every job through the
configured Hydra launcher (basic, ``parallel``, ``slurm``...), so a trial's jobs are ordinary jobs of the
sweep: built by the same job builder, checked before the sweep starts, logged in ``sweep.log`` and counted
by the progress bar, each with its own folder and files.

- the search space: ``hydra.sweeper.params`` and the command line's sweep overrides, in Hydra's override
  grammar: ``interval(a, b)`` (a float, or an integer when both ends are written as integers),
  ``tag(log, interval(a, b))``
  (on a log scale), ``range(a, b[, step])`` (integers), ``a,b,c`` or ``choice(a, b, c)`` (categories);
- a trial is ``tune.seeds`` jobs, seeds ``seed, seed + 1, ...`` (the same for every trial, so trials are
  compared on the same random numbers), each returning ``tune.metric``
  (:mod:`metaopt.app.tune`); the trial's value is their ``tune.aggregate`` (``mean`` or ``median``) and
  every seed's value is kept in the trial's user attributes (``values``, with the jobs' numbers in
  ``jobs``);
- a trial with a failed job fails (``TrialState.FAIL``, counted in the summary and in ``sweep.log``); the
  study goes on;
- ``hydra.sweeper.storage``: an Optuna storage URL (``sqlite:///tune.db``) that ``optuna-dashboard`` and
  ``optuna.load_study`` read; null keeps the study in memory. ``SWEEP_DIR/optimization_results.yaml``
  holds the best parameters and the counts either way.
"""

from __future__ import annotations

import logging
import re
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.utils import JobStatus
from hydra.plugins.sweeper import Sweeper
from omegaconf import DictConfig, OmegaConf

from metaopt.app.errors import one_line
from metaopt.core import ConfigError

log = logging.getLogger(__name__)

TARGET = "metaopt.app.tuner.TuneSweeper"
AGGREGATES = ("mean", "median")
SAMPLERS = ("tpe", "random")
DIRECTIONS = ("minimize", "maximize")


@dataclass
class TuneSweeperConf:
    """``hydra.sweeper`` of ``hydra/sweeper=tune`` (see the module docstring)."""

    _target_: str = TARGET
    direction: str = "minimize"
    study_name: Any = None  # null: named after the sweep's folder
    storage: Any = None  # an Optuna storage URL, e.g. sqlite:///tune.db; null: in memory
    n_trials: int = 20
    n_jobs: int = 1  # trials asked for at once (their jobs run in parallel with hydra/launcher=parallel)
    sampler: str = "tpe"
    sampler_seed: Any = 0  # null: fresh entropy (not reproducible)
    params: dict[str, str] = field(default_factory=dict)


def register() -> None:
    """Store ``hydra/sweeper=tune`` in Hydra's ConfigStore."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(group="hydra/sweeper", name="tune", node=TuneSweeperConf, provider="metaopt")


def is_tuning(master: DictConfig) -> bool:
    """Whether ``master`` is the config of a sweep by this sweeper."""
    return str(OmegaConf.select(master, "hydra.sweeper._target_", default="")) == TARGET


def search_space(arguments: list[str]) -> tuple[dict[str, Any], list[str], dict[str, str]]:
    """``(distributions by key, fixed overrides, prefixes)`` from sweep overrides in Hydra's grammar: a
    key is named without its ``+``/``++`` (which ``prefixes`` keeps, to write the trial's overrides)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import Glob, IntervalSweep, RangeSweep
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    space: dict[str, Any] = {}
    fixed: list[str] = []
    prefixes: dict[str, str] = {}
    for o in OverridesParser.create().parse_overrides(arguments):
        key = o.get_key_element().lstrip("+~")
        prefixes[key] = o.get_key_element()[:-len(key)]
        if not o.is_sweep_override():
            fixed.append(o.input_line)
            continue
        if key == "seed":
            raise ConfigError(f"{o.input_line}: a tuning sweep runs tune.seeds seeds per trial, from seed "
                              "(seed, seed + 1, ...): give one seed")
        value = o.value()
        if isinstance(value, Glob):
            raise ConfigError(f"{o.input_line}: not a search dimension a tuning sweep can draw from "
                              "(use interval(a, b), tag(log, interval(a, b)), range(a, b) or a,b,c)")
        if isinstance(value, IntervalSweep):
            low, high = value.start, value.end
            log_scale = "log" in value.tags
            # Hydra reads an interval's ends as floats: ends written as integers make an integer dimension
            if re.search(r"interval\(\s*[-+]?\d+\s*,\s*[-+]?\d+\s*\)", o.input_line):
                space[key] = IntDistribution(int(low), int(high), log=log_scale)
            elif isinstance(low, int) and isinstance(high, int):
                space[key] = IntDistribution(low, high, log=log_scale)
            else:
                space[key] = FloatDistribution(float(low), float(high), log=log_scale)
        elif isinstance(value, RangeSweep) and not value.shuffle and all(
                isinstance(x, int) for x in (value.start, value.stop, value.step)) and value.step > 0 \
                and value.stop > value.start:
            # range(a, b) excludes b: the last value it takes is the high end
            last = value.start + value.step * ((value.stop - 1 - value.start) // value.step)
            space[key] = IntDistribution(value.start, last, step=value.step)
        elif o.is_discrete_sweep():
            space[key] = CategoricalDistribution(list(o.sweep_string_iterator()))
        else:
            raise ConfigError(f"{o.input_line}: not a search dimension a tuning sweep can draw from "
                              "(use interval(a, b), tag(log, interval(a, b)), range(a, b) or a,b,c)")
    return space, fixed, prefixes


def _override(key: str, value: Any) -> str:
    return f"{key}={value!r}" if isinstance(value, float) else f"{key}={value}"  # repr: every digit


def check(master: DictConfig, arguments: list[str]) -> None:
    """Refuse, in one line, what a tuning sweep of ``arguments`` cannot run (before anything is
    written)."""
    sw = master.hydra.sweeper
    search_space([f"{k}={v}" for k, v in (sw.params or {}).items()] + list(arguments))
    for name, value, allowed in (("direction", sw.direction, DIRECTIONS), ("sampler", sw.sampler, SAMPLERS)):
        if value not in allowed:
            raise ConfigError(f"hydra.sweeper.{name}={value!r}: allowed values are {', '.join(allowed)}")
    for name in ("n_trials", "n_jobs"):
        if int(sw[name]) < 1:
            raise ConfigError(f"hydra.sweeper.{name}={sw[name]}: must be a positive integer")
    tune = master.tune
    if tune.metric is None:
        raise ConfigError("hydra/sweeper=tune needs tune.metric=NAME: the number each job returns")
    if int(tune.seeds) < 1:
        raise ConfigError(f"tune.seeds={tune.seeds}: must be a positive integer")
    if tune.aggregate not in AGGREGATES:
        raise ConfigError(f"tune.aggregate={tune.aggregate!r}: allowed values are {', '.join(AGGREGATES)}")


class TuneSweeper(Sweeper):
    """Optuna's ask-and-tell over Hydra's launcher (see the module docstring)."""

    def __init__(self, direction: str, study_name: Any, storage: Any, n_trials: int, n_jobs: int,
                 sampler: str, sampler_seed: Any, params: Any) -> None:
        self.direction, self.study_name, self.storage = direction, study_name, storage
        self.n_trials, self.n_jobs = int(n_trials), int(n_jobs)
        self.sampler_name, self.sampler_seed = sampler, sampler_seed
        self.params = {str(k): str(v) for k, v in (params or {}).items()}
        self.job_idx = 0
        self._study: Any = None

    def setup(self, *, hydra_context: Any, task_function: Any, config: DictConfig) -> None:
        from hydra.core.plugins import Plugins

        self.config = config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)
        self.seeds = int(config.tune.seeds)
        self.aggregate = str(config.tune.aggregate)
        self.first_seed = int(config.seed)
        self.sweep_dir = Path(str(config.hydra.sweep.dir))

    def create_study(self) -> Any:
        """The Optuna study (loaded if the storage holds one of that name); raises ``ConfigError`` in
        one line when the storage cannot be opened."""
        import optuna

        if self._study is not None:
            return self._study
        optuna.logging.set_verbosity(optuna.logging.WARNING)  # the summary line says what matters
        samplers = {"tpe": optuna.samplers.TPESampler, "random": optuna.samplers.RandomSampler}
        seed = None if self.sampler_seed is None else int(self.sampler_seed)
        name = self.study_name or self.sweep_dir.name
        try:
            sampler = samplers[self.sampler_name](seed=seed)
            self._study = optuna.create_study(study_name=name, storage=self.storage, direction=self.direction,
                                              sampler=sampler, load_if_exists=True)
            return self._study
        except Exception as e:
            raise ConfigError(f"hydra.sweeper.storage={self.storage}: cannot be opened "
                              f"({one_line(e, typed=True)})") from None

    def sweep(self, arguments: list[str]) -> dict[str, Any]:
        import optuna

        space, fixed, prefixes = search_space([f"{k}={v}" for k, v in self.params.items()] + list(arguments))
        fixed = [o for o in fixed if o.lstrip("+~").split("=")[0] != "seed"]
        study = self.create_study()
        counts = {"complete": 0, "failed": 0}
        to_go = self.n_trials
        while to_go > 0:
            batch = [study.ask(space) for _ in range(min(self.n_jobs, to_go))]
            overrides = [[*fixed, *(_override(prefixes[k] + k, v) for k, v in trial.params.items()),
                          f"seed={self.first_seed + i}"] for trial in batch for i in range(self.seeds)]
            returns = self.launcher.launch(overrides, initial_job_idx=self.job_idx)
            for k, trial in enumerate(batch):
                rets = returns[k * self.seeds:(k + 1) * self.seeds]
                jobs = list(range(self.job_idx + k * self.seeds, self.job_idx + (k + 1) * self.seeds))
                trial.set_user_attr("jobs", jobs)
                failed = [r for r in rets if r.status != JobStatus.COMPLETED]
                if failed:
                    trial.set_user_attr("failure", one_line(failed[0]._return_value, typed=True))
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                    counts["failed"] += 1
                    log.warning("trial %d failed: %s", trial.number, trial.user_attrs["failure"])
                    continue
                values = [float(r.return_value) for r in rets]
                trial.set_user_attr("values", values)
                value = statistics.fmean(values) if self.aggregate == "mean" else statistics.median(values)
                study.tell(trial, value)
                counts["complete"] += 1
            self.job_idx += len(returns)
            to_go -= len(batch)
        return self._summary(study, counts, space)

    def _summary(self, study: Any, counts: dict[str, int], space: dict[str, Any]) -> dict[str, Any]:
        import optuna

        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        summary: dict[str, Any] = {
            "name": "metaopt.tune", "study_name": study.study_name, "storage": self.storage,
            "direction": self.direction, "metric": str(self.config.tune.metric),
            "seeds_per_trial": self.seeds,
            "aggregate": self.aggregate, "trials_this_sweep": counts["complete"] + counts["failed"],
            "complete_this_sweep": counts["complete"], "failed_this_sweep": counts["failed"],
            "search_space": sorted(space),
        }
        if complete:
            best = study.best_trial
            summary.update(best_params=dict(best.params), best_value=best.value, best_trial=best.number,
                           best_values_per_seed=best.user_attrs.get("values"))
        self.sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(OmegaConf.create(summary), self.sweep_dir / "optimization_results.yaml")
        line = (f"tune {study.study_name}: {summary['trials_this_sweep']} trials, {counts['complete']} "
                f"complete, {counts['failed']} failed")
        if complete:
            line += (f"; best {self.aggregate} {summary['metric']} {study.best_value:.6g} at "
                     f"{study.best_params}")
        print(line, flush=True)
        if not complete:
            raise RuntimeError(f"every trial failed ({counts['failed']}); see {self.sweep_dir / 'sweep.log'}")
        return summary


def make_sweeper(master: DictConfig, hydra_context: Any, task_function: Any) -> TuneSweeper:
    """The sweeper of ``master``, set up, its study opened (a storage that cannot be opened is a
    ``ConfigError`` before anything runs)."""
    params = OmegaConf.to_container(master.hydra.sweeper, resolve=True)
    assert isinstance(params, dict)
    params.pop("_target_", None)
    sweeper = TuneSweeper(**params)
    sweeper.setup(hydra_context=hydra_context, task_function=task_function, config=master)
    sweeper.create_study()
    return sweeper
