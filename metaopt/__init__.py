"""metaopt: pluggable metaheuristics compared fairly, first on online UAV path planning.

>>> import metaopt
>>> opt = metaopt.make("iwpa", pack_size=50)
>>> res = opt.minimize(problem, metaopt.Budget(max_evaluations=10_000), rng)
"""

from metaopt.constraints import Ranking
from metaopt.core import (
    Budget,
    ConfigError,
    Evaluator,
    History,
    Optimizer,
    OptimizeResult,
    Problem,
    ProblemError,
    Progress,
)
from metaopt.registry import (
    available,
    available_problems,
    make,
    make_problem,
    optimizer_class,
    problem_class,
    register,
    register_preset,
    register_problem,
    register_task,
)
from metaopt.runs import save_run
from metaopt.task import Metric, StaticTask, Task

__all__ = [
    "Budget",
    "ConfigError",
    "Evaluator",
    "History",
    "Metric",
    "OptimizeResult",
    "Optimizer",
    "Problem",
    "ProblemError",
    "Progress",
    "Ranking",
    "StaticTask",
    "Task",
    "available",
    "available_problems",
    "make",
    "make_problem",
    "optimizer_class",
    "problem_class",
    "register",
    "register_preset",
    "register_problem",
    "register_task",
    "save_run",
]
__version__ = "0.1.0"
