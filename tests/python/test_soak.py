"""Reliability: bad input at volume over DDS: 10,000 random malformed and valid
task requests, robot messages and task events at a steady rate. The node
stays up, every bad request is REJECTED with a reason naming the field that
was broken, and the final fleet state (FleetStatus, and the state every robot
reaches by its published transitions) is exactly what the answers and events
imply. The counts go to results/reliability.md."""

from __future__ import annotations

import math
import random
import time

import pytest

from coalition_msgs.msg import CoalitionAssignment, RobotBattery, RobotCapabilities, RobotPose, TaskEvent

from harness import BUSY, IDLE, describe_assignment, describe_transition, generate_robots, make_request, names
from harness.session import wait_subscribers
from harness.tasks import DIFFERENT, SAME
from harness.results import write_result

TOTAL = 10_000
RATE = 400.0  # messages a second
FLEET = 40
POISON = 10  # robots that only ever send invalid capabilities

# (name, field named by the REJECTED reason, how to break a valid request)
def _empty_id(r):
    r.task_id = ""


def _blank_id(r):
    r.task_id = "   "


def _target_nan(r):
    r.target.x = math.nan


def _target_inf(r):
    r.target.z = -math.inf


def _no_subtasks(r):
    del r.subtasks[:]


def _zero_requirement(r):
    for st in r.subtasks:
        st.sensing = [0.0] * len(st.sensing)
        st.actuating = [0.0] * len(st.actuating)


def _sensing_negative(r):
    r.subtasks[0].sensing = [-1.0, 1.0, 0.0]


def _actuating_inf(r):
    r.subtasks[0].actuating = [math.inf, 0.0, 0.0]


def _sensing_length(r):
    r.subtasks[0].sensing = list(r.subtasks[0].sensing) + [1.0]


def _actuating_length(r):
    r.subtasks[0].actuating = [1.0]


def _relation(r):
    _add_constraint(r, 0, 0, 7)


def _sensor_index(r):
    _add_constraint(r, 9, 0, SAME)


def _actuator_index(r):
    _add_constraint(r, 0, 5, DIFFERENT)


def _max_time(r):
    r.max_time = -1.0


def _max_cost(r):
    r.max_cost = math.nan


def _min_battery(r):
    r.min_battery = 1.5


def _weight_cost(r):
    r.weight_cost = -2.0


def _weight_time(r):
    r.weight_time = math.inf


def _add_constraint(r, s, a, rel):
    from coalition_msgs.msg import LocationalConstraint
    lc = LocationalConstraint()
    lc.sensor, lc.actuator, lc.relation = s, a, rel
    r.locational_constraints = [lc]


BREAKS = [
    (_empty_id, "task_id"), (_blank_id, "task_id"), (_target_nan, "target.x"), (_target_inf, "target.z"),
    (_no_subtasks, "subtasks"), (_zero_requirement, "subtasks"), (_sensing_negative, "subtasks[0].sensing"),
    (_actuating_inf, "subtasks[0].actuating"), (_sensing_length, "subtasks[0].sensing"),
    (_actuating_length, "subtasks[0].actuating"), (_relation, "locational_constraints[0].relation"),
    (_sensor_index, "locational_constraints[0].sensor"), (_actuator_index, "locational_constraints[0].actuator"),
    (_max_time, "max_time"), (_max_cost, "max_cost"), (_min_battery, "min_battery"),
    (_weight_cost, "weight_cost"), (_weight_time, "weight_time"),
]


def valid_request(rng: random.Random, task_id: str):
    subtasks = []
    for k in range(rng.randint(1, 2)):
        s = [float(rng.randint(0, 2)) for _ in range(3)]
        a = [float(rng.randint(0, 1)) for _ in range(3)]
        subtasks.append((f"st{k}", s, a))
    if not any(v for _, s, a in subtasks for v in s + a):
        subtasks[0][1][0] = 1.0
    constraints = [(rng.randint(0, 2), rng.randint(0, 2), rng.choice([SAME, DIFFERENT]))
                   for _ in range(rng.randint(0, 2))]
    weights = rng.choice([(0.0, 0.0, 0.0), (1.0, 0.5, 0.0), (0.2, 0.0, 1.0)])
    return make_request(task_id, subtasks, constraints, target=(rng.uniform(0, 1000), rng.uniform(0, 1000), 0.0),
                        max_robots=rng.randint(0, 4), min_battery=rng.choice([-1.0, 0.0, 0.3]), weights=weights)


