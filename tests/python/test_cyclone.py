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


def test_cyclone_dds_graph(mtu, tmp_path):
    domain = next_domain_id()
    cy = CycloneSession(domain)
    robots = generate_robots(ROBOTS, seed=7)
    by_id = {r.id: r for r in robots}
    node = NodeProcess(["--ros-args", "-p", "status_period_s:=0.2", "-p", "seed:=1", "-p", "markers_rate_hz:=5.0"],
                       domain, tmp_path / "coalition_node.log")
    fleet = None
    try:
        states = cy.reader(dds_topic("/", "coalition/robot_states"), RobotStateTransition, qos(10000))
        answers = cy.reader(dds_topic("/", "coalition/assignments"), CoalitionAssignment,
                            qos(100, transient_local=True))
        status = cy.reader(dds_topic("/", "coalition/fleet_status"), FleetStatus, qos(1, transient_local=True))
        markers = cy.reader(dds_topic("/", "coalition/markers"), MarkerArray, qos(1000))
        tasks = cy.writer(dds_topic("/", "coalition/task_requests"), TaskRequest, qos(100))
        events = cy.writer(dds_topic("/", "coalition/task_events"), TaskEvent, qos(100))
        check_discovery(cy)
        fleet = CycloneFleet(cy, robots).start()
        cy.wait_until(lambda: any(s.robots_known == ROBOTS and s.idle == ROBOTS for s in status.items), WAIT,
                      "a fleet status of every robot known and idle")
        start_round = fleet.rounds
        cy.wait_until(lambda: fleet.rounds >= start_round + 2, WAIT, "two more fleet rounds")

        def answer(task_id):
            found = [a for a in answers.items if a.task_id == task_id]
            return found[-1] if found else None

        def send_all(msgs):
            for m in msgs:
                tasks.write(m)
            return cy.wait_until(lambda: all(answer(m.task_id) for m in msgs) and [answer(m.task_id) for m in msgs],
                                 WAIT, f"answers to {[m.task_id for m in msgs]}")

        # A burst of small tasks (the first burst is the one that lost a transition).
        burst = [request(f"t{i}", [1, 0, 0], [0, 1, 0], max_robots=3) for i in range(8)]
        # A large request (and so answer, 30 KB) in fragments: long sub-task names.
        big = [SubTask(f"st{k}-" + "x" * 10000, [1.0 if k == j else 0.0 for j in range(3)], [0.0, 0.0, 0.0])
               for k in range(3)]
        burst.append(request("big", [], [], subtasks=big))
        burst.append(request("impossible", [1000, 0, 0], [0, 0, 0]))
        burst.append(request("bad", [1, 0, 0], [0, 0, 0], weight_time=-1.0))
        got = send_all(burst)
        by_task = {a.task_id: a for a in got}
        assert by_task["impossible"].status == INFEASIBLE, by_task["impossible"]
        assert by_task["bad"].status == REJECTED and "weight_time" in by_task["bad"].reason, by_task["bad"]
        assert by_task["big"].status == ASSIGNED, by_task["big"].reason
        assert [s.name for s in by_task["big"].subtasks] == [s.name for s in big]
        assigned = [a for a in got if a.status == ASSIGNED]
        assert len(assigned) >= 8, [(a.task_id, a.status, a.reason) for a in got]
        for a in assigned:
            assert set(a.robot_ids) <= set(by_id), a.robot_ids

        def member_moves(a):
            return {(t.robot_id, t.from_state, t.to_state) for t in states.items if t.task_id == a.task_id}

        def all_moved():
            return all(member_moves(a) >= {(r, f, t) for r in a.robot_ids for f, t in ((IDLE, ALLOCATED),
                                                                                         (ALLOCATED, BUSY))}
                       for a in assigned)
        cy.wait_until(all_moved, WAIT, "every member's IDLE->ALLOCATED->BUSY")

        # Release: every task completed, every member back to IDLE.
        for a in assigned:
            events.write(TaskEvent(Header(), a.task_id, COMPLETED, []))
        members = {r for a in assigned for r in a.robot_ids}
        cy.wait_until(lambda: members <= {t.robot_id for t in states.items if t.from_state == BUSY
                                          and t.to_state == IDLE}, WAIT, "every member released to IDLE")
        # A second burst on the released fleet.
        again = send_all([request(f"u{i}", [0, 1, 0], [1, 0, 0], max_robots=3) for i in range(8)])
        again_assigned = [a for a in again if a.status == ASSIGNED]
        assert again_assigned, [(a.task_id, a.reason) for a in again]
        assigned += again_assigned
        cy.wait_until(all_moved, WAIT, "every member's transitions of the second burst")
        assert not chain_breaks(states.items), chain_breaks(states.items)

        # A late transient-local reader gets the stored answers.
        late = cy.reader(dds_topic("/", "coalition/assignments"), CoalitionAssignment,
                         qos(100, transient_local=True))
        want = {a.task_id for a in got + again}
        cy.wait_until(lambda: want <= {a.task_id for a in late.items}, WAIT, "the late reader's history")

        # RViz markers: a picture with every robot.
        def robots_in_a_picture():
            pictures = {}
            for msg in markers.items:
                for m in msg.markers:
                    if m.ns == "robots":
                        key = (m.header.stamp.sec, m.header.stamp.nanosec)
                        pictures[key] = pictures.get(key, 0) + len(m.points)
            return any(n == ROBOTS for n in pictures.values())
        cy.wait_until(robots_in_a_picture, WAIT, "a marker picture of every robot")
    finally:
        if fleet is not None:
            fleet.stop()
        node.stop()
