"""Robots, the fleet generator and the fleet simulator.

The simulator plays the robots' side of the contract: it publishes one
`RobotCapabilities` per robot on `fleet/capabilities` (reliable, transient
local, keep last >= number of robots, so a node started later still gets them
all) and, periodically, a `RobotBattery` and a `RobotPose` per robot on
`fleet/battery` and `fleet/pose`. A robot can be made silent (its periodic
messages stop, so the node should mark it OFFLINE) and resumed.

Periodic publishing runs in a thread of its own, so it goes on whatever the
test is waiting for. Each period is split into batches spread over the period
(at most `batch_size` robots a batch), so that 10,000 robots at 1 Hz are
20,000 messages a second in bursts the node's best-effort readers can take.
"""

from __future__ import annotations

import json
import math
import random
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence

from coalition_msgs.msg import RobotBattery, RobotCapabilities, RobotPose

from . import names
from .session import RosSession, wait_subscribers


def f32(x: float) -> float:
    """`x` rounded to float32, as RobotBattery.percentage carries it."""
    return struct.unpack("f", struct.pack("f", x))[0]


@dataclass
class Robot:
    """One robot of the model (shared/spec/problem.md)."""

    id: str
    sensing: List[float]
    actuating: List[float]
    battery: float
    speed: float
    cost: float
    position: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    @staticmethod
    def from_json(obj: dict) -> "Robot":
        """A robot from a scenario file's `robots` entry."""
        return Robot(
            id=str(obj["id"]),
            sensing=[float(v) for v in obj["sensing"]],
            actuating=[float(v) for v in obj["actuating"]],
            battery=float(obj["battery"]),
            speed=float(obj["speed"]),
            cost=float(obj["cost"]),
            position=[float(v) for v in obj["position"]],
        )

    def to_json(self) -> dict:
        return {
            "id": self.id, "sensing": self.sensing, "actuating": self.actuating,
            "battery": self.battery, "speed": self.speed, "cost": self.cost,
            "position": self.position,
        }


def generate_robots(n: int, seed: int, sensing_kinds: int = 3, actuating_kinds: int = 3,
                    id_prefix: str = "r") -> List[Robot]:
    """`n` robots drawn with problem.md's generator defaults: capability
    quantities uniform integers in 0..=3, battery U[0, 1], speed U[0.5, 2],
    cost U[1, 10], position uniform in 1000 m x 1000 m at z = 0. The same
    seed gives the same robots (random.Random(seed))."""
    rng = random.Random(seed)
    robots = []
    for i in range(n):
        robots.append(Robot(
            id=f"{id_prefix}{i}",
            sensing=[float(rng.randint(0, 3)) for _ in range(sensing_kinds)],
            actuating=[float(rng.randint(0, 3)) for _ in range(actuating_kinds)],
            battery=rng.uniform(0.0, 1.0),
            speed=rng.uniform(0.5, 2.0),
            cost=rng.uniform(1.0, 10.0),
            position=[rng.uniform(0.0, 1000.0), rng.uniform(0.0, 1000.0), 0.0],
        ))
    return robots


def load_scenario(path) -> tuple:
    """(robots, task dict) of a scenario file (problem.md's format)."""
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    return [Robot.from_json(r) for r in data["robots"]], data.get("task")


def write_scenario(path, robots: Sequence[Robot], task: Optional[dict]) -> None:
    """Write a scenario file (problem.md's format)."""
    data = {"robots": [r.to_json() for r in robots]}
    if task is not None:
        data["task"] = task
    with open(path, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=1)


def coalition_supply(robots: Dict[str, Robot], member_ids: Iterable[str]) -> tuple:
    """(sum of sensing, sum of actuating) over the members (paper eqs. 13-14)."""
    members = [robots[i] for i in member_ids]
    r = len(next(iter(robots.values())).sensing)
    d = len(next(iter(robots.values())).actuating)
    s = [math.fsum(m.sensing[j] for m in members) for j in range(r)]
    a = [math.fsum(m.actuating[j] for m in members) for j in range(d)]
    return s, a


