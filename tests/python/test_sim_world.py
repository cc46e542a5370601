"""The living fleet of coalition_sim (World) without ROS: a stepped clock,
fake fleet publisher, fake outputs and task client. Checks the documented
model: members drive at their speed to the target, the battery drains by
distance and time, a sub-task's work starts only when its team is there, the
simulator reports COMPLETED when all work is done, a repair's new member
drives to the site, and a robot given to two coalitions is reported."""

from __future__ import annotations

import math

import pytest
from coalition_msgs.msg import CoalitionAssignment, SubTaskAssignment, TaskEvent

from coalition_sim.model import BatteryModel, step_towards
from coalition_sim.record import Record
from coalition_sim.spec import ScenarioError
from coalition_sim.taskspec import SubTaskSpec, TaskSpec
from coalition_sim.world import World
from harness.fleet import Robot


class Clock:
    speed = 1.0

    def __init__(self):
        self.t = 0.0

    def now(self):
        return self.t

    def at_monotonic(self, m):
        return m

    def hold(self, key, sim_t):
        """The test sets the time itself: a hold changes nothing."""

    def release(self, key):
        return 0.0


class Collector:
    def __init__(self):
        self.list = []

    def items(self, since=0):
        return list(self.list[since:])


class Outputs:
    def __init__(self):
        self.assignments = Collector()
        self.states = None


class Fleet:
    def __init__(self, robots):
        self.robots = {r.id: r for r in robots}
        self.silent = set()
        self.updates = []

    def update(self, rid, position=None, battery=None):
        self.updates.append((rid, position, battery))

    def silence(self, rid):
        self.silent.add(rid)

    def resume(self, rid):
        self.silent.discard(rid)


class Tasks:
    def __init__(self):
        self.events, self.requests = [], []

    def send_event(self, task_id, event, robot_ids=()):
        self.events.append((task_id, event, list(robot_ids)))

    def send(self, msg):
        self.requests.append(msg)


def robot(rid, x, speed=1.0, battery=1.0):
    return Robot(rid, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], battery, speed, 1.0, [x, 0.0, 0.0])


def answer(task, teams, revision=0, status=CoalitionAssignment.ASSIGNED, term=1):
    a = CoalitionAssignment()
    a.task_id, a.status, a.revision, a.term = task, status, revision, term
    a.robot_ids = sorted(r for ids in teams.values() for r in ids)
    for name, ids in teams.items():
        st = SubTaskAssignment()
        st.name, st.robot_ids, st.covered = name, list(ids), True
        a.subtasks.append(st)
    return a


def make_world(robots, battery=None):
    clock, outputs, tasks, record = Clock(), Outputs(), Tasks(), Record()
    world = World(Fleet(robots), outputs, tasks, clock, record, battery or BatteryModel())
    return world, clock, outputs, tasks, record


def run_until(world, clock, t_end, dt=1.0):
    while clock.t < t_end:
        clock.t = round(clock.t + dt, 9)
        world.step()


def test_step_towards_drives_at_speed_and_stops_on_the_target():
    pos, metres, arrived = step_towards([0.0, 0.0, 0.0], [10.0, 0.0, 0.0], 2.0, 3.0)
    assert pos == [6.0, 0.0, 0.0] and metres == 6.0 and not arrived
    pos, metres, arrived = step_towards(pos, [10.0, 0.0, 0.0], 2.0, 3.0)
    assert pos == [10.0, 0.0, 0.0] and metres == pytest.approx(4.0) and arrived


def test_battery_model_rejects_unknown_and_negative_rates():
    with pytest.raises(ValueError, match="per_meter"):
        BatteryModel.from_dict({"per_meter": 1.0})
    with pytest.raises(ValueError, match="sim.battery.per_metre"):
        BatteryModel.from_dict({"per_metre": -1.0})


