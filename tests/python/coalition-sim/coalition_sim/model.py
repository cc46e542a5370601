"""The robots' physical model: motion and battery drain.

Motion: an assigned robot drives in a straight line to its task's target at
its `speed` (m/s, from its capabilities); it is there when the remaining
distance is below one step. An idle robot stays where it is.

Battery (fraction 0..1, as `RobotBattery.percentage`): over a step of `dt`
simulated seconds in which the robot drove `d` metres,

    battery -= per_metre * d + per_second_<state> * dt

with `<state>` one of `moving`, `working` (at the target, its sub-task's team
complete), `waiting` (at the target, team incomplete) and `idle`. The default
rates: 1e-4 per metre (1 km costs 10 %), 2e-4 per second moving, 3e-4 per
second working, 2e-5 per second waiting or idle. A robot whose battery reaches
0 is stranded: it stops, and if it belongs to a task the simulator reports the
task FAILED naming it (the node then repairs the coalition).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Tuple


@dataclass
class BatteryModel:
    per_metre: float = 1e-4
    per_second_moving: float = 2e-4
    per_second_working: float = 3e-4
    per_second_waiting: float = 2e-5
    per_second_idle: float = 2e-5

    @staticmethod
    def from_dict(d: dict) -> "BatteryModel":
        fields = BatteryModel.__dataclass_fields__
        unknown = sorted(set(d) - set(fields))
        if unknown:
            raise ValueError(f"sim.battery: unknown field(s) {unknown} (known: {sorted(fields)})")
        out = BatteryModel(**{k: float(v) for k, v in d.items()})
        for k in fields:
            v = getattr(out, k)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"sim.battery.{k}: must be a finite number >= 0, got {v}")
        return out

    def drain(self, state: str, metres: float, dt: float) -> float:
        """Battery used in one step."""
        rate = getattr(self, f"per_second_{state}")
        return self.per_metre * metres + rate * dt


def step_towards(position: Sequence[float], target: Sequence[float], speed: float,
                 dt: float) -> Tuple[list, float, bool]:
    """(new position, metres driven, arrived) after driving `dt` seconds at
    `speed` towards `target`."""
    remaining = math.dist(position, target)
    reach = speed * dt
    if remaining <= reach:
        return [float(v) for v in target], remaining, True
    f = reach / remaining
    return [p + (t - p) * f for p, t in zip(position, target)], reach, False
