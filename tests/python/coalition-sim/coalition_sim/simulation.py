"""The Python API: the node, a living fleet and the record of one play, in
one loopback DDS domain. The YAML runner uses exactly these objects.

    with Simulation(robots, speed=20, out_dir="target/my-run") as sim:
        sim.send(task)                      # a TaskSpec
        answer = sim.wait_answer(task.id)   # the node's first answer (a record.Answer)
        sim.silence(sim.pick(task.id)[0])   # a member on its way goes silent
        sim.wait_revision(task.id, 1)       # the node repairs the coalition
        sim.wait_completed(task.id, 900)    # the simulated fleet did the work

Run it inside launch_scripts/netns_run.sh (loopback only).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from coalition_msgs.msg import TaskEvent

from harness import names
from harness.fleet import FleetSimulator, Robot
from harness.node_proc import REPO_ROOT
from harness.params import ParamClient
from harness.rig import Rig
from harness.session import RosSession

from .clock import SimClock
from .model import BatteryModel
from .record import Answer, Record
from .spec import ScenarioError
from .taskspec import TaskSpec
from .world import World, wait_sim


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


class Simulation:
    """`coalition_node` + a `World` (the living fleet) + a `Record`.

    Times are simulated seconds; at `speed` K the node's `stale_after_s`
    (given here in simulated seconds) and `status_period_s` (1 simulated
    second) are divided by K, and the fleet publishes battery and pose five
    times per staleness window (at most every 0.5 s, at least every 0.05 s
    of wall time). `answer_within` (task id pattern -> simulated seconds):
    the world does not move past that long after a matching request until
    its answer arrives (see `clock.SimClock.hold`)."""

    def __init__(self, robots: Sequence[Robot], speed: float = 1.0, stale_after_s: float = 30.0,
                 battery: Optional[BatteryModel] = None, node_params: Optional[Dict[str, object]] = None,
                 out_dir=None, seed: int = 1, namespace: str = "/",
                 answer_within: Optional[Dict[str, float]] = None):
        if not robots:
            raise ScenarioError("fleet: no robots")
        if not stale_after_s > 0:
            raise ScenarioError(f"sim.stale_after_s: must be > 0, got {stale_after_s}")
        self.robots = list(robots)
        self.answer_within = dict(answer_within or {})
        self.clock = SimClock(speed)
        self.stale_after_s = float(stale_after_s)
        self.battery = battery or BatteryModel()
        self.node_params = dict(node_params or {})
        self.seed = int(seed)
        self.out_dir = Path(out_dir) if out_dir else REPO_ROOT / "target" / "scenarios" / "api"
        self.namespace = namespace
        self.record = Record()
        self.session: Optional[RosSession] = None
        self.rig: Optional[Rig] = None
        self.world: Optional[World] = None

    # -- life cycle --------------------------------------------------------------------
    def node_args(self) -> List[str]:
        k = self.clock.speed
        params = {"stale_after_s": self.stale_after_s / k, "status_period_s": max(0.05, min(1.0, 1.0 / k)),
                  "seed": self.seed}
        params.update(self.node_params)
        args: List[str] = []
        for name, value in params.items():
            args += ["-p", f"{name}:={_param_text(value)}"]
        if self.namespace != "/":
            args += ["-r", f"__ns:={self.namespace}"]
        return args

    def start(self, timeout: float = 60.0) -> "Simulation":
        """Start the node and the fleet, wait until the node knows every robot,
        then start the simulated clock (time 0) and the world."""
        if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
            raise ScenarioError("refusing to run outside a loopback-only setting: run through "
                                "launch_scripts/netns_run.sh (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.session = RosSession(name="coalition_sim")
        self.rig = Rig(self.session, self.out_dir, self.namespace)
        self.rig.start_node(self.node_args(), defaults=False)
        wall_stale = self.clock.wall(self.stale_after_s)
        period = max(0.05, min(0.5, wall_stale / 5.0))
        self.rig.fleet = FleetSimulator(self.session, self.robots, self.namespace, period_s=period).start()
        self.rig.wait_ready(timeout)
        self.world = World(self.rig.fleet, self.rig.outputs, self.rig.tasks, self.clock, self.record,
                           self.battery, self.answer_within)
        self.clock.start()
        self.world.start()
        self.world.snapshot("start")
        return self

    def close(self) -> None:
        """Stop the world, the fleet and the node (a node that does not exit
        cleanly on SIGINT raises), and the rclpy session."""
        try:
            if self.world is not None:
                self.world.snapshot("end")
                self.world.stop()
            if self.rig is not None:
                self.rig.close()
        finally:
            if self.rig is not None and self.rig.node is not None:
                self.rig.node.kill()
            if self.session is not None:
                self.session.close()
                self.session = None

    def __enter__(self) -> "Simulation":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def node_log(self) -> Optional[Path]:
        return self.rig.node.log_path if self.rig and self.rig.node else None

    def now(self) -> float:
        """Simulated seconds since start."""
        return self.clock.now()

    # -- requests and waits ------------------------------------------------------------
    def send(self, task: TaskSpec) -> None:
        self.world.send(task)

    def wait_answer(self, task_id: str, sim_seconds: float = 120.0) -> Answer:
        """The node's first answer (revision 0) to `task_id`."""
        return wait_sim(self.world, lambda: self.record.first_answer(task_id), sim_seconds,
                        f"the answer to {task_id!r}")

    def wait_revision(self, task_id: str, revision: int = 1, sim_seconds: float = 120.0) -> Answer:
        """The answer of `task_id` with this revision number (a repair)."""
        def found():
            return next((a for a in self.record.answers_for(task_id) if a.revision == revision), None)
        return wait_sim(self.world, found, sim_seconds, f"revision {revision} of {task_id!r}")

    def wait_completed(self, task_id: str, sim_seconds: float = 1200.0) -> float:
        """The simulated time at which the fleet finished `task_id`'s work."""
        return wait_sim(self.world, lambda: self.record.completed.get(task_id), sim_seconds,
                        f"{task_id!r} completed")

    def wait_settled(self, sim_seconds: float) -> None:
        """Until every task is answered and none is being worked."""
        wait_sim(self.world, self.world.settled, sim_seconds, "every task answered and finished")

    def members(self, task_id: str) -> List[str]:
        """The current members of `task_id` (latest revision)."""
        with self.world.lock:
            run = self.world.runs.get(task_id)
            return list(run.members) if run else []

    def position(self, robot_id: str) -> List[float]:
        with self.world.lock:
            return list(self.world.robots[robot_id].robot.position)

    # -- faults and operator events ----------------------------------------------------
    def pick(self, task_id: str, count: int = 1, travelling: bool = True) -> List[str]:
        """Members to hit with a fault (farthest from the target first)."""
        return self.world.pick(task_id, count, travelling)

    def silence(self, robot_id: str) -> None:
        self.world.silence(robot_id)

    def fail(self, robot_id: str) -> None:
        self.world.fail(robot_id)

    def resume(self, robot_id: str) -> None:
        self.world.resume(robot_id)

    def cancel(self, task_id: str) -> None:
        self.world.operator(task_id, TaskEvent.CANCELLED)

    def complete(self, task_id: str) -> None:
        self.world.operator(task_id, TaskEvent.COMPLETED)

    def set_params(self, **values) -> None:
        """Set node parameters over the parameter services (ros2 param set)."""
        client = ParamClient(self.session, names.fully_qualified_node_name(self.namespace))
        client.wait_ready()
        results = client.set(**values)
        bad = {n: why for n, (ok, why) in results.items() if not ok}
        if bad:
            raise ScenarioError(f"set_param refused by the node: {bad}")

    def snapshot(self, label: str) -> None:
        """A map picture of this moment for the report."""
        self.world.snapshot(label)

    def snapshot_at(self, sim_t: float, label: str) -> None:
        self.world.snapshot_later(sim_t, label)