def test_members_drive_work_and_the_task_completes_with_the_documented_drain():
    model = BatteryModel(per_metre=1e-3, per_second_moving=1e-3, per_second_working=2e-3,
                         per_second_waiting=0.0, per_second_idle=0.0)
    world, clock, outputs, tasks, record = make_world([robot("a", 90.0), robot("b", 70.0), robot("idle", 50.0)],
                                                      model)
    spec = TaskSpec("t", [100.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0], duration=20.0)])
    world.send(spec)
    outputs.assignments.list.append((0.0, answer("t", {"s": ["a", "b"]})))
    run_until(world, clock, 10.0)
    assert world.robots["a"].state == "there" and world.robots["b"].state == "travel"
    assert world.robots["idle"].robot.position == [50.0, 0.0, 0.0], "an idle robot stays put"
    assert not tasks.events, "no work before the whole team is there"
    run_until(world, clock, 29.0)
    assert not tasks.events, "20 s of work from t = 30 (b arrives then) is not done at 29"
    run_until(world, clock, 51.0)
    assert tasks.events == [("t", TaskEvent.COMPLETED, [])]
    assert record.completed["t"] == pytest.approx(50.0)
    # b: 30 m and 30 s driving, 20 s working.
    assert world.robots["b"].robot.battery == pytest.approx(1.0 - 30 * 1e-3 - 30 * 1e-3 - 20 * 2e-3)
    assert world.robots["a"].state == "idle" and world.robots["a"].robot.position == [100.0, 0.0, 0.0]
    assert record.busy_seconds["b"] == pytest.approx(50.0)


def test_a_repair_member_drives_to_the_site_and_the_silent_one_is_released():
    world, clock, outputs, tasks, record = make_world([robot("a", 80.0), robot("b", 60.0), robot("c", 40.0)])
    world.send(TaskSpec("t", [100.0, 0.0, 0.0], [SubTaskSpec("s", [2, 0, 0], [0, 0, 0], duration=5.0)]))
    outputs.assignments.list.append((0.0, answer("t", {"s": ["a", "b"]})))
    run_until(world, clock, 5.0)
    world.silence("b")
    assert "b" in world.fleet.silent
    run_until(world, clock, 40.0)
    assert world.robots["b"].robot.position == [65.0, 0.0, 0.0], "a silent robot does not move"
    assert not tasks.events, "the team is incomplete: no work"
    outputs.assignments.list.append((40.0, answer("t", {"s": ["a", "c"]}, revision=1)))
    run_until(world, clock, 41.0)
    assert world.robots["b"].task == "" and world.robots["c"].state == "travel"
    run_until(world, clock, 110.0)
    assert record.replacement_arrivals["t"] == [(pytest.approx(100.0), "c")]
    assert tasks.events == [("t", TaskEvent.COMPLETED, [])]
    labels = [s.label for s in record.snapshots]
    assert "repair of t (revision 1)" in labels and "replacement c reached t" in labels
    arrival = next(s for s in record.snapshots if s.label == "replacement c reached t")
    assert arrival.trails["c"][0] == (40.0, 0.0) and arrival.trails["c"][-1] == (100.0, 0.0)


def test_a_failed_member_is_named_in_a_failed_event():
    world, clock, outputs, tasks, _record = make_world([robot("a", 0.0), robot("b", 10.0)])
    world.send(TaskSpec("t", [100.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0])]))
    outputs.assignments.list.append((0.0, answer("t", {"s": ["a", "b"]})))
    run_until(world, clock, 2.0)
    assert world.pick("t", 1, travelling=True) == ["a"], "the member farthest from the target"
    world.fail("a")
    assert tasks.events == [("t", TaskEvent.FAILED, ["a"])] and "a" in world.fleet.silent


