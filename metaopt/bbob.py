"""``problem=bbob``: COCO's bbob functions (:mod:`metaopt.problems.bbob`) as a registered problem.

``problem.function`` (1-24), ``problem.instance`` (COCO's instance number) and ``problem.dim`` (2, 3, 5,
10, 20 or 40) pick one problem of the suite; ``metaopt.make_problem("bbob", function=8, dim=5)`` builds it
from Python. It needs the ``coco`` extra (``pip install metaopt[coco]``, which brings ``cocoex``);
without it metaopt works as before and only building a bbob problem says what to install.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from metaopt.core import ConfigError
from metaopt.problems.bbob import check_identity
from metaopt.registry import register_problem


@register_problem("bbob")
@dataclass
class Bbob:
    """bbob function ``function``, instance ``instance``, dimension ``dim`` (COCO's suite, through cocoex)."""

    function: int = 1
    instance: int = 1
    dim: int = 2

    def __post_init__(self) -> None:
        check_identity(self.function, self.instance, self.dim)

    def build(self) -> Any:
        try:
            import cocoex  # noqa: F401  (only to say what is missing; the problem imports it itself)
        except ImportError:
            raise ConfigError("problem=bbob needs COCO's cocoex: pip install 'metaopt[coco]' "
                              "(or coco-experiment)") from None
        from metaopt.problems.bbob import BbobFunction

        return BbobFunction(self.function, self.instance, self.dim)
