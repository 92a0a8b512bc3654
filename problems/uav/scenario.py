"""Aircraft and airspace of a mission (docs/problem.md sections 1 and 2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Aircraft:
    """A point-mass aircraft at constant speed.

    ``heading_deg`` is the track angle counter-clockwise from +x. ``radius_m`` is the missile range:
    for a threat, the radius of its threat disk; for UAV0, the range at which the target counts as hit.
    """

    name: str
    x_m: float
    y_m: float
    heading_deg: float
    speed_m_s: float
    radius_m: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"aircraft name={self.name!r}: must be a non-empty string")
        for key in ("x_m", "y_m", "heading_deg", "speed_m_s", "radius_m"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{self.name}: {key}={value!r}: must be a finite number")
            object.__setattr__(self, key, float(value))
        if self.speed_m_s < 0:
            raise ValueError(f"{self.name}: speed_m_s={self.speed_m_s}: must be >= 0")
        if self.radius_m <= 0:
            raise ValueError(f"{self.name}: radius_m={self.radius_m}: must be > 0")


@dataclass(frozen=True)
class Scenario:
    """UAV0, the target and the threats, in a square airspace ``[-half_width_m, half_width_m]^2``.

    Enemies (target and threats) turn by a uniform draw from ``[-max_yaw_change_deg, +max_yaw_change_deg]``
    every ``turn_interval_s`` seconds and reflect at the border.
    """

    uav: Aircraft
    target: Aircraft
    threats: tuple[Aircraft, ...]
    half_width_m: float = 10_000.0
    turn_interval_s: float = 10.0
    max_yaw_change_deg: float = 30.0
    time_step_s: float = 1.0
    notes: dict[str, str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not all(isinstance(a, Aircraft) for a in (self.uav, self.target, *self.threats)):
            raise ValueError("uav, target and every threat must be Aircraft")
        for key, low, high in (("half_width_m", 0.0, math.inf), ("turn_interval_s", 0.0, math.inf),
                               ("max_yaw_change_deg", -1e-300, 180.0), ("time_step_s", 0.0, math.inf)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not low < value <= high:
                raise ValueError(f"{key}={value!r}: must be a finite number in ({max(low, 0.0):g}, {high:g}]"
                                 if key != "max_yaw_change_deg" else
                                 f"{key}={value!r}: must be a number in [0, 180]")
        steps = self.turn_interval_s / self.time_step_s
        if abs(steps - round(steps)) > 1e-9:
            raise ValueError(f"turn_interval_s={self.turn_interval_s}: must be a multiple of time_step_s="
                             f"{self.time_step_s}")
        if self.uav.speed_m_s <= 0:
            raise ValueError(f"{self.uav.name}: speed_m_s={self.uav.speed_m_s}: UAV0 must move (> 0)")
        for a in (self.uav, self.target, *self.threats):
            if abs(a.x_m) > self.half_width_m or abs(a.y_m) > self.half_width_m:
                raise ValueError(f"{a.name} starts outside the airspace at ({a.x_m}, {a.y_m})")
        names = [a.name for a in (self.uav, self.target, *self.threats)]
        if len(set(names)) != len(names):
            raise ValueError(f"aircraft names must be distinct, got {names}")

    @property
    def aircraft(self) -> tuple[Aircraft, ...]:
        """UAV0, the target, then the threats: the order of every per-aircraft array."""
        return (self.uav, self.target, *self.threats)

    @classmethod
    def paper(cls) -> Scenario:
        """The paper's mission at t = 0 (docs/problem.md section 1)."""
        return cls(
            uav=Aircraft("uav0", -9000.0, -9000.0, 45.0, 200.0, 5000.0),
            target=Aircraft("target", 9000.0, 9000.0, 225.0, 400.0, 4000.0),
            threats=(
                Aircraft("threat1", -7000.0, 7000.0, 225.0, 200.0, 3000.0),
                Aircraft("threat2", 0.0, 0.0, 225.0, 200.0, 3000.0),
                Aircraft("threat3", 7000.0, -7000.0, 225.0, 200.0, 3000.0),
            ),
        )
