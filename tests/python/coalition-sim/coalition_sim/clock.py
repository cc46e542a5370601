"""Simulated time: wall time multiplied by a speed factor, held while an
answer is owed past its deadline.

Every time in a scenario (request times, work durations, expectations, the
report) is simulated seconds since the start of play. At speed K one wall
second is K simulated seconds; the node's own clocks (staleness, status
period) are given wall values divided by K (see `Simulation.node_args`).

A hold (`hold(key, t)`) is a simulated time the clock does not pass while the
hold lasts: a request whose answer is expected within N simulated seconds
holds the clock at its request time + N until the answer arrives
(`release(key)`). So an expectation "assigned within N s" means "assigned
before the world moved N simulated seconds on": on a slow machine the world
waits for the node instead of the expectation failing, and the time it waited
is reported. A hold that lasts `max_hold_wall` wall seconds is dropped (the
node did not answer; the world goes on and the expectation fails).
"""

from __future__ import annotations

import threading
import time
from typing import Callable, Dict, List, Optional, Tuple

MAX_HOLD_WALL_S = 60.0


class SimClock:
    """Simulated seconds since `start()`, at `speed` times wall time, standing
    still at a held time (module docs)."""

    def __init__(self, speed: float = 1.0, max_hold_wall: float = MAX_HOLD_WALL_S,
                 monotonic: Callable[[], float] = time.monotonic):
        """`monotonic`: the wall clock read (injectable for tests)."""
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.speed = float(speed)
        self.max_hold_wall = float(max_hold_wall)
        self._monotonic = monotonic
        self._lock = threading.Lock()
        self._t0 = monotonic()
        self._holds: Dict[str, float] = {}
        self._pauses: List[Tuple[float, float]] = []  # (start, end) monotonic, closed
        self._frozen: Optional[Tuple[float, str, float]] = None  # (monotonic it stopped, key, held time)

    def start(self) -> None:
        """Simulated time 0 is now."""
        with self._lock:
            self._t0 = self._monotonic()
            self._holds.clear()
            self._pauses.clear()
            self._frozen = None

    def _paused(self, mono: float) -> float:
        """Wall seconds the clock stood still before `mono`."""
        spent = sum(min(end, mono) - start for start, end in self._pauses if start < mono)
        if self._frozen is not None and mono > self._frozen[0]:
            spent += mono - self._frozen[0]
        return spent

    def _sim(self, mono: float) -> float:
        if self._frozen is not None and mono >= self._frozen[0]:
            return self._frozen[2]
        return (mono - self._t0 - self._paused(mono)) * self.speed

    def _update(self, mono: float) -> None:
        """Stop at the earliest hold once it is reached (at the moment it was
        reached); drop a hold that outlasted `max_hold_wall`."""
        if self._frozen is not None:
            if mono - self._frozen[0] > self.max_hold_wall:
                self._end_hold(self._frozen[1], mono)
            return
        if not self._holds:
            return
        key, at = min(self._holds.items(), key=lambda kv: kv[1])
        if self._sim(mono) >= at:
            closed = sum(end - start for start, end in self._pauses)
            self._frozen = (self._t0 + closed + at / self.speed, key, at)

    def _end_hold(self, key: str, mono: float) -> float:
        self._holds.pop(key, None)
        if self._frozen is None or self._frozen[1] != key:
            return 0.0
        start = self._frozen[0]
        self._pauses.append((start, mono))
        self._frozen = None
        return mono - start

    def now(self) -> float:
        with self._lock:
            mono = self._monotonic()
            self._update(mono)
            return self._sim(mono)

    def at_monotonic(self, t: float) -> float:
        """The simulated time of a time.monotonic() reading (message arrivals)."""
        with self._lock:
            self._update(self._monotonic())
            return self._sim(t)

    def hold(self, key: str, sim_t: float) -> None:
        """Do not pass simulated time `sim_t` until `release(key)`."""
        with self._lock:
            self._holds[key] = float(sim_t)

    def release(self, key: str) -> float:
        """End hold `key`; the wall seconds the clock stood still for it."""
        with self._lock:
            mono = self._monotonic()
            self._update(mono)
            return self._end_hold(key, mono)

    def wall(self, sim_seconds: float) -> float:
        """Wall seconds of a simulated duration."""
        return sim_seconds / self.speed

    def sleep_until(self, sim_t: float, stop: threading.Event) -> bool:
        """Sleep until simulated time `sim_t`; False if `stop` was set first."""
        while not stop.is_set():
            delay = self.wall(sim_t - self.now())
            if delay <= 0:
                return True
            stop.wait(min(delay, 0.05))
        return False
