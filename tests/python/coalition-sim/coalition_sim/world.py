"""The fleet that lives: robots drive to their task's target, drain their
battery (`model.py`), work their sub-task once its team is there, and the
simulator reports the task COMPLETED (or FAILED naming a member that a fault
or an empty battery took out).

The node's answers drive everything: every new assignment (revision 0, then
each repair's revision) sets the task's teams; members that joined start
driving, members that left are released. One engine thread owns the state;
the API's fault and operator calls take the same lock.

Robot states here (not the node's): `idle` (stays put), `travel` (driving to
its target), `there` (at the target: `working` while its sub-task's team is
complete and the work is not done, else `waiting`), and `down` (silent,
failed or stranded: does not move). A sub-task whose team is empty (a `task`
coverage split may leave one empty) is worked by the whole coalition.
"""

from __future__ import annotations

import fnmatch
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

from coalition_msgs.msg import RobotStateTransition, TaskEvent

from harness.fleet import FleetSimulator, Robot
from harness.outputs import NodeOutputs
from harness.tasks import TaskClient

from .clock import SimClock
from .model import BatteryModel, step_towards
from .record import Answer, Event, Record, Snapshot
from .spec import ScenarioError
from .taskspec import TaskSpec

TICK_WALL_S = 0.1  # engine step in wall seconds
TRAIL_STEP_M = 10.0  # a trail point every this many metres


@dataclass
class SimRobot:
    robot: Robot
    state: str = "idle"
    task: str = ""
    down: str = ""  # "", "silent", "failed", "stranded"
    replacement: bool = False  # joined its task by a repair revision
    busy_since: Optional[float] = None
    trail: List[tuple] = field(default_factory=list)
    published_battery: float = -1.0
    arrived_at: float = 0.0  # when it last reached its target


@dataclass
class TaskRun:
    spec: TaskSpec
    teams: Dict[str, List[str]]
    members: List[str]
    revision: int
    active: bool  # latest answer ASSIGNED (an INFEASIBLE revision stalls the work)
    progress: Dict[str, float] = field(default_factory=dict)
    done: Dict[str, float] = field(default_factory=dict)
    status: str = "active"  # active, completed, failed, cancelled
    team_complete: bool = False