class FleetSimulator:
    """Publishes a fleet's capabilities once and its battery and pose
    periodically, in namespace `namespace`."""

    def __init__(self, session: RosSession, robots: Sequence[Robot], namespace: str = "/",
                 period_s: float = 1.0, batch_size: int = 500, reliable_periodic: bool = False):
        if len({r.id for r in robots}) != len(robots):
            raise ValueError("robot ids must be unique")
        self.session = session
        self.robots: Dict[str, Robot] = {r.id: r for r in robots}
        self.namespace = names.normalize_namespace(namespace)
        self.period_s = period_s
        self.batch_size = max(1, batch_size)
        node = session.node
        self.capabilities_pub = node.create_publisher(
            RobotCapabilities, names.topic(namespace, names.CAPABILITIES),
            names.qos_capabilities(len(robots)))
        # A depth that holds a whole batch, so a burst is not cut short locally.
        periodic_qos = names.qos(max(self.batch_size, 10), reliable=reliable_periodic)
        self.battery_pub = node.create_publisher(
            RobotBattery, names.topic(namespace, names.BATTERY), periodic_qos)
        self.pose_pub = node.create_publisher(
            RobotPose, names.topic(namespace, names.POSE), periodic_qos)
        # Messages are built once and only restamped (fast enough for 10k robots).
        self._battery_msgs: Dict[str, RobotBattery] = {}
        self._pose_msgs: Dict[str, RobotPose] = {}
        for r in robots:
            self._rebuild(r)
        self._lock = threading.Lock()
        self._silent: set = set()
        self._rounds = 0  # completed periodic rounds
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    @classmethod
    def from_scenario(cls, session: RosSession, path, namespace: str = "/", **kwargs) -> "FleetSimulator":
        """A simulator of the robots of a scenario file (problem.md's format)."""
        robots, _task = load_scenario(path)
        return cls(session, robots, namespace, **kwargs)

    @classmethod
    def generated(cls, session: RosSession, n: int, seed: int, namespace: str = "/",
                  **kwargs) -> "FleetSimulator":
        """A simulator of `n` robots from `generate_robots(n, seed)`."""
        return cls(session, generate_robots(n, seed), namespace, **kwargs)

    def _rebuild(self, r: Robot) -> None:
        b = RobotBattery()
        b.robot_id = r.id
        b.percentage = float(r.battery)
        p = RobotPose()
        p.robot_id = r.id
        p.position.x, p.position.y, p.position.z = (float(v) for v in r.position)
        self._battery_msgs[r.id] = b
        self._pose_msgs[r.id] = p

    # -- control -----------------------------------------------------------------
    def start(self) -> "FleetSimulator":
        """Publish every robot's capabilities, then start periodic publishing."""
        self.publish_capabilities()
        self._thread = threading.Thread(target=self._run, name="fleet", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None

    def publish_capabilities(self, robot_ids: Optional[Iterable[str]] = None) -> None:
        """Publish RobotCapabilities for the given robots (default: all)."""
        stamp = self.session.node.get_clock().now().to_msg()
        for rid in (self.robots if robot_ids is None else robot_ids):
            r = self.robots[rid]
            msg = RobotCapabilities()
            msg.header.stamp = stamp
            msg.robot_id = r.id
            msg.sensing = [float(v) for v in r.sensing]
            msg.actuating = [float(v) for v in r.actuating]
            msg.speed = float(r.speed)
            msg.deployment_cost = float(r.cost)
            self.capabilities_pub.publish(msg)

    def silence(self, robot_id: str) -> None:
        """Stop the periodic messages of one robot (it goes silent)."""
        with self._lock:
            self._silent.add(robot_id)

    def resume(self, robot_id: str) -> None:
        """Resume the periodic messages of a silenced robot, at once."""
        with self._lock:
            self._silent.discard(robot_id)
        self._publish_periodic([robot_id])

    def update(self, robot_id: str, position: Optional[Sequence[float]] = None,
               battery: Optional[float] = None) -> None:
        """Change a robot's position and/or battery level (sent from its next
        periodic message on): a moving robot's pose."""
        with self._lock:
            r = self.robots[robot_id]
            if position is not None:
                r.position = [float(v) for v in position]
            if battery is not None:
                r.battery = float(battery)
            self._rebuild(r)

    def is_silent(self, robot_id: str) -> bool:
        with self._lock:
            return robot_id in self._silent

    def set_battery(self, robot_id: str, battery: float) -> None:
        """Change a robot's battery level (sent from its next message on)."""
        with self._lock:
            self.robots[robot_id].battery = battery
            self._rebuild(self.robots[robot_id])

    @property
    def rounds(self) -> int:
        """Number of completed periodic rounds (every robot published once)."""
        with self._lock:
            return self._rounds

    def wait_rounds(self, count: int, timeout: float) -> None:
        """Wait until `count` more periodic rounds have completed."""
        target = self.rounds + count
        self.session.wait_until(lambda: self.rounds >= target, timeout,
                                f"{count} fleet publishing round(s)")

    def wait_matched(self, timeout: float = 15.0) -> None:
        """Wait until the node's readers of all three fleet topics are matched."""
        for pub in (self.capabilities_pub, self.battery_pub, self.pose_pub):
            wait_subscribers(self.session, pub, 1, timeout)

    # -- publishing ----------------------------------------------------------------
    def _publish_periodic(self, robot_ids: Iterable[str]) -> None:
        stamp = self.session.node.get_clock().now().to_msg()
        with self._lock:
            silent = set(self._silent)
            batch = [(self._battery_msgs[i], self._pose_msgs[i]) for i in robot_ids if i not in silent]
        for b, p in batch:
            b.header.stamp = stamp
            p.header.stamp = stamp
            self.battery_pub.publish(b)
            self.pose_pub.publish(p)

    def _run(self) -> None:
        ids = list(self.robots)
        batches = [ids[i:i + self.batch_size] for i in range(0, len(ids), self.batch_size)]
        slot = self.period_s / len(batches)
        next_time = time.monotonic()
        while not self._stop.is_set():
            for batch in batches:
                if self._stop.is_set() or not self.session.context.ok():
                    return
                self._publish_periodic(batch)
                # Keep the schedule: the next batch is due one slot later.
                next_time += slot
                delay = next_time - time.monotonic()
                if delay < 0:  # fell behind: do not try to catch up in a burst
                    next_time = time.monotonic()
                elif self._stop.wait(delay):
                    return
            with self._lock:
                self._rounds += 1
            self.session.notify()
