"""A task of a scenario: what the operator requests plus how long each
sub-task's work takes once its team is at the target."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

from coalition_msgs.msg import TaskRequest

from harness.tasks import DIFFERENT, SAME, make_request

from .spec import ScenarioError, check_keys, integer, number, require_mapping, text, vector

_RELATIONS = {"same": SAME, "different": DIFFERENT}
_COVERAGE = ("default", "task", "subtasks")

TASK_FIELDS = ("id", "target", "subtasks", "locational_constraints", "max_robots", "max_time", "max_cost",
               "min_battery", "criteria_weights", "coverage", "priority", "deadline")
SUBTASK_FIELDS = ("name", "sensing", "actuating", "duration")


@dataclass
class SubTaskSpec:
    name: str
    sensing: List[float]
    actuating: List[float]
    duration: float = 60.0  # simulated seconds of work once the team is there


@dataclass
class TaskSpec:
    id: str
    target: List[float]
    subtasks: List[SubTaskSpec]
    constraints: List[Tuple[int, int, int]] = field(default_factory=list)
    max_robots: int = 0
    max_time: float = 0.0
    max_cost: float = 0.0
    min_battery: float = -1.0
    weights: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    coverage: str = "default"
    priority: int = 0  # larger is more urgent
    deadline: float = 0.0  # latest arrival of the last member, s (0: none)

    def to_request(self) -> TaskRequest:
        """The TaskRequest; `coverage` goes into the message when the built
        message class has the field (and must be "default" otherwise)."""
        msg = make_request(
            self.id, [(st.name, st.sensing, st.actuating) for st in self.subtasks], self.constraints,
            self.target, self.max_robots, self.max_time, self.max_cost, self.min_battery, self.weights,
            priority=self.priority, deadline=self.deadline)
        if hasattr(msg, "coverage"):
            msg.coverage = {"default": TaskRequest.COVERAGE_DEFAULT, "task": TaskRequest.COVERAGE_TASK,
                            "subtasks": TaskRequest.COVERAGE_SUBTASKS}[self.coverage]
        elif self.coverage != "default":
            raise ScenarioError(f"task {self.id!r}: coverage {self.coverage!r} asked, but this build's "
                                f"TaskRequest has no `coverage` field")
        return msg

    @staticmethod
    def parse(d: dict, where: str, task_id: Optional[str] = None,
              target: Optional[Sequence[float]] = None) -> "TaskSpec":
        """A task from a scenario mapping (problem.md's `task` format plus
        each sub-task's `duration`). `task_id` / `target` override the file's."""
        require_mapping(d, where)
        check_keys(d, where, TASK_FIELDS, required=("subtasks",) + (() if task_id else ("id",)))
        tid = task_id if task_id is not None else text(d["id"], f"{where}.id")
        if target is None:
            if "target" not in d:
                raise ScenarioError(f"{where}: missing field(s) ['target']")
            target = vector(d["target"], f"{where}.target", length=3, minimum=None)
        subs = d["subtasks"]
        if not isinstance(subs, list) or not subs:
            raise ScenarioError(f"{where}.subtasks: expected a non-empty list")
        subtasks = [_subtask(st, f"{where}.subtasks[{k}]", k) for k, st in enumerate(subs)]
        constraints = []
        for k, lc in enumerate(d.get("locational_constraints", []) or []):
            w = f"{where}.locational_constraints[{k}]"
            check_keys(require_mapping(lc, w), w, ("sensor", "actuator", "relation"),
                       required=("sensor", "actuator", "relation"))
            if lc["relation"] not in _RELATIONS:
                raise ScenarioError(f"{w}.relation: expected one of {sorted(_RELATIONS)}, got {lc['relation']!r}")
            constraints.append((integer(lc["sensor"], f"{w}.sensor"), integer(lc["actuator"], f"{w}.actuator"),
                                _RELATIONS[lc["relation"]]))
        weights = require_mapping(d.get("criteria_weights", {}) or {}, f"{where}.criteria_weights")
        check_keys(weights, f"{where}.criteria_weights", ("time", "cost", "robots"))
        coverage = d.get("coverage", "default")
        if coverage not in _COVERAGE:
            raise ScenarioError(f"{where}.coverage: expected one of {list(_COVERAGE)}, got {coverage!r}")
        return TaskSpec(
            id=tid, target=list(target), subtasks=subtasks, constraints=constraints,
            max_robots=integer(d.get("max_robots", 0), f"{where}.max_robots"),
            max_time=number(d.get("max_time", 0.0), f"{where}.max_time", minimum=0.0),
            max_cost=number(d.get("max_cost", 0.0), f"{where}.max_cost", minimum=0.0),
            min_battery=number(d.get("min_battery", -1.0), f"{where}.min_battery", minimum=None),
            weights=tuple(number(weights.get(k, 0.0), f"{where}.criteria_weights.{k}", minimum=0.0)
                          for k in ("time", "cost", "robots")),
            coverage=coverage,
            priority=integer(d.get("priority", 0), f"{where}.priority"),
            deadline=number(d.get("deadline", 0.0), f"{where}.deadline", minimum=0.0),
        )


def _subtask(d: dict, where: str, k: int) -> SubTaskSpec:
    require_mapping(d, where)
    check_keys(d, where, SUBTASK_FIELDS, required=("sensing", "actuating"))
    return SubTaskSpec(
        name=str(d.get("name", f"subtask{k}")),
        sensing=vector(d["sensing"], f"{where}.sensing"),
        actuating=vector(d["actuating"], f"{where}.actuating"),
        duration=number(d.get("duration", 60.0), f"{where}.duration", minimum=0.0),
    )
