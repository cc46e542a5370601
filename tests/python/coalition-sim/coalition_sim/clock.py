"""Simulated time: wall time multiplied by a speed factor.

Every time in a scenario (request times, work durations, expectations, the
report) is simulated seconds since the start of play. At speed K one wall
second is K simulated seconds; the node's own clocks (staleness, status
period) are given wall values divided by K (see `Simulation.node_args`).
"""

from __future__ import annotations

import threading
import time


class SimClock:
    """Simulated seconds since `start()`, at `speed` times wall time."""

    def __init__(self, speed: float = 1.0):
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.speed = float(speed)
        self._t0 = time.monotonic()

    def start(self) -> None:
        """Simulated time 0 is now."""
        self._t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    def at_monotonic(self, t: float) -> float:
        """The simulated time of a time.monotonic() reading (message arrivals)."""
        return (t - self._t0) * self.speed

    def wall(self, sim_seconds: float) -> float:
        """Wall seconds of a simulated duration."""
        return sim_seconds / self.speed

    def sleep_until(self, sim_t: float, stop: threading.Event) -> bool:
        """Sleep until simulated time `sim_t`; False if `stop` was set first."""
        delay = self.wall(sim_t - self.now())
        if delay <= 0:
            return not stop.is_set()
        return not stop.wait(delay)
