"""The node on a graph that uses Eclipse Cyclone DDS: a pure Cyclone DDS
participant (harness.cyclone, no rclpy) sees the node's endpoints with their
ROS 2 type names and QoS, drives a fleet, and gets ASSIGNED / INFEASIBLE /
REJECTED answers, releases, a large request and answer in fragments, a late
transient-local reader's history, RViz markers, and for every robot an
unbroken chain of state transitions over bursts that fragment; at loopback's
MTU and at a real network's (1500, so DDS cuts datagrams as between hosts).

A volatile Cyclone reader lost a transition of the node's first burst at MTU
1500 while RustDDS's HEARTBEATs announced samples not sent yet
(patches/README.md); the chain check is what caught it."""

from __future__ import annotations

import subprocess

import pytest

from harness import NodeProcess, generate_robots
from harness.cyclone import (CoalitionAssignment, CycloneFleet, CycloneSession, FleetStatus, Header, MarkerArray,
                             Point, RobotStateTransition, SubTask, TaskEvent, TaskRequest, dds_topic, endpoints_of,
                             qos)
from harness.session import next_domain_id
from cyclonedds.core import Policy

ASSIGNED, INFEASIBLE, REJECTED = 0, 1, 2
IDLE, ALLOCATED, BUSY = 0, 1, 2
COMPLETED = 0
ROBOTS = 50
WAIT = 60.0

# topic -> (the node's side, type, reliable, transient local)
ENDPOINTS = {
    "fleet/capabilities": ("sub", "RobotCapabilities", True, True),
    "fleet/battery": ("sub", "RobotBattery", False, False),
    "fleet/pose": ("sub", "RobotPose", False, False),
    "coalition/task_requests": ("sub", "TaskRequest", True, False),
    "coalition/task_events": ("sub", "TaskEvent", True, False),
    "coalition/assignments": ("pub", "CoalitionAssignment", True, True),
    "coalition/robot_states": ("pub", "RobotStateTransition", True, False),
    "coalition/fleet_status": ("pub", "FleetStatus", True, True),
    "coalition/robot_states_snapshot": ("pub", "RobotStateSnapshot", True, True),
}


def _lo_mtu() -> int:
    out = subprocess.run(["ip", "-o", "link", "show", "lo"], check=True, capture_output=True, text=True).stdout
    words = out.split()
    return int(words[words.index("mtu") + 1])


@pytest.fixture(params=[65536, 1500], ids=["mtu65536", "mtu1500"])
def mtu(request):
    """Loopback's MTU for the test (the test namespace's own lo), restored after."""
    before = _lo_mtu()
    subprocess.run(["ip", "link", "set", "lo", "mtu", str(request.param)], check=True)
    try:
        yield request.param
    finally:
        subprocess.run(["ip", "link", "set", "lo", "mtu", str(before)], check=True)


def request(task_id: str, sensing, actuating, **kw) -> TaskRequest:
    subtasks = kw.pop("subtasks", None) or [SubTask("s0", list(map(float, sensing)), list(map(float, actuating)))]
    return TaskRequest(Header(), task_id, Point(500.0, 500.0, 0.0), subtasks, [], **kw)


def chain_breaks(transitions) -> list:
    """Robots whose transitions, in arrival order, do not chain (each starts
    where the previous ended, the first from IDLE)."""
    last, breaks = {}, []
    for t in transitions:
        prev = last.get(t.robot_id, IDLE)
        if t.from_state != prev:
            breaks.append(f"{t.robot_id}: {t.from_state}->{t.to_state} after state {prev}")
        last[t.robot_id] = t.to_state
    return breaks


