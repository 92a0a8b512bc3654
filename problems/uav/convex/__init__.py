"""A convex reference for one plan of the equal-step encoding (issue 5; the maths is in docs/convex.md).

For a plan, :class:`ConvexReference` returns a **certified lower bound** on the best objective of any truly
feasible path and a **truly feasible path** (an upper bound), both from second-order cone programs solved
with Clarabel through cvxpy.

The structure it exploits: in the plan frame the stations x'_k are fixed, so every path is the graph of a
piecewise linear function y'(x') and its homotopy class is the side (above, below) on which it passes each
threat disk that it can reach. With the side fixed, "the segment avoids the disk" is convex in y'; the
segment lengths are second-order cones in the slopes u_i = (y'_i - y'_{i-1}) / dx; the turns and the
threat term are not convex but have convex bounds:

- **restriction** (inner approximation, one SOCP per class): clearance by linear constraints against
  tangent lines of the circle (so the segment stays strictly outside the disk), turn limit by
  ``|u_{i+1} - u_i| <= limit`` (since ``|atan a - atan b| <= |a - b|``) or, where that is too tight, by
  tangents of the limit's boundary curves, start heading exactly (linear in u_1). Every solution is truly
  feasible; its true cost is computed by the problem's own evaluation. A few sequential convex steps
  (turn cost and threat term linearised, turn-limit tangents and clearance tangents moved to the current
  path, trust region, every iterate inside a restriction) improve the best one.
- **relaxation** (outer approximation, one SOCP per class): clearance only at sample abscissae, turn cost
  and limit by ``|a - b| / (1 + U^2) <= |atan a - atan b|`` with slope bounds U that every path cheaper
  than the upper bound obeys, threat term by affine minorants of ``r / |Q - c|`` at points Q of each
  segment (``d <= |Q - c|``). Its optimum never exceeds the true cost of a path of the class, so the
  minimum over classes is a lower bound on the plan's optimum.

Every class shares one compiled parametric problem per ``(n_points, threats, settings)`` (DPP), whose
parameters are rewritten for the restriction, the relaxation and the sequential steps of every class at
every replan: nothing is recompiled during a mission.

What is bounded is ``problem.evaluate(...).objective`` over the feasible set (it equals the paper's cost
there when the problem's options are the defaults); every objective variant of :class:`EqualStepProblem`
(``yaw_unit``, ``normalized``, non-negative ``weights``, ``start_heading_constraint``) is supported.
``max_turn_deg >= 90`` and negative weights are not (``ValueError`` with a one-line message).

One module per job:

- :mod:`.plan`: the plan in the programs' frame and units, and the regions every cheap path stays in;
- :mod:`.family`: the compiled parametric SOCP shared by every class and role (cvxpy loads here);
- :mod:`.cuts`: the rows each role writes into it (clearance, minorants, slope bounds, turn tangents);
- :mod:`.search`: the search over classes of one solve (restrictions, sequential steps, relaxations);
- :mod:`.settings`: how thorough a solve is;
- :mod:`.report`, :mod:`.reference`: what a solve returns, and the public entry points.
"""

from importlib import import_module
from typing import Any

from .settings import ConvexSettings

# Everything that needs cvxpy loads on first use (cvxpy takes about a second to import), so that the
# settings, and the optimizer that declares them, cost nothing until a plan is solved.
_LAZY = {"ConvexReference": ".reference", "lower_bound_reference": ".reference",
         "relaxation_at": ".reference", "STATUS_CODES": ".report", "ClassResult": ".report",
         "ConvexReport": ".report", "EvaluateFn": ".report", "_FAMILIES": ".family", "_family": ".family"}

__all__ = [
    "STATUS_CODES",
    "ClassResult",
    "ConvexReference",
    "ConvexReport",
    "ConvexSettings",
    "EvaluateFn",
    "lower_bound_reference",
    "relaxation_at",
]


def __getattr__(name: str) -> Any:
    if name == "cp":  # the tests reach the solver through this package
        return import_module("cvxpy")
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
