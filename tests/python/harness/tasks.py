"""Building and publishing TaskRequest and TaskEvent messages."""

from __future__ import annotations

from typing import Iterable, Sequence, Tuple

from coalition_msgs.msg import LocationalConstraint, SubTask, TaskEvent, TaskRequest

from . import names
from .session import RosSession, wait_subscribers

SAME = LocationalConstraint.SAME
DIFFERENT = LocationalConstraint.DIFFERENT
_RELATIONS = {"same": SAME, "different": DIFFERENT}
_COVERAGES = {"default": TaskRequest.COVERAGE_DEFAULT, "task": TaskRequest.COVERAGE_TASK,
              "subtasks": TaskRequest.COVERAGE_SUBTASKS}


def make_request(task_id: str,
                 subtasks: Sequence[Tuple[str, Sequence[float], Sequence[float]]],
                 constraints: Sequence[Tuple[int, int, int]] = (),
                 target: Sequence[float] = (500.0, 500.0, 0.0),
                 max_robots: int = 0, max_time: float = 0.0, max_cost: float = 0.0,
                 min_battery: float = -1.0,
                 weights: Tuple[float, float, float] = (0.0, 0.0, 0.0),
                 coverage: str = "default", priority: int = 0, deadline: float = 0.0) -> TaskRequest:
    """A TaskRequest. `subtasks` are (name, sensing, actuating); `constraints`
    are (sensor, actuator, relation); `weights` are (time, cost, robots);
    `coverage` is "default" (the node's parameter), "task" or "subtasks";
    `priority` (larger is more urgent) and `deadline` (s, 0: none) as in
    TaskRequest.msg.
    Defaults mean "no limit" / "the node's default" as in TaskRequest.msg."""
    msg = TaskRequest()
    msg.task_id = task_id
    msg.target.x, msg.target.y, msg.target.z = (float(v) for v in target)
    for name, sensing, actuating in subtasks:
        st = SubTask()
        st.name = name
        st.sensing = [float(v) for v in sensing]
        st.actuating = [float(v) for v in actuating]
        msg.subtasks.append(st)
    for sensor, actuator, relation in constraints:
        lc = LocationalConstraint()
        lc.sensor = int(sensor)
        lc.actuator = int(actuator)
        lc.relation = int(relation)
        msg.locational_constraints.append(lc)
    msg.max_robots = int(max_robots)
    msg.max_time = float(max_time)
    msg.max_cost = float(max_cost)
    msg.min_battery = float(min_battery)
    msg.weight_time, msg.weight_cost, msg.weight_robots = (float(w) for w in weights)
    msg.coverage = _COVERAGES[coverage]
    msg.priority = int(priority)
    msg.deadline = float(deadline)
    return msg


def request_from_scenario(task: dict) -> TaskRequest:
    """The TaskRequest of a scenario file's `task` (problem.md's format)."""
    weights = task.get("criteria_weights", {})
    return make_request(
        task_id=str(task["id"]),
        subtasks=[(st.get("name", f"subtask{k}"), st["sensing"], st["actuating"])
                  for k, st in enumerate(task["subtasks"])],
        constraints=[(lc["sensor"], lc["actuator"], _RELATIONS[lc["relation"]])
                     for lc in task.get("locational_constraints", [])],
        target=task["target"],
        max_robots=task.get("max_robots", 0),
        max_time=task.get("max_time", 0.0),
        max_cost=task.get("max_cost", 0.0),
        min_battery=task.get("min_battery", -1.0),
        weights=(weights.get("time", 0.0), weights.get("cost", 0.0), weights.get("robots", 0.0)),
        coverage=task.get("coverage", "default"),
    )


def requirement(msg: TaskRequest) -> tuple:
    """(S, A): the task's requirement, the sum of its sub-tasks' vectors."""
    r = len(msg.subtasks[0].sensing)
    d = len(msg.subtasks[0].actuating)
    s = [sum(st.sensing[j] for st in msg.subtasks) for j in range(r)]
    a = [sum(st.actuating[j] for st in msg.subtasks) for j in range(d)]
    return s, a


def make_event(task_id: str, event: int, robot_ids: Iterable[str] = ()) -> TaskEvent:
    """A TaskEvent (TaskEvent.COMPLETED / FAILED / CANCELLED); no robot ids
    means every member of the task."""
    msg = TaskEvent()
    msg.task_id = task_id
    msg.event = int(event)
    msg.robot_ids = list(robot_ids)
    return msg


class TaskClient:
    """Publishes task requests and task events in namespace `namespace`."""

    def __init__(self, session: RosSession, namespace: str = "/"):
        self.session = session
        node = session.node
        self.requests_pub = node.create_publisher(
            TaskRequest, names.topic(namespace, names.TASK_REQUESTS), names.QOS_TASK_REQUESTS)
        self.events_pub = node.create_publisher(
            TaskEvent, names.topic(namespace, names.TASK_EVENTS), names.QOS_TASK_EVENTS)

    def wait_matched(self, timeout: float = 15.0) -> None:
        """Wait until the node subscribes to both topics (they are volatile:
        anything sent before would be lost)."""
        wait_subscribers(self.session, self.requests_pub, 1, timeout)
        wait_subscribers(self.session, self.events_pub, 1, timeout)

    def send(self, msg: TaskRequest) -> TaskRequest:
        msg.header.stamp = self.session.node.get_clock().now().to_msg()
        self.requests_pub.publish(msg)
        return msg

    def send_event(self, task_id: str, event: int, robot_ids: Iterable[str] = ()) -> TaskEvent:
        msg = make_event(task_id, event, robot_ids)
        msg.header.stamp = self.session.node.get_clock().now().to_msg()
        self.events_pub.publish(msg)
        return msg
