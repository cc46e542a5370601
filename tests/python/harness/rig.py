"""A test rig: the node process, a simulated fleet, a task client and the
node's outputs, all in one namespace of one session's DDS domain."""

from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional, Sequence

from coalition_msgs.msg import CoalitionAssignment, TaskRequest

from . import names
from .fleet import FleetSimulator, Robot
from .node_proc import NodeProcess
from .outputs import NodeOutputs
from .session import RosSession
from .tasks import TaskClient

# Node parameters every rig passes unless a test overrides them: a fast fleet
# status (waits on it are shorter) and a fixed seed (reproducible answers).
DEFAULT_NODE_PARAMS = ("status_period_s:=0.2", "seed:=1")


class Rig:
    """Everything one scenario test talks to. Create the node with
    `start_node()`, the fleet with `start_fleet()`, then `wait_ready()`."""

    def __init__(self, session: RosSession, log_dir: Path, namespace: str = "/", transitions: bool = True,
                 assignments_depth: int = 100):
        self.session = session
        self.log_dir = Path(log_dir)
        self.namespace = names.normalize_namespace(namespace)
        self.outputs = NodeOutputs(session, self.namespace, transitions=transitions,
                                   assignments_depth=assignments_depth)
        self.tasks = TaskClient(session, self.namespace)
        self.fleet: Optional[FleetSimulator] = None
        self.node: Optional[NodeProcess] = None
        self._node_count = 0

    @property
    def robots(self) -> Dict[str, Robot]:
        return self.fleet.robots

    # -- set-up -------------------------------------------------------------------
    def start_node(self, ros_args: Sequence[str] = (), defaults: bool = True,
                   env: Optional[dict] = None) -> NodeProcess:
        """Start coalition_node with `--ros-args` + the default parameters +
        `ros_args` (e.g. ["-p", "algorithm:=nsga2", "-r", "__ns:=/team1"])."""
        args: List[str] = ["--ros-args"]
        if defaults:
            for p in DEFAULT_NODE_PARAMS:
                args += ["-p", p]
        args += list(ros_args)
        self._node_count += 1
        log = self.log_dir / f"coalition_node_{self._node_count}.log"
        self.node = NodeProcess(args, self.session.domain_id, log, env=env)
        return self.node

    def start_fleet(self, robots: Sequence[Robot], period_s: float = 0.25, **kwargs) -> FleetSimulator:
        self.fleet = FleetSimulator(self.session, robots, self.namespace, period_s=period_s, **kwargs)
        return self.fleet.start()

    def wait_ready(self, timeout: float = 30.0) -> None:
        """Wait until every endpoint is matched, the node reports the whole
        fleet as known and idle, and then two more rounds of battery and pose
        messages went out (a robot is a candidate only when all three of its
        messages are known; FleetStatus counts a robot known from its first)."""
        self.outputs.wait_matched(timeout)
        self.tasks.wait_matched(timeout)
        if self.fleet is not None:
            self.fleet.wait_matched(timeout)
            n = len(self.fleet.robots)
            self.outputs.wait_status_counts(timeout, robots_known=n, idle=n, allocated=0, busy=0, offline=0)
            self.fleet.wait_rounds(2, timeout)

    # -- use ------------------------------------------------------------------------
    def solve(self, request: TaskRequest, timeout: float = 30.0) -> CoalitionAssignment:
        """Send `request` and return the node's answer to it (the first
        assignment for its task id that arrives after sending)."""
        mark = self.outputs.assignments.mark()
        self.tasks.send(request)
        return self.outputs.wait_assignment(request.task_id, timeout, since=mark)

    def solve_settled(self, request: TaskRequest, timeout: float = 30.0) -> CoalitionAssignment:
        """`solve()`, then wait until every transition of the answer has
        arrived: each member's IDLE->ALLOCATED and ALLOCATED->BUSY, two per
        member (candidates not selected do not move; none for an answer that
        is not ASSIGNED). The transitions come on another topic than the
        answer and may arrive after it; a test that then takes marks must not
        see them late."""
        mark = self.outputs.states.mark()
        answer = self.solve(request, timeout)
        expected = 2 * len(answer.robot_ids) if answer.status == CoalitionAssignment.ASSIGNED else 0
        self.outputs.wait_transitions(lambda t: t.task_id == request.task_id, expected, timeout, since=mark,
                                      what=f"member transitions of {request.task_id!r}")
        return answer

    def close(self) -> None:
        """Stop the fleet, then the node (asserting a clean SIGINT exit)."""
        if self.fleet is not None:
            self.fleet.stop()
        if self.node is not None:
            self.node.stop()