class Stream:
    """Publishers of every input topic, and the tally of what was sent."""

    def __init__(self, rig, rng):
        self.rig, self.rng = rig, rng
        node = rig.session.node
        ns = rig.namespace
        self.caps = node.create_publisher(RobotCapabilities, names.topic(ns, names.CAPABILITIES),
                                          names.qos_capabilities(FLEET + POISON))
        self.battery = node.create_publisher(RobotBattery, names.topic(ns, names.BATTERY), names.qos(1000))
        self.pose = node.create_publisher(RobotPose, names.topic(ns, names.POSE), names.qos(1000))
        self.robots = {r.id: r for r in generate_robots(FLEET, seed=123)}
        self.poison = [f"p{i}" for i in range(POISON)]
        self.sent = 0
        self.tally = {}
        self.requests = []  # (task_id, expected REJECTED field or None)
        self.valid_ids = []
        self.completed = set()
        self.failed_named = 0

    def count(self, what):
        self.sent += 1
        self.tally[what] = self.tally.get(what, 0) + 1

    def wait_matched(self):
        for p in (self.caps, self.battery, self.pose):
            wait_subscribers(self.rig.session, p, 1, 15.0)

    # -- robot messages --------------------------------------------------------
    def send_caps(self, rid, valid):
        r = self.robots.get(rid)
        m = RobotCapabilities()
        m.robot_id = rid
        m.sensing = list(r.sensing) if r else [1.0, 1.0, 1.0]
        m.actuating = list(r.actuating) if r else [1.0, 1.0, 1.0]
        m.speed = r.speed if r else 1.0
        m.deployment_cost = r.cost if r else 1.0
        if not valid:
            kind = self.rng.randrange(6)
            if kind == 0:
                m.sensing = list(m.sensing) + [1.0]
            elif kind == 1:
                m.sensing = [math.nan] + list(m.sensing)[1:]
            elif kind == 2:
                m.actuating = [-1.0] + list(m.actuating)[1:]
            elif kind == 3:
                m.speed = 0.0
            elif kind == 4:
                m.deployment_cost = -3.0
            else:
                m.deployment_cost = math.inf
        self.caps.publish(m)
        self.count("capabilities valid" if valid else "capabilities invalid")

    def send_battery(self, rid, valid):
        m = RobotBattery()
        m.robot_id = rid
        m.percentage = self.rng.uniform(0.3, 1.0) if valid else self.rng.choice([1.5, -0.2, math.nan])
        self.battery.publish(m)
        self.count("battery valid" if valid else "battery invalid")

    def send_pose(self, rid, valid):
        m = RobotPose()
        m.robot_id = rid
        r = self.robots.get(rid)
        x, y, z = r.position if r else (1.0, 2.0, 0.0)
        if not valid:
            x = self.rng.choice([math.nan, math.inf])
        m.position.x, m.position.y, m.position.z = float(x), float(y), float(z)
        self.pose.publish(m)
        self.count("pose valid" if valid else "pose invalid")

    def random_robot_message(self):
        u = self.rng.random()
        if u < 0.85:
            rid, valid = self.rng.choice(list(self.robots)), self.rng.random() < 0.75
        elif u < 0.95:
            rid = self.rng.choice(self.poison)
            kind = self.rng.randrange(3)
            # poison robots: capabilities always invalid, battery and pose valid
            [lambda: self.send_caps(rid, False), lambda: self.send_battery(rid, True),
             lambda: self.send_pose(rid, True)][kind]()
            return
        else:
            rid, valid = "", False
        [self.send_caps, self.send_battery, self.send_pose][self.rng.randrange(3)](rid, valid)

    # -- requests and events -----------------------------------------------------
    def random_request(self, k):
        u = self.rng.random()
        if u < 0.5:
            task_id = f"s{k:05d}"
            self.rig.tasks.send(valid_request(self.rng, task_id))
            self.requests.append((task_id, None))
            self.valid_ids.append(task_id)
            self.count("request valid")
        elif u < 0.9 or not self.valid_ids:
            task_id = f"s{k:05d}"
            req = valid_request(self.rng, task_id)
            brk, field = self.rng.choice(BREAKS)
            brk(req)
            self.rig.tasks.send(req)
            self.requests.append((req.task_id, field))
            self.count("request malformed")
        else:
            # the id of an earlier valid request, for a different request
            task_id = self.rng.choice(self.valid_ids)
            req = valid_request(self.rng, task_id)
            req.max_robots = 99
            self.rig.tasks.send(req)
            self.requests.append((task_id, "task_id"))
            self.count("request reusing a task id")

    def random_event(self, assigned):
        u = self.rng.random()
        open_tasks = [t for t in assigned if t not in self.completed]
        if u < 0.55 and open_tasks:
            t = self.rng.choice(open_tasks)
            self.rig.tasks.send_event(t, TaskEvent.COMPLETED)
            self.completed.add(t)
            self.count("event COMPLETED")
        elif u < 0.8 and open_tasks:
            t = self.rng.choice(open_tasks)
            members = assigned[t]
            if members:
                self.rig.tasks.send_event(t, TaskEvent.FAILED, [self.rng.choice(members)])
                self.count("event FAILED naming a member")
            else:
                self.rig.tasks.send_event(t, 9)
                self.count("event malformed")
        else:
            if self.rng.random() < 0.5:
                self.rig.tasks.send_event(self.rng.choice(["nope", "s99999"]), TaskEvent.COMPLETED)
            else:
                self.rig.tasks.send_event(self.rng.choice(self.valid_ids or ["x"]), 9)
            self.count("event malformed")


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_soak_ten_thousand_random_messages(rig):
    rng = random.Random(2024)
    rig.start_node(["-p", "stale_after_s:=120.0", "-p", "population:=20", "-p", "iterations:=10"])
    stream = Stream(rig, rng)
    rig.outputs.wait_matched()
    rig.tasks.wait_matched()
    stream.wait_matched()
    # The fleet first (valid capabilities fix the vector lengths), then poison.
    for rid in stream.robots:
        stream.send_caps(rid, True)
        stream.send_battery(rid, True)
        stream.send_pose(rid, True)
    rig.outputs.wait_status_counts(robots_known=FLEET, idle=FLEET)
    for rid in stream.poison:
        stream.send_caps(rid, False)
    rig.outputs.wait_status_counts(robots_known=FLEET + POISON)

    def assigned_now():
        latest = {}
        for a in rig.outputs.assignments.messages():
            if a.status == CoalitionAssignment.REJECTED:
                continue
            if a.task_id not in latest or a.revision >= latest[a.task_id].revision:
                latest[a.task_id] = a
        return {t: list(a.robot_ids) for t, a in latest.items() if a.robot_ids}

    t0 = time.monotonic()
    next_time = t0
    k = 0
    assigned = {}
    while stream.sent < TOTAL:
        u = rng.random()
        if u < 0.27:
            stream.random_request(k)
            k += 1
        elif u < 0.92:
            stream.random_robot_message()
        else:
            if k % 5 == 0 or not assigned:
                assigned = assigned_now()
            stream.random_event(assigned)
        next_time += 1.0 / RATE
        delay = next_time - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    elapsed = time.monotonic() - t0
    assert rig.node.running, f"the node stopped:\n{rig.node.log_text(60)}"

    # Every request answered once (revision 0; revisions are repairs).
    per_id = {}
    for task_id, _ in stream.requests:
        per_id[task_id] = per_id.get(task_id, 0) + 1

    def answered():
        got = {}
        for a in rig.outputs.assignments.messages():
            if a.revision == 0:
                got[a.task_id] = got.get(a.task_id, 0) + 1
        return all(got.get(t, 0) >= n for t, n in per_id.items())
    rig.session.wait_until(answered, 120.0, f"answers to all {len(stream.requests)} requests")
    # Quiet: no new assignment for 3 s (repairs and retries have settled).
    last = [len(rig.outputs.assignments), time.monotonic()]

    def quiet():
        n = len(rig.outputs.assignments)
        if n != last[0]:
            last[0], last[1] = n, time.monotonic()
        return time.monotonic() - last[1] >= 3.0
    rig.session.wait_until(quiet, 60.0, "no new assignment for 3 s")

    msgs = rig.outputs.assignments.messages()
    answers = {}
    for a in msgs:
        if a.revision == 0:
            answers.setdefault(a.task_id, []).append(a)
    for task_id, n in per_id.items():
        assert len(answers.get(task_id, [])) == n, \
            f"{task_id}: {n} request(s), answers {[describe_assignment(a) for a in answers.get(task_id, [])]}"
    # Rejections name the broken field; valid requests are never rejected.
    taken = {t: 0 for t in per_id}
    rejected = accepted = infeasible = 0
    for task_id, field in stream.requests:
        a = answers[task_id][taken[task_id]]
        taken[task_id] += 1
        if field is None:
            assert a.status != CoalitionAssignment.REJECTED, describe_assignment(a)
            if a.status == CoalitionAssignment.ASSIGNED:
                accepted += 1
            else:
                infeasible += 1
        else:
            assert a.status == CoalitionAssignment.REJECTED, f"expected REJECTED on {field}: {describe_assignment(a)}"
            assert a.reason.startswith(field + ":"), f"reason should name {field!r}: {a.reason!r}"
            rejected += 1

    # The fleet state the answers and events imply.
    latest = {}
    for a in msgs:
        if a.status == CoalitionAssignment.REJECTED:
            continue
        if a.task_id not in latest or a.revision >= latest[a.task_id].revision:
            latest[a.task_id] = a
    members = {}
    owner = {}
    for t, a in latest.items():
        if t in stream.completed or not a.robot_ids:
            continue
        members[t] = list(a.robot_ids)
        for rid in a.robot_ids:
            assert rid not in owner, f"{rid} is in both {owner[rid]} and {t}"
            assert rid in stream.robots, f"{rid} (never valid capabilities) in a coalition: {describe_assignment(a)}"
            owner[rid] = t
    revisions = sum(1 for a in msgs if a.revision > 0 and a.algorithm == "repair")
    # ... and the state each robot reached by its transitions (each one's
    # chain is unbroken: every transition starts where the last one ended).
    def final_states():
        final = {}
        for tr in rig.outputs.states.messages():
            prev = final.get(tr.robot_id)
            assert prev is None or prev[0] == tr.from_state, \
                f"broken chain of {tr.robot_id}: {prev} then {describe_transition(tr)}"
            final[tr.robot_id] = (tr.to_state, tr.task_id)
        return final

    def settled():
        final = final_states()
        return all(final.get(r, (IDLE, ""))[0] == (BUSY if r in owner else IDLE) for r in stream.robots)
    rig.session.wait_until(settled, 10.0, "transitions settled")
    final = final_states()
    for rid in list(stream.robots) + stream.poison:
        state, task = final.get(rid, (IDLE, ""))
        if rid in owner:
            assert (state, task) == (BUSY, owner[rid]), f"{rid}: {final.get(rid)}, member of {owner[rid]}"
        else:
            assert state == IDLE, f"{rid}: {final.get(rid)}, member of nothing"
    status = rig.outputs.wait_status_counts(
        timeout=15.0, robots_known=FLEET + POISON, busy=len(owner), idle=FLEET + POISON - len(owner),
        allocated=0, offline=0, tasks_queued=0, tasks_active=len(members))
    assert rig.node.running
    tally = "\n".join(f"| {k} | {v} |" for k, v in sorted(stream.tally.items()))
    summary = (f"{stream.sent} messages in {elapsed:.1f} s ({stream.sent / elapsed:.0f}/s): "
               f"{len(stream.requests)} requests ({rejected} REJECTED naming the broken field, {accepted} ASSIGNED, "
               f"{infeasible} INFEASIBLE), {revisions} repair revisions; zero crashes; final FleetStatus "
               f"known {status.robots_known}, busy {status.busy}, idle {status.idle}, tasks_active "
               f"{status.tasks_active}, equal to what the answers, events and transitions imply")
    print(summary)
    write_result("soak over DDS", f"""
{summary}.

| input | count |
| --- | --- |
{tally}
""")
