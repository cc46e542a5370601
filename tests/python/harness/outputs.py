"""Subscribers to the node's outputs, with waits on what tests look for."""

from __future__ import annotations

from typing import Callable, Dict, List, Optional

from coalition_msgs.msg import CoalitionAssignment, FleetStatus, RobotStateTransition

from . import names
from .session import Collector, RosSession

# Names of the numeric constants, for readable failure messages.
STATUS_NAMES = {CoalitionAssignment.ASSIGNED: "ASSIGNED", CoalitionAssignment.INFEASIBLE: "INFEASIBLE",
                CoalitionAssignment.REJECTED: "REJECTED"}
STATE_NAMES = {RobotStateTransition.IDLE: "IDLE", RobotStateTransition.ALLOCATED: "ALLOCATED",
               RobotStateTransition.BUSY: "BUSY", RobotStateTransition.OFFLINE: "OFFLINE"}

IDLE = RobotStateTransition.IDLE
ALLOCATED = RobotStateTransition.ALLOCATED
BUSY = RobotStateTransition.BUSY
OFFLINE = RobotStateTransition.OFFLINE


def describe_assignment(a: CoalitionAssignment) -> str:
    return (f"{a.task_id!r} {STATUS_NAMES.get(a.status, a.status)} revision={a.revision} reason={a.reason!r} "
            f"robots={list(a.robot_ids)} candidates={a.candidates} algorithm={a.algorithm!r}")


def assignment_key(a: CoalitionAssignment) -> tuple:
    """What identifies one assignment message: the same answer published
    again (after a restart, or for a repeated request) has the same key."""
    return (a.task_id, a.revision, a.header.stamp.sec, a.header.stamp.nanosec, a.status,
            tuple(a.robot_ids), a.reason)


def describe_transition(t: RobotStateTransition) -> str:
    return (f"{t.robot_id}: {STATE_NAMES.get(t.from_state, t.from_state)}->"
            f"{STATE_NAMES.get(t.to_state, t.to_state)} task={t.task_id!r} ({t.reason})")


class NodeOutputs:
    """Collectors of `coalition/assignments`, `coalition/robot_states` and
    `coalition/fleet_status` in namespace `namespace`."""

    def __init__(self, session: RosSession, namespace: str = "/", transitions: bool = True,
                 assignments_depth: int = 100):
        """`transitions=False` leaves `coalition/robot_states` unsubscribed
        (`states` is then None): a burst on a large fleet publishes millions
        of lock and release transitions that a Python reader cannot keep up
        with. `assignments_depth`: the reader's keep-last depth (a burst of
        answers larger than it can overflow rclpy's reader)."""
        self.session = session
        self.namespace = names.normalize_namespace(namespace)
        self.assignments: Collector = session.subscribe(
            CoalitionAssignment, names.topic(namespace, names.ASSIGNMENTS),
            names.qos(assignments_depth, transient_local=True))
        self.states: Optional[Collector] = session.subscribe(
            RobotStateTransition, names.topic(namespace, names.ROBOT_STATES),
            names.QOS_ROBOT_STATES) if transitions else None
        self.status: Collector = session.subscribe(
            FleetStatus, names.topic(namespace, names.FLEET_STATUS), names.QOS_FLEET_STATUS)

    def wait_matched(self, timeout: float = 15.0) -> None:
        """Wait until the node's three publishers are matched (robot_states is
        volatile: transitions published before would be missed)."""
        for c in (self.assignments, self.states, self.status):
            if c is not None:
                c.wait_publishers(1, timeout)

    # -- assignments -------------------------------------------------------------
    def wait_assignment(self, task_id: str, timeout: float = 30.0, since: int = 0) -> CoalitionAssignment:
        """The first assignment for `task_id` received from index `since` on."""
        return self.assignments.wait_for(lambda a: a.task_id == task_id, timeout,
                                         f"an assignment for task {task_id!r}", since=since)

    def assignments_for(self, task_id: str) -> List[CoalitionAssignment]:
        return [a for a in self.assignments.messages() if a.task_id == task_id]

    # -- transitions -------------------------------------------------------------
    def transitions(self, since: int = 0, task_id: Optional[str] = None,
                    robot_id: Optional[str] = None) -> List[RobotStateTransition]:
        return [t for t in self.states.messages(since)
                if (task_id is None or t.task_id == task_id) and (robot_id is None or t.robot_id == robot_id)]

    def wait_transition(self, robot_id: str, from_state: int, to_state: int, timeout: float = 15.0,
                        since: int = 0) -> RobotStateTransition:
        return self.states.wait_for(
            lambda t: t.robot_id == robot_id and t.from_state == from_state and t.to_state == to_state,
            timeout, f"{robot_id} {STATE_NAMES[from_state]}->{STATE_NAMES[to_state]}", since=since)

    def wait_transitions(self, predicate: Callable[[RobotStateTransition], bool], count: int,
                         timeout: float = 15.0, since: int = 0, what: str = "transitions"):
        return self.states.wait_count(predicate, count, timeout, what, since=since)

    def sequences(self, since: int = 0, task_id: Optional[str] = None) -> Dict[str, list]:
        """robot id -> its list of (from_state, to_state), in arrival order."""
        out: Dict[str, list] = {}
        for t in self.transitions(since, task_id=task_id):
            out.setdefault(t.robot_id, []).append((t.from_state, t.to_state))
        return out

    # -- fleet status ------------------------------------------------------------
    def wait_status(self, predicate: Callable[[FleetStatus], bool], timeout: float = 15.0,
                    since: int = 0, what: str = "a fleet status") -> FleetStatus:
        """The first FleetStatus (from index `since` on) for which `predicate` holds."""
        return self.status.wait_for(predicate, timeout, what, since=since)

    def wait_status_counts(self, timeout: float = 15.0, since: Optional[int] = None, **expected) -> FleetStatus:
        """The first FleetStatus whose fields equal `expected` (e.g. idle=10,
        busy=0), among those received from index `since` on; by default only
        one received after this call counts (so an old status cannot match)."""
        if since is None:
            since = self.status.mark()

        def ok(s):
            return all(getattr(s, k) == v for k, v in expected.items())
        try:
            return self.wait_status(ok, timeout, since, what=f"fleet status {expected}")
        except AssertionError as e:
            last = self.status.messages()[-1:] or None
            raise AssertionError(f"{e}; last status: {last}") from None
