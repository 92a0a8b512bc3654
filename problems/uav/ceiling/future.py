"""The enemies' future as the ceiling's search reads it: the target's position at every step and each
threat's track within every step, as arrays.

The search does not care where that future comes from: :func:`enemy_future` draws the true one of a
scenario seed (:meth:`UavOnlinePathProblem.enemy_future`); :meth:`EnemyFuture.from_tracks` takes any other
motion in the same form, for example a sampled one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..mission import UavOnlinePathProblem
from ..simulation import Track


@dataclass(frozen=True)
class EnemyFuture:
    """The target and the threats over ``steps`` time steps from the start of a search.

    pieces : ``(steps, threats, most pieces, 6)``; for step s, threat j and piece k, the piece spans
        ``[t0, t1]`` seconds into the step and the threat is at ``(qx, qy) + (vx, vy) (tau - t0)`` on it:
        ``(t0, t1, qx, qy, vx, vy)`` in seconds, metres and metres per second. Pieces past
        ``counts[s, j]`` are unused.
    counts : ``(steps, threats)`` pieces in use.
    target_m : ``(steps + 1, 2)`` the target's position at each whole step, the start first, metres.
    """

    pieces: NDArray[np.float64]
    counts: NDArray[np.int64]
    target_m: NDArray[np.float64]

    @property
    def steps(self) -> int:
        return len(self.counts)

    @property
    def n_threats(self) -> int:
        return self.counts.shape[1]

    @classmethod
    def from_tracks(cls, tracks: list[list[Track]]) -> EnemyFuture:
        """From one list per step of :class:`Track` objects, target first, then the threats, each
        spanning that step from 0 (the form :meth:`UavOnlinePathProblem.enemy_future` returns)."""
        if not tracks or not tracks[0]:
            raise ValueError("tracks: at least one step holding the target's track is needed")
        pieces, counts = _threat_pieces(tracks, len(tracks[0]) - 1)
        target = np.vstack([tracks[0][0].points_m[0], [step[0].points_m[-1] for step in tracks]])
        return cls(pieces, counts, target)


def enemy_future(mission: UavOnlinePathProblem, scenario_seed: int = 0) -> EnemyFuture:
    """The true future of ``scenario_seed`` over the mission's ``max_time_s`` (the enemies ignore UAV0)."""
    dt = float(mission.scenario.time_step_s)
    steps = int(round(mission.max_time_s / dt))
    return EnemyFuture.from_tracks(mission.enemy_future(scenario_seed, steps * dt))


def _threat_pieces(future: list[list[Any]], n_threats: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """``(steps, threats, most pieces, 6)`` pieces ``(t0, t1, qx, qy, vx, vy)`` and ``(steps, threats)``
    their counts, from :meth:`UavOnlinePathProblem.enemy_future` (target first, then the threats)."""
    steps = len(future)
    most = max((len(track.times_s) - 1 for tracks in future for track in tracks[1:]), default=1)
    pieces = np.zeros((steps, n_threats, max(most, 1), 6))
    counts = np.zeros((steps, n_threats), dtype=np.int64)
    for s, tracks in enumerate(future):
        for j, track in enumerate(tracks[1:]):
            k = 0
            for a in range(len(track.times_s) - 1):
                t0, t1 = float(track.times_s[a]), float(track.times_s[a + 1])
                if t1 <= t0:
                    continue  # a zero-length piece: its point is the next piece's start
                v = (track.points_m[a + 1] - track.points_m[a]) / (t1 - t0)
                pieces[s, j, k] = (t0, t1, track.points_m[a, 0], track.points_m[a, 1], v[0], v[1])
                k += 1
            counts[s, j] = k
    return pieces, counts