def check_discovery(cy: CycloneSession) -> None:
    def problems():
        pubs, subs = endpoints_of(cy.publications, "rt/"), endpoints_of(cy.subscriptions, "rt/")
        out = []
        for rel, (side, type_name, reliable, transient) in ENDPOINTS.items():
            e = (subs if side == "sub" else pubs).get(f"rt/{rel}")
            if e is None:
                out.append(f"no {side} on rt/{rel}")
                continue
            if e.type_name != f"coalition_msgs::msg::dds_::{type_name}_":
                out.append(f"rt/{rel}: type {e.type_name}")
            if isinstance(e.qos[Policy.Reliability], Policy.Reliability.Reliable) != reliable:
                out.append(f"rt/{rel}: reliability {e.qos[Policy.Reliability]}")
            if (e.qos[Policy.Durability] == Policy.Durability.TransientLocal) != transient:
                out.append(f"rt/{rel}: durability {e.qos[Policy.Durability]}")
        if "ros_discovery_info" not in endpoints_of(cy.publications, "ros_discovery_info"):
            out.append("no ros_discovery_info publisher")
        return out

    try:
        cy.wait_until(lambda: not problems(), WAIT, "the node's endpoints")
    except AssertionError as e:
        raise AssertionError(f"{e}: {problems()}") from None


class Graph:
    """The Cyclone DDS side of one test: readers of the node's outputs,
    writers of its inputs, the fleet."""

    def __init__(self, cy: CycloneSession, robots):
        self.cy = cy
        self.robots = {r.id: r for r in robots}
        self.states = cy.reader(dds_topic("/", "coalition/robot_states"), RobotStateTransition, qos(10000))
        self.answers = cy.reader(dds_topic("/", "coalition/assignments"), CoalitionAssignment,
                                 qos(100, transient_local=True))
        self.status = cy.reader(dds_topic("/", "coalition/fleet_status"), FleetStatus, qos(1, transient_local=True))
        self.markers = cy.reader(dds_topic("/", "coalition/markers"), MarkerArray, qos(1000))
        self.tasks = cy.writer(dds_topic("/", "coalition/task_requests"), TaskRequest, qos(100))
        self.events = cy.writer(dds_topic("/", "coalition/task_events"), TaskEvent, qos(100))
        self.fleet = CycloneFleet(cy, robots)
        self.assigned = []

    def start_fleet(self) -> None:
        self.fleet.start()
        n = len(self.robots)
        self.cy.wait_until(lambda: any(s.robots_known == n and s.idle == n for s in self.status.items), WAIT,
                           "a fleet status of every robot known and idle")
        start_round = self.fleet.rounds
        self.cy.wait_until(lambda: self.fleet.rounds >= start_round + 2, WAIT, "two more fleet rounds")

    def answer(self, task_id):
        found = [a for a in self.answers.items if a.task_id == task_id]
        return found[-1] if found else None

    def send_all(self, msgs) -> dict:
        """Send every request at once (a burst); task id -> its answer."""
        for m in msgs:
            self.tasks.write(m)
        self.cy.wait_until(lambda: all(self.answer(m.task_id) for m in msgs), WAIT,
                           f"answers to {[m.task_id for m in msgs]}")
        got = {m.task_id: self.answer(m.task_id) for m in msgs}
        for a in got.values():
            assert set(a.robot_ids) <= set(self.robots), a.robot_ids
        self.assigned += [a for a in got.values() if a.status == ASSIGNED]
        return got

    def wait_members_busy(self) -> None:
        """Every member of every ASSIGNED answer went IDLE->ALLOCATED->BUSY."""
        def moves(a):
            return {(t.robot_id, t.from_state, t.to_state) for t in self.states.items if t.task_id == a.task_id}

        def done():
            return all(moves(a) >= {(r, f, t) for r in a.robot_ids for f, t in ((IDLE, ALLOCATED), (ALLOCATED, BUSY))}
                       for a in self.assigned)
        self.cy.wait_until(done, WAIT, "every member's IDLE->ALLOCATED->BUSY")

    def release_all(self) -> None:
        """Every task completed: every member back to IDLE."""
        for a in self.assigned:
            self.events.write(TaskEvent(Header(), a.task_id, COMPLETED, []))
        members = {r for a in self.assigned for r in a.robot_ids}
        self.cy.wait_until(lambda: members <= {t.robot_id for t in self.states.items
                                               if (t.from_state, t.to_state) == (BUSY, IDLE)},
                           WAIT, "every member released to IDLE")

    def wait_picture_of_every_robot(self) -> None:
        def pictures():
            robots = {}
            for msg in self.markers.items:
                for m in msg.markers:
                    if m.ns == "robots":
                        key = (m.header.stamp.sec, m.header.stamp.nanosec)
                        robots[key] = robots.get(key, 0) + len(m.points)
            return robots
        self.cy.wait_until(lambda: len(self.robots) in pictures().values(), WAIT, "a marker picture of every robot")


