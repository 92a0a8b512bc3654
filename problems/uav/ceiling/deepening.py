"""The ceiling's search: layered passes with a growing deadline (iterative deepening) over UAV0's
controls, and the path read back from the last pass."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..mission import UavOnlinePathProblem
from .future import EnemyFuture, enemy_future
from .kernels import _expand_numba, _expand_numpy, _wrap_np
from .settings import CeilingResult, CeilingSettings


@dataclass
class _Pass:
    """One layered search up to a deadline (a step): what it kept and what it found."""

    deadline: int
    success: tuple[int, int] | None = None  # (layer, candidate index in the layer before)
    stop: str = "max_time"
    next_deadline: int = 2 ** 62  # the smallest deadline at which a child discarded as late is not
    parents: list[NDArray[np.int32]] = field(default_factory=list)
    controls: list[NDArray[np.integer]] = field(default_factory=list)
    states: list[int] = field(default_factory=lambda: [1])
    candidates: list[int] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=lambda: dict.fromkeys(
        ("rejected_threat", "rejected_airspace", "rejected_edge", "rejected_late", "merged", "truncated",
         "truncated_layers"), 0))
    last_prio: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))


def _run_pass(deadline: int, expand: Any, start: tuple[NDArray[np.float64], ...], args: dict[str, Any],
              st: CeilingSettings) -> _Pass:
    """Layer after layer from the start until a success, an empty layer or the deadline; ``args`` are the
    kernel's arguments after the deadline, in order."""
    p = _Pass(deadline)
    x, y, h = start
    nc = len(args["turns"])
    for s in range(deadline):
        p.candidates.append(len(x) * nc)
        idx, vals, counters, next_deadline, succ = expand(x, y, h, s, deadline, *args.values())
        for k, v in zip(("rejected_threat", "rejected_airspace", "rejected_edge", "rejected_late", "merged"),
                        counters, strict=True):
            p.counters[k] += int(v)
        p.next_deadline = min(p.next_deadline, int(next_deadline))
        if succ >= 0:
            p.success, p.stop = (s + 1, int(succ)), "found"
            return p
        if len(idx) == 0:
            p.stop = "exhausted"
            return p
        if len(idx) > st.max_states:
            keep = np.sort(np.argsort(vals[:, 3], kind="stable")[: st.max_states])
            p.counters["truncated"] += len(idx) - len(keep)
            p.counters["truncated_layers"] += 1
            idx, vals = idx[keep], vals[keep]
        # kept for every layer until the path is reconstructed: as small as they can be
        p.parents.append((idx // nc).astype(np.int32))
        p.controls.append((idx % nc).astype(np.int16 if nc < 2 ** 15 else np.int32))
        x, y, h, p.last_prio = (np.ascontiguousarray(vals[:, k]) for k in range(4))
        p.states.append(len(x))
    return p


def search(mission: UavOnlinePathProblem, scenario_seed: int = 0, settings: CeilingSettings | None = None,
           future: EnemyFuture | None = None) -> CeilingResult:
    """The earliest success the search finds for ``mission`` against the enemies of ``scenario_seed``,
    within the mission's ``max_time_s`` (see the package docstring for the search).

    ``future`` replaces the enemies' true motion (``scenario_seed`` is then unused): any motion of the
    mission's target and threats from the mission's start, for example a sampled one; the search then
    runs over its steps, at most the mission's. UAV0's start, speed, turn limit and missile range and the
    airspace come from ``mission`` in either case.

    The layered search runs in passes with a growing deadline (iterative deepening). A child that could
    not have the target in range by the deadline even flying straight at it, threats and turns ignored, is
    discarded (``rejected_late``): that bound is admissible, so a pass with deadline D finds what an
    unbounded search would find by D, while looking at far fewer states. The first deadline is the
    earliest step at which the start passes that bound (``lower_bound_s``: no flight at all succeeds
    earlier); each next one is the smallest at which a child the pass discarded as late passes it.
    """
    st = settings or CeilingSettings()
    t_start = time.perf_counter()
    sc = mission.scenario
    dt = float(sc.time_step_s)
    if future is None:
        future = enemy_future(mission, scenario_seed)
    elif future.n_threats != len(sc.threats) or not 1 <= future.steps <= int(round(mission.max_time_s / dt)):
        raise ValueError(f"future: {future.steps} steps of {future.n_threats} threats, expected 1 to "
                         f"{int(round(mission.max_time_s / dt))} steps of the mission's {len(sc.threats)}")
    steps = future.steps
    pieces, counts, target = future.pieces, future.counts, future.target_m  # target: (steps + 1, 2)
    pos0, _ = mission.initial_state()
    reach = max(sc.uav.radius_m - st.margin_m, 0.0)
    turns = st.turns_deg(mission.max_turn_deg)
    step_m = sc.uav.speed_m_s * dt
    h0 = float(sc.uav.heading_deg)
    cell_m = float(st.cell_m or 1.0)
    # cells are numbered from the corner of a box holding every reachable position
    bound_m = sc.half_width_m if st.stay_inside else max(abs(sc.uav.x_m), abs(sc.uav.y_m)) + step_m * steps
    cell_offset = int(math.ceil(bound_m / cell_m)) + 2
    if (2 * cell_offset + 1) ** 2 >= 2 ** 62:
        raise ValueError(f"cell_m={st.cell_m!r}: too small for this airspace (cells would overflow)")
    start = (np.array([sc.uav.x_m]), np.array([sc.uav.y_m]), np.array([h0]))
    args = dict(  # the kernels' arguments after (x, y, h, step, deadline), in their order
        cos_turn=np.array([math.cos(math.radians(t)) for t in turns]),
        sin_turn=np.array([math.sin(math.radians(t)) for t in turns]), turns=turns,
        step_m=step_m, dt=dt, pieces=pieces, counts=counts,
        r2=(np.array([a.radius_m for a in sc.threats], dtype=float) + st.margin_m) ** 2,
        half_w=float(sc.half_width_m), inside=bool(st.stay_inside), target=target, reach=reach,
        edge=sc.uav.radius_m + st.margin_m, cell_m=cell_m, cell_offset=cell_offset,
        cells_per_axis=2 * cell_offset + 1, hcell=st.heading_cell, h0=h0, merge=st.cell_m is not None)
    expand = _expand_numba if st.kernel == "numba" else _expand_numpy

    gap = np.hypot(*(target - pos0[0]).T) - step_m * np.arange(steps + 1)
    reachable = np.flatnonzero(gap <= reach)  # with the margin: the search's own bound
    possible = np.flatnonzero(gap <= sc.uav.radius_m)  # without: what any flight could do
    passes: list[_Pass] = []
    if len(reachable) and reachable[0] == 0:
        passes.append(_Pass(0, success=(0, -1), stop="found"))
    elif len(reachable):
        deadline = int(reachable[0])
        while True:
            passes.append(_run_pass(deadline, expand, start, args, st))
            # Iterative deepening on the deadline (as IDA* does on its cost bound): the next pass's
            # deadline is the smallest one that lets any discarded child back in; when none does before
            # max_time_s, no later pass could find more.
            if passes[-1].success is not None or passes[-1].next_deadline > steps:
                break
            deadline = passes[-1].next_deadline
    else:  # out of reach by max_time_s even flying straight at it: nothing to search
        passes.append(_Pass(0, stop="max_time"))
    final = passes[-1]
    stop = final.stop
    if stop == "exhausted" and final.counters["rejected_late"]:
        stop = "max_time"  # children could only have succeeded after max_time_s
    if final.success is not None:
        layer, cand = final.success
        chain = [] if layer == 0 else [int(cand % len(turns))]
        state = -1 if layer == 0 else int(cand // len(turns))
        last = layer - 1
    else:
        last = len(final.parents)
        state = int(np.argmin(final.last_prio)) if last > 0 else 0
        chain = []
    for layer_i in range(last, 0, -1):  # walk back to the start
        chain.append(int(final.controls[layer_i - 1][state]))
        state = int(final.parents[layer_i - 1][state])
    chain.reverse()
    # the same arithmetic, in the same order, as the kernels'
    headings = np.empty(len(chain))
    path = np.empty((len(chain) + 1, 2))
    path[0] = pos0[0]
    heading = h0
    ct, sn = args["cos_turn"], args["sin_turn"]
    for k, c in enumerate(chain):
        ch, sh = math.cos(heading * (math.pi / 180.0)), math.sin(heading * (math.pi / 180.0))
        path[k + 1] = (path[k, 0] + step_m * (ch * ct[c] - sh * sn[c]),
                       path[k, 1] + step_m * (sh * ct[c] + ch * sn[c]))
        heading = float(_wrap_np(np.array(heading + turns[c])))
        headings[k] = heading
    found = final.success is not None
    totals = {k: sum(p.counters[k] for p in passes) for k in final.counters}
    return CeilingResult(
        found=found, time_s=float(final.success[0] * dt) if final.success is not None else None,
        headings_deg=headings, path_m=path, stop_reason=stop,
        states_per_layer=np.array(final.states, dtype=np.int64),
        candidates_per_layer=np.array(final.candidates, dtype=np.int64),
        passes=[{"deadline_s": p.deadline * dt, "result": p.stop, "layers": len(p.candidates),
                 "states_explored": int(sum(p.states)), "candidates": int(sum(p.candidates))}
                for p in passes],
        **totals, search_seconds=time.perf_counter() - t_start, settings=st,
        lower_bound_s=float(possible[0] * dt) if len(possible) else None, turns_deg=turns,
    )
