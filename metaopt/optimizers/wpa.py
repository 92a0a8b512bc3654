"""Wolf Pack Algorithm (WPA) as the paper's section 4.1 describes it, resolved by docs/problem.md section 7.

One iteration, top to bottom, in the order of the paper:

1. draw the number of scouts n_s and of renewed wolves R;
2. wandering (eq. 12): the best n_s wolves other than the head probe h directions per round;
3. summoning (eq. 13): the other wolves run towards the head; whoever beats it becomes the head;
4. besieging (eq. 15): every wolf but the head tries a random move scaled by its distance to the head;
5. renewal: the R worst wolves are replaced by random ones.

Step sizes follow eq. 16. The two IWPA phase factors (eqs. 17 and 18) are flags here, off for WPA, so that
:mod:`metaopt.optimizers.iwpa` is this file with two switches on and an ablation is a config change.
The odour of the paper is maximised; we minimise its negative under the shared constraint rule, so
"beats" below always means :meth:`~metaopt.constraints.Ranking.better`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from metaopt.core import Evaluator, Optimizer, check_bool, check_choice, check_number
from metaopt.problems import numerics
from metaopt.registry import register

DIRECTION_MODES = ("paper", "random")
DIRECTION_PHASE_FORMS = ("scaled", "alone")


@functools.cache
def _wander_coefficients(h: int) -> NDArray[np.float64]:
    """sin(2 pi k / h) for k = 1..h (eq. 12's directions), the same bits on every CPU (libm's sin is not),
    computed once per h."""
    coef = numerics.cos_sin(2.0 * np.pi * np.arange(1, h + 1) / h)[1]
    coef.flags.writeable = False
    return coef


@register("wpa")
@dataclass(kw_only=True)
class WPA(Optimizer):
    """Wolf Pack Algorithm. Defaults are the paper's Table 1.

    Parameters
    ----------
    pack_size : n, the number of wolves.
    scout_factor : alpha; n_s is drawn from the integers in [n/(alpha+1), n/alpha].
    wander_directions : h, the directions a scout probes per wandering round.
    max_wander : W_T_max, the most wandering rounds per iteration.
    distance_factor : omega of eq. 14 (d_near); with the paper's 0.01 every fierce wolf runs one step.
    step_factor : C of eq. 16.
    renewal_factor : beta; R is drawn from the integers in [n/(2 beta), n/beta].
    max_iterations : k_max, the number of iterations (also the k_max of the IWPA phase factors).
    max_summons : restarts of summoning per iteration when a fierce wolf becomes the head.
    max_run_steps : most running steps of one summoning.
    direction_mode : ``paper`` (eq. 12: every coordinate moves by the same scalar, so all h directions
        lie on one line) or ``random`` (a fresh random unit direction per move).
    step_phase : IWPA's eq. 17, divide every step by e^(k/k_max).
    direction_phase : IWPA's eq. 18, vary the number of directions with k.
    direction_phase_form : ``scaled``, h' = h * ceil(ln(k_max/k + 1)), or ``alone``,
        h' = ceil(ln(k_max/k + 1)) (the other reading of the paper's sentence).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5).
    """

    pack_size: int = 100
    scout_factor: float = 4.0
    wander_directions: int = 10
    max_wander: int = 30
    distance_factor: float = 0.01
    step_factor: float = 100.0
    renewal_factor: float = 6.0
    max_iterations: int = 200
    max_summons: int = 10
    max_run_steps: int = 50
    direction_mode: str = "paper"
    step_phase: bool = False
    direction_phase: bool = False
    direction_phase_form: str = "scaled"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("pack_size", self.pack_size, 3, integer=True)
        for name in ("scout_factor", "distance_factor", "step_factor", "renewal_factor"):
            check_number(name, getattr(self, name), 0, low_open=True)
        check_number("wander_directions", self.wander_directions, 1, integer=True)
        check_number("max_wander", self.max_wander, 0, integer=True)
        check_number("max_iterations", self.max_iterations, 1, integer=True)
        check_number("max_summons", self.max_summons, 0, integer=True)
        check_number("max_run_steps", self.max_run_steps, 1, integer=True)
        check_choice("direction_mode", self.direction_mode, DIRECTION_MODES)
        check_bool("step_phase", self.step_phase)
        check_bool("direction_phase", self.direction_phase)
        check_choice("direction_phase_form", self.direction_phase_form, DIRECTION_PHASE_FORMS)

    # --- the parameters of iteration k -------------------------------------------------------------

    def step_sizes(self, span: NDArray[np.float64], k: int) -> tuple[NDArray, NDArray, NDArray]:
        """Wandering, running and besieging steps per dimension (eq. 16, or eq. 17 with step_phase)."""
        divisor = self.step_factor * (math.exp(k / self.max_iterations) if self.step_phase else 1.0)
        step_a = span / divisor
        return step_a, 2.0 * step_a, step_a / 2.0

    def directions(self, k: int) -> int:
        """Wandering directions h' at iteration k (k counted from 1)."""
        if not self.direction_phase:
            return self.wander_directions
        factor = math.ceil(math.log(self.max_iterations / k + 1.0))
        return factor * self.wander_directions if self.direction_phase_form == "scaled" else factor

    def _draw_counts(self, rng: np.random.Generator) -> tuple[int, int]:
        n = self.pack_size
        lo, hi = math.ceil(n / (self.scout_factor + 1)), math.floor(n / self.scout_factor)
        n_scouts = int(rng.integers(min(lo, hi), max(lo, hi) + 1))
        lo, hi = math.ceil(n / (2 * self.renewal_factor)), math.floor(n / self.renewal_factor)
        n_renew = int(rng.integers(min(lo, hi), max(lo, hi) + 1))
        return min(n_scouts, n - 1), min(n_renew, n - 1)

    # --- the algorithm ------------------------------------------------------------------------------

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        rank = ev.ranking
        span = ev.upper - ev.lower
        d_near = span.sum() / (ev.dim * self.distance_factor)  # eq. 14

        X = ev.initial(rng, self.pack_size)
        f, v = ev(X)
        pack = _Pack(X, f, v, rank.best(f, v))
        ev.record()

        for k in range(1, self.max_iterations + 1):
            n_scouts, n_renew = self._draw_counts(rng)
            step_a, step_b, step_c = self.step_sizes(span, k)
            scouts = self._wander(ev, rng, pack, n_scouts, step_a, self.directions(k))
            self._summon(ev, pack, scouts, step_b, d_near)
            self._besiege(ev, rng, pack, step_c)
            self._renew(ev, rng, pack, n_renew)
            ev.end_iteration()

    def _wander(
        self, ev: Evaluator, rng: np.random.Generator, pack: _Pack, n_scouts: int,
        step_a: NDArray[np.float64], h: int,
    ) -> NDArray[np.intp]:
        """Eq. 12 in synchronous rounds; returns the scouts' indices (they do not run when summoned)."""
        rank = ev.ranking
        order = rank.order(pack.f, pack.v)
        scouts = order[order != pack.lead][:n_scouts]
        active = scouts.copy()
        coef = _wander_coefficients(h)  # (h,)
        for _ in range(self.max_wander):
            if active.size == 0:
                break
            base = pack.X[active]  # (A, D)
            if self.direction_mode == "paper":
                moves = base[:, None, :] + coef[None, :, None] * step_a
            else:
                u = rng.standard_normal((active.size, h, ev.dim))
                u /= np.linalg.norm(u, axis=2, keepdims=True)
                moves = base[:, None, :] + u * step_a
            moves = ev.clip(moves.reshape(-1, ev.dim)).reshape(active.size, h, ev.dim)
            fm, vm = ev(moves.reshape(-1, ev.dim))
            fm, vm = fm.reshape(active.size, h), vm.reshape(active.size, h)
            pick = rank.best_per_row(fm, vm)
            rows = np.arange(active.size)
            cf, cv = fm[rows, pick], vm[rows, pick]
            improved = rank.better(cf, cv, pack.f[active], pack.v[active])
            moved = active[improved]
            pack.X[moved] = moves[rows[improved], pick[improved]]
            pack.f[moved], pack.v[moved] = cf[improved], cv[improved]
            beats = rank.better(pack.f[moved], pack.v[moved], pack.f[pack.lead], pack.v[pack.lead])
            if beats.any():
                winners = moved[beats]
                pack.lead = int(winners[rank.best(pack.f[winners], pack.v[winners])])
                break
            # With eq. 12's fixed moves a scout that did not improve would repeat the same round.
            active = moved if self.direction_mode == "paper" else active
        return scouts

    def _summon(
        self, ev: Evaluator, pack: _Pack, scouts: NDArray[np.intp], step_b: NDArray[np.float64],
        d_near: float,
    ) -> None:
        """Eq. 13: fierce wolves run towards the head; a wolf that beats it becomes the head."""
        rank = ev.ranking
        is_scout = np.zeros(len(pack.f), dtype=bool)
        is_scout[scouts] = True

        def fierce() -> NDArray[np.intp]:
            mask = ~is_scout
            mask[pack.lead] = False
            return np.flatnonzero(mask)

        running, steps, restarts = fierce(), 0, 0
        while running.size and steps < self.max_run_steps:
            g = pack.X[pack.lead]
            moved = ev.clip(pack.X[running] + step_b * np.sign(g - pack.X[running]))
            pack.X[running] = moved
            pack.f[running], pack.v[running] = ev(moved)
            steps += 1
            beats = rank.better(pack.f[running], pack.v[running], pack.f[pack.lead], pack.v[pack.lead])
            if beats.any():
                winners = running[beats]
                pack.lead = int(winners[rank.best(pack.f[winners], pack.v[winners])])
                if restarts < self.max_summons:
                    restarts += 1
                    running, steps = fierce(), 0
                    continue
                running = running[running != pack.lead]
            dist = np.abs(pack.X[running] - pack.X[pack.lead]).sum(axis=1)  # Manhattan, as the paper
            running = running[dist >= d_near]

    def _besiege(
        self, ev: Evaluator, rng: np.random.Generator, pack: _Pack, step_c: NDArray[np.float64]
    ) -> None:
        """Eq. 15 for every wolf but the head, kept only where it improves (greedy)."""
        rank = ev.ranking
        others = np.flatnonzero(np.arange(len(pack.f)) != pack.lead)
        g = pack.X[pack.lead]
        lam = rng.uniform(-1.0, 1.0, (others.size, ev.dim))
        trial = ev.clip(pack.X[others] + lam * step_c * np.abs(g - pack.X[others]))
        ft, vt = ev(trial)
        keep = rank.better(ft, vt, pack.f[others], pack.v[others])
        idx = others[keep]
        pack.X[idx], pack.f[idx], pack.v[idx] = trial[keep], ft[keep], vt[keep]
        pack.lead = rank.best(pack.f, pack.v)

    def _renew(self, ev: Evaluator, rng: np.random.Generator, pack: _Pack, n_renew: int) -> None:
        """Survival of the strongest: the R worst wolves are replaced by uniform random wolves."""
        rank = ev.ranking
        order = rank.order(pack.f, pack.v)
        worst = order[order != pack.lead][::-1][:n_renew]
        pack.X[worst] = ev.uniform(rng, worst.size)
        pack.f[worst], pack.v[worst] = ev(pack.X[worst])
        pack.lead = rank.best(pack.f, pack.v)


class _Pack:
    """Positions ``X`` (n, D), objective ``f`` and violation ``v`` (n,), and the head's index."""

    def __init__(self, X: NDArray, f: NDArray, v: NDArray, lead: int) -> None:
        self.X, self.f, self.v, self.lead = X, f.copy(), v.copy(), int(lead)