def first_burst() -> list:
    """Small tasks, a 30 KB request (long sub-task names: its answer is as
    large), an impossible one and an invalid one, all at once."""
    burst = [request(f"t{i}", [1, 0, 0], [0, 1, 0], max_robots=3) for i in range(8)]
    big = [SubTask(f"st{k}-" + "x" * 10000, [1.0 if k == j else 0.0 for j in range(3)], [0.0, 0.0, 0.0])
           for k in range(3)]
    burst.append(request("big", [], [], subtasks=big))
    burst.append(request("impossible", [1000, 0, 0], [0, 0, 0]))
    burst.append(request("bad", [1, 0, 0], [0, 0, 0], weight_time=-1.0))
    return burst


def test_cyclone_dds_graph(mtu, tmp_path):
    domain = next_domain_id()
    cy = CycloneSession(domain)
    node = NodeProcess(["--ros-args", "-p", "status_period_s:=0.2", "-p", "seed:=1", "-p", "markers_rate_hz:=5.0"],
                       domain, tmp_path / "coalition_node.log")
    graph = Graph(cy, generate_robots(ROBOTS, seed=7))
    try:
        check_discovery(cy)
        graph.start_fleet()
        burst = first_burst()
        got = graph.send_all(burst)
        assert got["impossible"].status == INFEASIBLE, got["impossible"]
        assert got["bad"].status == REJECTED and "weight_time" in got["bad"].reason, got["bad"]
        assert got["big"].status == ASSIGNED, got["big"].reason
        assert [s.name for s in got["big"].subtasks] == [s.name for s in burst[8].subtasks]
        assert len(graph.assigned) == 9, [(a.task_id, a.status, a.reason) for a in got.values()]
        graph.wait_members_busy()
        graph.release_all()
        again = graph.send_all([request(f"u{i}", [0, 1, 0], [1, 0, 0], max_robots=3) for i in range(8)])
        assert all(a.status == ASSIGNED for a in again.values()), [(a.task_id, a.reason) for a in again.values()]
        graph.wait_members_busy()
        assert not chain_breaks(graph.states.items), chain_breaks(graph.states.items)

        # A late transient-local reader gets the stored answers.
        late = cy.reader(dds_topic("/", "coalition/assignments"), CoalitionAssignment, qos(100, transient_local=True))
        want = set(got) | set(again)
        cy.wait_until(lambda: want <= {a.task_id for a in late.items}, WAIT, "the late reader's history")
        graph.wait_picture_of_every_robot()
    finally:
        graph.fleet.stop()
        node.stop()


def test_the_cyclone_types_have_the_fields_of_the_msg_files():
    """Each coalition_msgs type of harness.cyclone has a msg/msg/*.msg file
    with exactly its fields, in order (a field added to a message and not here
    makes the node drop every sample of it). Messages the harness never sends
    or reads need no type here."""
    import dataclasses
    import re
    from pathlib import Path

    from harness import cyclone

    msg_dir = Path(__file__).resolve().parents[2] / "msg" / "msg"
    types = [c for c in vars(cyclone).values()
             if dataclasses.is_dataclass(c) and getattr(c, "__idl_typename__", "").startswith("coalition_msgs::")]
    for cls in types:
        path = msg_dir / f"{cls.__name__}.msg"
        assert path.exists(), f"{cls.__idl_typename__}: no {path.name}"
        fields = []
        for line in path.read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            if line and "=" not in line:
                fields.append(re.split(r"\s+", line)[1])
        assert [f.name for f in dataclasses.fields(cls)] == fields, path.name
    assert len(types) >= 10, f"only {len(types)} types found"
