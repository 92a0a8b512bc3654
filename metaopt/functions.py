"""The benchmark functions of :mod:`metaopt.problems.functions` as problems ``problem=NAME`` (a built-in
plug-in: :data:`metaopt.registry.BUILTIN_PLUGINS`), each with the parameters of
:class:`~metaopt.problems.functions.FunctionOptions`: ``dim``, ``shifted``, ``rotated``, ``instance_seed``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from metaopt.problems.functions import FUNCTIONS, BenchmarkFunction, FunctionOptions
from metaopt.registry import register_problem


@dataclass(frozen=True)
class FunctionParameters(FunctionOptions):
    """A benchmark function's parameters; :attr:`function` names which one."""

    function: ClassVar[str] = ""

    def build(self) -> BenchmarkFunction:
        return BenchmarkFunction(self.function, self.dim, shifted=self.shifted, rotated=self.rotated,
                                 instance_seed=self.instance_seed)


def _parameters(name: str) -> type[FunctionParameters]:
    cls = type(f"{name.capitalize()}Parameters", (FunctionParameters,),
               {"function": name, "__module__": __name__,
                "__doc__": f"The benchmark function {name} (metaopt.problems.functions)."})
    return register_problem(name)(dataclass(frozen=True)(cls))


PARAMETERS = {name: _parameters(name) for name in FUNCTIONS}
