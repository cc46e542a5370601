"""What happened during a play, in simulated seconds: the timeline of
requests, answers, revisions, faults, operator events and completions, the
map snapshots, and the checks made while playing (a robot in two coalitions).
The expectations and the report read only this."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Dict, List, Optional

from coalition_msgs.msg import CoalitionAssignment

from harness.outputs import STATUS_NAMES


@dataclass
class Event:
    t: float
    kind: str  # request, answer, revision, offline, online, fault, operator, arrived, completed, failed, ...
    task: str = ""
    robots: List[str] = field(default_factory=list)
    detail: str = ""

    def to_json(self) -> dict:
        return {"t": round(self.t, 3), "kind": self.kind, "task": self.task, "robots": self.robots,
                "detail": self.detail}


@dataclass
class Answer:
    """One assignment message (first arrival of each task id and revision)."""
    t: float
    task: str
    status: str
    revision: int
    robots: List[str]
    subtasks: List[tuple]  # (name, robot ids, covered)
    reason: str
    algorithm: str = ""
    time: float = 0.0  # the answer's arrival of the last member, s

    @staticmethod
    def from_msg(t: float, a: CoalitionAssignment) -> "Answer":
        return Answer(t, a.task_id, STATUS_NAMES.get(a.status, str(a.status)), int(getattr(a, "revision", 0)),
                      list(a.robot_ids), [(s.name, list(s.robot_ids), bool(s.covered)) for s in a.subtasks],
                      a.reason, a.algorithm, float(a.time))


@dataclass
class Snapshot:
    t: float
    label: str
    robots: Dict[str, tuple]  # id -> (x, y, state, task, replacement)
    targets: Dict[str, tuple]  # task -> (x, y, status)
    trails: Dict[str, List[tuple]]  # robot id -> [(x, y)] of robots that joined a task by a revision


class Record:
    """Thread-safe log of a play."""

    def __init__(self):
        self._lock = threading.Lock()
        self.events: List[Event] = []
        self.answers: List[Answer] = []
        self.requested: Dict[str, float] = {}  # task -> time of (first) request
        self.priority: Dict[str, int] = {}  # task -> its request's priority
        self.deadline: Dict[str, float] = {}  # task -> its request's deadline (0: none)
        self.completed: Dict[str, float] = {}  # task -> time its work finished (COMPLETED sent)
        self.closed: Dict[str, tuple] = {}  # task -> (time, FAILED/CANCELLED/COMPLETED by operator)
        self.snapshots: List[Snapshot] = []
        self.violations: List[str] = []  # a robot in two coalitions at once
        self.play_errors: List[str] = []  # timeline entries that could not be played
        self.busy_seconds: Dict[str, float] = {}  # robot -> simulated seconds in a task
        self.replacement_arrivals: Dict[str, List[tuple]] = {}  # task -> [(t, robot)]
        self.robot_count = 0
        self.end_time = 0.0

    def add(self, event: Event) -> None:
        with self._lock:
            self.events.append(event)

    def add_answer(self, answer: Answer) -> None:
        with self._lock:
            self.answers.append(answer)
        kind = "answer" if answer.revision == 0 else "revision"
        detail = f"{answer.status} rev {answer.revision}, {len(answer.robots)} robots"
        if answer.algorithm:
            detail += f" ({answer.algorithm})"
        if answer.status != "ASSIGNED" and answer.reason:
            detail += f": {answer.reason}"
        self.add(Event(answer.t, kind, answer.task, list(answer.robots), detail))

    # -- queries -------------------------------------------------------------------
    def answers_for(self, task: str) -> List[Answer]:
        with self._lock:
            return [a for a in self.answers if a.task == task]

    def first_answer(self, task: str) -> Optional[Answer]:
        found = [a for a in self.answers_for(task) if a.revision == 0]
        return found[0] if found else None

    def assigned_at(self, task: str) -> Optional[float]:
        a = self.first_answer(task)
        return a.t if a is not None and a.status == "ASSIGNED" else None

    def tasks(self) -> List[str]:
        with self._lock:
            return list(self.requested)

    def timeline(self) -> List[Event]:
        with self._lock:
            return sorted(self.events, key=lambda e: e.t)

    def to_json(self) -> dict:
        with self._lock:
            return {
                "end_time": round(self.end_time, 3),
                "robots": self.robot_count,
                "events": [e.to_json() for e in sorted(self.events, key=lambda e: e.t)],
                "requested": self.requested, "completed": self.completed,
                "violations": self.violations, "play_errors": self.play_errors,
                "busy_seconds": {k: round(v, 3) for k, v in self.busy_seconds.items()},
            }
