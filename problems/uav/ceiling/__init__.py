"""The clairvoyant ceiling: the earliest success a mission allows, found by a search that knows the future.

The enemies do not react to UAV0, so a scenario seed fixes their whole motion
(:meth:`UavOnlinePathProblem.enemy_future`). UAV0 flies at constant speed; each time step (1 s) it flies
straight at one heading, and its heading changes by at most the turn limit from one step to the next
(exactly how the simulator flies it, see :mod:`metaopt.problems.uav.guidance`). :func:`search` explores those
controls in a time-expanded graph, one layer per step:

- a state is UAV0's position and heading at a whole step; its children turn by each heading change of
  ``{-limit, ..., -turn_step, 0, +turn_step, ..., +limit}`` and fly one straight leg;
- a child is discarded when its leg comes within a threat's radius (plus ``margin_m``) of that threat's
  track during the step (closed form, piece by piece between the threat's reflections, as
  :func:`metaopt.problems.uav.simulation.closest_approach` does), or, with ``stay_inside``, when it ends
  outside the airspace (the square is convex, so the whole leg is then inside), or ends within ``margin_m`` of
  the missile range circle around the target (rounding would decide whether the replay succeeds there);
- children that fall in the same cell of ``cell_m`` x ``cell_m`` x ``heading_cell_deg`` are merged: the
  one nearest the target at that step is kept (ties: the first in a fixed order), so a layer holds at
  most one state per cell; ``cell_m=None`` merges nothing (an exhaustive search of the control set);
- a layer holding more than ``max_states`` states keeps the ``max_states`` nearest the target (a beam);
- the search stops at the first layer with a state within UAV0's missile range of the target (minus
  ``margin_m``) at that step, and reconstructs the headings back to the start;
- it runs in passes with a growing deadline (iterative deepening): a pass discards the children that
  could not have the target in range by its deadline even flying straight at it (an admissible bound,
  so nothing that could succeed by the deadline is lost), see :func:`search`.

One layer is one call of a compiled kernel (:func:`_expand_numba`); :func:`_expand_numpy` is its
vectorised twin, with the same results, kept as the reference. No file is read or written here.

Without merging and below the beam cap the search is exhaustive over the control set, so the layer it
stops at is the earliest success any sequence of those controls achieves. With merging it is a search, not
a proof: a seed it cannot win is *not found*, never *impossible*.

:func:`replay` flies the path found through :meth:`UavOnlinePathProblem.fly_path` (the simulator that
flies the planners) and :func:`ceiling` does both and refuses (:class:`CeilingReplayError`) a replay that
disagrees with the search: the replayed result is the one to report.

The search reads the enemies' motion as an :class:`EnemyFuture`; :func:`search` draws the true one of the
scenario seed unless it is given another (for example a sampled future).

One module per job: :mod:`.settings` (settings, result, replay error), :mod:`.future` (the enemies'
motion as arrays), :mod:`.kernels` (one layer, compiled and numpy), :mod:`.deepening` (passes, iterative
deepening, the path read back), :mod:`.audit` (replay, check, :func:`ceiling`).
"""

from .audit import ceiling, check_replay, replay
from .deepening import search
from .future import EnemyFuture, enemy_future
from .future import _threat_pieces as _threat_pieces
from .kernels import _expand_numba as _expand_numba
from .kernels import _expand_numpy as _expand_numpy
from .kernels import _leg_clear as _leg_clear
from .settings import KERNELS, STOP_REASONS, CeilingReplayError, CeilingResult, CeilingSettings

__all__ = [
    "KERNELS",
    "STOP_REASONS",
    "CeilingReplayError",
    "CeilingResult",
    "CeilingSettings",
    "EnemyFuture",
    "ceiling",
    "check_replay",
    "enemy_future",
    "replay",
    "search",
]
