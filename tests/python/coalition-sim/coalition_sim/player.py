"""Plays a scenario's timeline against a `Simulation`.

An entry fires at its `at` time, or `delay` after its task's first ASSIGNED
answer. The play ends when every entry has fired and every task is answered
and finished (plus a few simulated seconds for late messages), or at the
scenario's `duration`. An entry that cannot be played (its task was never
assigned, a fault found no member to hit) is a play error: the runner fails
naming it.
"""

from __future__ import annotations

import threading
import time
from typing import Dict, List, Optional

from .record import Event
from .scenario import Entry, Scenario
from .simulation import Simulation
from .spec import ScenarioError

POLL_WALL_S = 0.02
SETTLE_S = 5.0  # simulated seconds of quiet after the last task finished


class Player:
    def __init__(self, sim: Simulation, scenario: Scenario, log=print):
        self.sim = sim
        self.scenario = scenario
        self.pending: List[Entry] = list(scenario.timeline)
        self.hit: Dict[str, List[str]] = {}  # fault label -> robots it hit
        self.log = log
        self.workers: List[threading.Thread] = []

    def due(self, e: Entry, now: float) -> Optional[bool]:
        """True when `e` should fire now, None when it never can."""
        if e.at is not None:
            return e.at <= now
        first = self.sim.record.first_answer(e.after_task)
        if first is not None and first.status != "ASSIGNED":
            return None
        t = self.sim.record.assigned_at(e.after_task)
        return t is not None and t + e.delay <= now

    def play(self) -> None:
        for t in self.scenario.snapshots:
            self.sim.snapshot_at(t, f"t = {t:g} s")
        settled_since = None
        while True:
            now = self.sim.now()
            for e in list(self.pending):
                state = self.due(e, now)
                if state is None:
                    self._error(e, f"{e.after_task!r} was not ASSIGNED, so this entry never fires")
                    self.pending.remove(e)
                elif state:
                    self.pending.remove(e)
                    self._fire(e)
            if now >= self.scenario.duration:
                break
            if not self.pending and self.sim.world.settled():
                settled_since = settled_since if settled_since is not None else now
                if now - settled_since >= SETTLE_S:
                    break
            else:
                settled_since = None
            time.sleep(POLL_WALL_S)
        for e in self.pending:
            self._error(e, f"not played by the end of the play ({self.scenario.duration:g} s)")
        for worker in self.workers:
            worker.join(timeout=30.0)

    def _error(self, e: Entry, why: str) -> None:
        msg = f"{e.where} ({e.action}{' ' + e.label if e.label else ''}): {why}"
        self.sim.record.play_errors.append(msg)
        self.sim.record.add(Event(self.sim.now(), "error", "", [], msg))
        self.log(f"[scenario] play error: {msg}")

    def _fire(self, e: Entry) -> None:
        try:
            if e.action == "request":
                self.sim.send(e.task)
            elif e.action in ("silence", "fail", "resume"):
                robots = self._robots(e)
                if not robots:
                    raise ScenarioError("no robot to hit (the task has no member left that matches)")
                for rid in robots:
                    getattr(self.sim, e.action)(rid)
                if e.label:
                    self.hit[e.label] = robots
            elif e.action == "cancel":
                self.sim.cancel(e.argument)
            elif e.action == "complete":
                self.sim.complete(e.argument)
            elif e.action == "set_param":
                # The parameter services answer in about a wall second: off the timeline's thread.
                worker = threading.Thread(target=self._set_params, args=(e,), name="set_param", daemon=True)
                worker.start()
                self.workers.append(worker)
            elif e.action == "snapshot":
                self.sim.snapshot(e.argument)
        except ScenarioError as err:
            self._error(e, str(err))

    def _set_params(self, e: Entry) -> None:
        try:
            self.sim.set_params(**e.argument)
            self.sim.record.add(Event(self.sim.now(), "operator", "", [], f"set_param {e.argument} accepted"))
        except (ScenarioError, AssertionError) as err:
            self._error(e, str(err))

    def _robots(self, e: Entry) -> List[str]:
        s = e.selector
        if s.fault:
            return list(self.hit.get(s.fault, []))
        if s.member_of:
            return self.sim.pick(s.member_of, s.count, s.travelling)
        return list(s.robots)