def test_an_empty_battery_strands_the_member_and_fails_it():
    model = BatteryModel(per_metre=0.01, per_second_moving=0.0)
    world, clock, outputs, tasks, record = make_world([robot("a", 0.0, battery=0.5)], model)
    world.send(TaskSpec("t", [100.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0])]))
    outputs.assignments.list.append((0.0, answer("t", {"s": ["a"]})))
    run_until(world, clock, 80.0)
    assert world.robots["a"].down == "stranded"
    assert world.robots["a"].robot.position[0] == pytest.approx(50.0, abs=1.0)
    assert tasks.events == [("t", TaskEvent.FAILED, ["a"])]


def test_a_robot_in_two_coalitions_is_reported():
    world, clock, outputs, _tasks, record = make_world([robot("a", 0.0), robot("b", 5.0)])
    for tid in ("t1", "t2"):
        world.send(TaskSpec(tid, [100.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0])]))
    outputs.assignments.list.append((0.0, answer("t1", {"s": ["a"]})))
    outputs.assignments.list.append((0.5, answer("t2", {"s": ["a", "b"]})))
    run_until(world, clock, 1.0)
    assert record.violations and "robot a assigned to t2 while a member of t1" in record.violations[0]


def test_a_task_id_sent_twice_is_refused():
    world, *_ = make_world([robot("a", 0.0)])
    spec = TaskSpec("t", [1.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0])])
    world.send(spec)
    with pytest.raises(ScenarioError, match="requested twice"):
        world.send(spec)
    assert math.isfinite(world.record.requested["t"])


def test_an_infeasible_revision_stalls_the_work_until_a_later_one_restores_it():
    world, clock, outputs, tasks, record = make_world([robot("a", 100.0), robot("b", 100.0), robot("c", 100.0)])
    world.send(TaskSpec("t", [100.0, 0.0, 0.0], [SubTaskSpec("s", [2, 0, 0], [0, 0, 0], duration=10.0)]))
    outputs.assignments.list.append((0.0, answer("t", {"s": ["a", "b"]})))
    run_until(world, clock, 2.0)
    world.silence("b")
    outputs.assignments.list.append((2.0, answer("t", {"s": ["a"]}, revision=1,
                                                  status=CoalitionAssignment.INFEASIBLE)))
    run_until(world, clock, 30.0)
    assert not tasks.events, "no work while the latest revision is INFEASIBLE"
    assert world.robots["a"].task == "t", "the remaining member stays in the task"
    outputs.assignments.list.append((30.0, answer("t", {"s": ["a", "c"]}, revision=2)))
    run_until(world, clock, 45.0)
    assert tasks.events == [("t", TaskEvent.COMPLETED, [])]
    assert 40.0 <= record.completed["t"] <= 42.0


def test_outputs_of_a_lower_term_than_seen_are_ignored():
    """Fencing of a hot standby pair: after the new active's term-2 output, a
    late term-1 answer of the old active (here for another task, and a
    revision of the first) changes nothing; the term-2 republication of an
    answer already applied is the same answer."""
    world, clock, outputs, _tasks, record = make_world([robot("a", 0.0), robot("b", 5.0), robot("c", 9.0)])
    for tid in ("t1", "t2"):
        world.send(TaskSpec(tid, [100.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0])]))
    outputs.assignments.list.append((0.0, answer("t1", {"s": ["a"]}, term=1)))
    outputs.assignments.list.append((0.5, answer("t1", {"s": ["a"]}, term=2)))
    outputs.assignments.list.append((0.6, answer("t2", {"s": ["b"]}, term=1)))
    outputs.assignments.list.append((0.7, answer("t1", {"s": ["c"]}, revision=1, term=1)))
    run_until(world, clock, 1.0)
    assert [(x.task, x.revision) for x in record.answers] == [("t1", 0)]
    assert world.robots["a"].task == "t1" and world.robots["b"].task == "" and world.robots["c"].task == ""
    outputs.assignments.list.append((1.5, answer("t2", {"s": ["c"]}, term=2)))
    run_until(world, clock, 2.0)
    assert [(x.task, x.revision) for x in record.answers] == [("t1", 0), ("t2", 0)]
    assert world.robots["c"].task == "t2" and not record.violations