class World:
    """The living fleet on top of a harness FleetSimulator (which publishes
    capabilities once and battery and pose periodically)."""

    def __init__(self, fleet: FleetSimulator, outputs: NodeOutputs, tasks: TaskClient, clock: SimClock,
                 record: Record, battery: BatteryModel, answer_within: Optional[Dict[str, float]] = None):
        """`answer_within`: task id pattern (shell style) -> simulated seconds
        within which its first answer is expected; the clock is held there
        until it arrives (`SimClock.hold`)."""
        self.answer_within = dict(answer_within or {})
        self.fleet = fleet
        self.outputs = outputs
        self.tasks = tasks
        self.clock = clock
        self.record = record
        self.battery = battery
        self.robots: Dict[str, SimRobot] = {rid: SimRobot(r) for rid, r in fleet.robots.items()}
        self.specs: Dict[str, TaskSpec] = {}
        self.runs: Dict[str, TaskRun] = {}
        self.lock = threading.RLock()
        self._seen = set()  # (task, revision) applied
        self._answer_cursor = 0
        self._state_cursor = 0
        self._term = 0  # the highest term of the node's outputs seen (hot standby fencing)
        self._last_t = 0.0
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._snapshot_at: List[tuple] = []  # (sim time, label) still to take
        self.record.robot_count = len(self.robots)

    # -- engine -----------------------------------------------------------------------
    def start(self) -> None:
        self._last_t = self.clock.now()
        self._thread = threading.Thread(target=self._run, name="world", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None
        with self.lock:
            t = self.clock.now()
            for sr in self.robots.values():
                self._stop_busy(sr, t)
            self.record.end_time = t

    def _run(self) -> None:
        while not self._stop.wait(TICK_WALL_S):
            self.step()

    def step(self) -> None:
        with self.lock:
            t = self.clock.now()
            dt = max(0.0, t - self._last_t)
            self._last_t = t
            self._take_answers()
            self._take_transitions()
            self._move(t, dt)
            self._work(t, dt)
            while self._snapshot_at and self._snapshot_at[0][0] <= t:
                _, label = self._snapshot_at.pop(0)
                self.snapshot(label)

    # -- the node's answers -------------------------------------------------------------
    def _take_answers(self) -> None:
        items = self.outputs.assignments.items(self._answer_cursor)
        self._answer_cursor += len(items)
        for mono, msg in items:
            if self._stale(msg):
                continue
            key = (msg.task_id, int(getattr(msg, "revision", 0)))
            if key in self._seen:
                continue  # the same answer published again
            self._seen.add(key)
            answer = Answer.from_msg(self.clock.at_monotonic(mono), msg)
            if answer.revision == 0:
                waited = self.clock.release(answer.task)
                if waited > 0:
                    self.record.add(Event(answer.t, "wait", answer.task, [],
                                          f"the world waited {waited:.1f} wall s for the answer"))
            self.record.add_answer(answer)
            self._apply(answer)

    def _stale(self, msg) -> bool:
        """An output of a lower term than the highest seen: a fenced-off
        instance's, ignored (a takeover's new active publishes at a higher term)."""
        term = int(getattr(msg, "term", 0))
        if term < self._term:
            return True
        self._term = term
        return False

    def _apply(self, a: Answer) -> None:
        spec = self.specs.get(a.task)
        run = self.runs.get(a.task)
        if spec is None or (run is None and a.status != "ASSIGNED") or (run and run.status != "active"):
            return
        if run is not None and a.revision <= run.revision:
            return
        teams = {name: ids for name, ids, _covered in a.subtasks}
        if run is None:
            run = TaskRun(spec, teams, [], a.revision, True)
            self.runs[a.task] = run
        old, new = set(run.members), set(a.robots)
        for rid in sorted(old - new):
            self._release(rid, a.task, a.t)
        for rid in sorted(new - old):
            self._join(rid, a.task, a.t, replacement=a.revision > 0)
        run.teams, run.members, run.revision = teams, list(a.robots), a.revision
        run.active = a.status == "ASSIGNED"
        run.team_complete = False
        if a.revision > 0 and a.status == "ASSIGNED":
            self.snapshot(f"repair of {a.task} (revision {a.revision})")
            self._snapshot_on_the_way(run, sorted(new - old), a.t)

    def _snapshot_on_the_way(self, run: TaskRun, added: List[str], t: float) -> None:
        """A map halfway through the drive of a repair's new members."""
        drives = [math.dist(self.robots[i].robot.position, run.spec.target) / self.robots[i].robot.speed
                  for i in added if i in self.robots]
        if drives and max(drives) > 0:
            self.snapshot_later(t + max(drives) / 2, f"{', '.join(added)} on the way to {run.spec.id}")

    def _join(self, rid: str, task: str, t: float, replacement: bool) -> None:
        sr = self.robots.get(rid)
        if sr is None:
            self.record.violations.append(f"t={t:.1f}: {task}: member {rid!r} is not in the fleet")
            return
        if sr.task and sr.task != task:
            self.record.violations.append(f"t={t:.1f}: robot {rid} assigned to {task} while a member of {sr.task}")
        sr.task = task
        sr.replacement = replacement
        sr.busy_since = t if sr.busy_since is None else sr.busy_since
        if not sr.down:
            sr.state = "travel"
        sr.trail = [tuple(sr.robot.position[:2])]

    def _release(self, rid: str, task: str, t: float) -> None:
        sr = self.robots.get(rid)
        if sr is None or sr.task != task:
            return
        sr.task = ""
        sr.replacement = False
        self._stop_busy(sr, t)
        if not sr.down:
            sr.state = "idle"

    def _stop_busy(self, sr: SimRobot, t: float) -> None:
        """Add the time since `busy_since` to the robot's busy seconds (the
        clock goes on while it still has a task)."""
        if sr.busy_since is not None:
            busy = self.record.busy_seconds
            busy[sr.robot.id] = busy.get(sr.robot.id, 0.0) + t - sr.busy_since
            sr.busy_since = t if sr.task else None

    def _take_transitions(self) -> None:
        if self.outputs.states is None:
            return
        items = self.outputs.states.items(self._state_cursor)
        self._state_cursor += len(items)
        for mono, tr in items:
            if self._stale(tr) or tr.from_state == tr.to_state:
                continue
            if tr.to_state == RobotStateTransition.OFFLINE:
                self.record.add(Event(self.clock.at_monotonic(mono), "offline", tr.task_id, [tr.robot_id],
                                      tr.reason))
            elif tr.from_state == RobotStateTransition.OFFLINE:
                self.record.add(Event(self.clock.at_monotonic(mono), "online", tr.task_id, [tr.robot_id],
                                      tr.reason))

    # -- motion, battery, work ------------------------------------------------------------
    def _move(self, t: float, dt: float) -> None:
        for sr in self.robots.values():
            if sr.down:
                continue
            r = sr.robot
            metres, moved = 0.0, False
            mode = self._battery_mode(sr)  # the state the robot was in over this step
            if sr.state == "travel":
                run = self.runs[sr.task]
                r.position, metres, arrived = step_towards(r.position, run.spec.target, r.speed, dt)
                moved = True
                if math.dist(sr.trail[-1], r.position[:2]) >= TRAIL_STEP_M or arrived:
                    sr.trail.append(tuple(r.position[:2]))
                if arrived:
                    sr.state = "there"
                    sr.arrived_at = t
                    if sr.replacement:
                        self._replacement_arrived(sr, t)
            r.battery = max(0.0, r.battery - self.battery.drain(mode, metres, dt))
            if moved or abs(r.battery - sr.published_battery) >= 1e-3:
                self.fleet.update(r.id, r.position if moved else None, r.battery)
                sr.published_battery = r.battery
            if r.battery <= 0.0 and not sr.down:
                self._strand(sr, t)

    def _replacement_arrived(self, sr: SimRobot, t: float) -> None:
        arrivals = self.record.replacement_arrivals.setdefault(sr.task, [])
        arrivals.append((t, sr.robot.id))
        self.record.add(Event(t, "arrived", sr.task, [sr.robot.id], "replacement member at the target"))
        if len(arrivals) == 1:
            self.snapshot(f"replacement {sr.robot.id} reached {sr.task}")

    def _battery_mode(self, sr: SimRobot) -> str:
        if sr.state == "travel":
            return "moving"
        if sr.state != "there" or sr.down:
            return "idle"
        run = self.runs[sr.task]
        for name, team in run.teams.items():
            if sr.robot.id in team and name not in run.done and self._team_there(run, team):
                return "working"
        return "waiting"

    def _strand(self, sr: SimRobot, t: float) -> None:
        sr.down = "stranded"
        self.record.add(Event(t, "stranded", sr.task, [sr.robot.id], "battery empty"))
        if sr.task:
            self.tasks.send_event(sr.task, TaskEvent.FAILED, [sr.robot.id])
            self.record.add(Event(t, "failed", sr.task, [sr.robot.id], "FAILED sent: battery empty"))

    def _team_there(self, run: TaskRun, team: List[str]) -> bool:
        ids = team or run.members
        return bool(ids) and all(self.robots[i].state == "there" and not self.robots[i].down for i in ids
                                 if i in self.robots)

    def _work(self, t: float, dt: float) -> None:
        for tid, run in self.runs.items():
            if run.status != "active" or not run.active:
                continue
            if not run.team_complete and self._team_there(run, []):
                run.team_complete = True
                self.record.add(Event(t, "on site", tid, [], f"all {len(run.members)} members at the target"))
            for st in run.spec.subtasks:
                if st.name in run.done:
                    continue
                team = run.teams.get(st.name, []) or run.members
                if self._team_there(run, team):
                    # Work from the step after the last member arrived.
                    ready = max(self.robots[i].arrived_at for i in team if i in self.robots)
                    run.progress[st.name] = run.progress.get(st.name, 0.0) + min(dt, t - ready)
                if run.progress.get(st.name, 0.0) >= st.duration - 1e-9:
                    run.done[st.name] = t
            if len(run.done) == len(run.spec.subtasks):
                self._finish(tid, run, t, TaskEvent.COMPLETED, "completed", "work of every sub-task done")

    def _finish(self, tid: str, run: TaskRun, t: float, event: int, status: str, why: str) -> None:
        self.tasks.send_event(tid, event)
        run.status = status
        if status == "completed":
            self.record.completed[tid] = t
        else:
            self.record.closed[tid] = (t, status)
        self.record.add(Event(t, status, tid, list(run.members), why))
        for rid in list(run.members):
            self._release(rid, tid, t)

    # -- API: requests, faults, operator events -----------------------------------------------
    def send(self, spec: TaskSpec) -> None:
        msg = spec.to_request()
        with self.lock:
            if spec.id in self.specs:
                raise ScenarioError(f"task id {spec.id!r} requested twice")
            self.specs[spec.id] = spec
            t = self.clock.now()
            self.record.requested[spec.id] = t
            self.record.priority[spec.id] = spec.priority
            self.record.deadline[spec.id] = spec.deadline
            need = [sum(v) for v in zip(*[st.sensing for st in spec.subtasks])] + \
                [sum(v) for v in zip(*[st.actuating for st in spec.subtasks])]
            self.record.add(Event(t, "request", spec.id, [], f"{len(spec.subtasks)} sub-tasks, needs {need} "
                                  f"at ({spec.target[0]:.0f}, {spec.target[1]:.0f})"))
            within = [s for pattern, s in self.answer_within.items() if fnmatch.fnmatchcase(spec.id, pattern)]
            if within:
                self.clock.hold(spec.id, t + min(within))
        self.tasks.send(msg)

    def pick(self, task: str, count: int = 1, travelling: bool = True) -> List[str]:
        """Members of `task` to hit with a fault: those still driving (or any
        member not down), farthest from the target first, then by id."""
        with self.lock:
            run = self.runs.get(task)
            if run is None or run.status != "active":
                return []
            ids = [i for i in run.members if not self.robots[i].down
                   and (not travelling or self.robots[i].state == "travel")]
            ids.sort(key=lambda i: (-math.dist(self.robots[i].robot.position, run.spec.target), i))
            return ids[:count]

    def silence(self, rid: str) -> None:
        with self.lock:
            sr = self._robot(rid)
            sr.down = "silent"
            self.fleet.silence(rid)
            self.record.add(Event(self.clock.now(), "fault", sr.task, [rid], "goes silent"))

    def fail(self, rid: str) -> None:
        """The robot breaks: it stops, goes silent, and its task (if any) gets
        a FAILED event naming it."""
        with self.lock:
            sr = self._robot(rid)
            sr.down = "failed"
            self.fleet.silence(rid)
            t = self.clock.now()
            self.record.add(Event(t, "fault", sr.task, [rid], "fails"))
            if sr.task:
                self.tasks.send_event(sr.task, TaskEvent.FAILED, [rid])
                self.record.add(Event(t, "failed", sr.task, [rid], "FAILED sent naming the member"))

    def resume(self, rid: str) -> None:
        with self.lock:
            sr = self._robot(rid)
            sr.down = ""
            if sr.task and self.runs[sr.task].status == "active":
                arrived = math.dist(sr.robot.position, self.runs[sr.task].spec.target) < 1e-9
                sr.state = "there" if arrived else "travel"
                sr.arrived_at = self.clock.now()
            else:
                sr.state = "idle"
            self.fleet.resume(rid)
            self.record.add(Event(self.clock.now(), "fault", sr.task, [rid], "comes back"))

    def operator(self, task: str, event: int) -> None:
        """The operator ends a task: COMPLETED or CANCELLED for all members."""
        name = {TaskEvent.COMPLETED: "completed", TaskEvent.CANCELLED: "cancelled"}[event]
        with self.lock:
            t = self.clock.now()
            run = self.runs.get(task)
            self.record.add(Event(t, "operator", task, [], f"operator: {name.upper()}"))
            if run is not None and run.status == "active":
                self._finish(task, run, t, event, name, "by the operator")
            else:
                self.tasks.send_event(task, event)
                self.record.closed[task] = (t, name)

    def _robot(self, rid: str) -> SimRobot:
        if rid not in self.robots:
            raise ScenarioError(f"robot {rid!r} is not in the fleet")
        return self.robots[rid]

    # -- state for players and the report ------------------------------------------------------
    def settled(self) -> bool:
        """Every requested task answered, and none still being worked."""
        with self.lock:
            answered = all(self.record.first_answer(t) is not None for t in self.specs)
            return answered and not any(r.status == "active" for r in self.runs.values())

    def snapshot_later(self, t: float, label: str) -> None:
        with self.lock:
            self._snapshot_at.append((t, label))
            self._snapshot_at.sort()

    def snapshot(self, label: str) -> None:
        with self.lock:
            robots = {rid: (sr.robot.position[0], sr.robot.position[1], sr.down or sr.state, sr.task,
                            sr.replacement) for rid, sr in self.robots.items()}
            targets = {tid: (s.target[0], s.target[1], self.runs[tid].status if tid in self.runs else "requested")
                       for tid, s in self.specs.items()}
            trails = {rid: list(sr.trail) for rid, sr in self.robots.items() if sr.replacement and sr.trail}
            self.record.snapshots.append(Snapshot(self.clock.now(), label, robots, targets, trails))


def wait_sim(world: World, predicate, sim_seconds: float, what: str):
    """Poll `predicate()` until it is truthy; raise after `sim_seconds` of
    simulated time."""
    deadline = world.clock.now() + sim_seconds
    while True:
        value = predicate()
        if value:
            return value
        if world.clock.now() >= deadline:
            raise TimeoutError(f"timed out after {sim_seconds:.0f} simulated s waiting for {what}")
        time.sleep(0.02)
