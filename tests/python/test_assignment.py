"""A valid request gets a coalition that covers it (spec: Behaviour, a valid
request; problem.md: candidates, objectives, selection, sub-task split)."""

import time

import pytest

from coalition_msgs.msg import CoalitionAssignment

from harness import (ALLOCATED, BUSY, IDLE, Robot, describe_transition, f32, generate_robots, load_scenario,
                     make_request, request_from_scenario, write_scenario)
from harness.checks import assert_covers, assert_objectives, assert_status, assert_subtask_split
from harness.outputs import NodeOutputs

N = 30


def covering_request(task_id="t-cover", **kwargs):
    """Two sub-tasks, a requirement a few of the generated robots can meet."""
    kwargs.setdefault("max_robots", 4)
    kwargs.setdefault("min_battery", 0.0)
    return make_request(task_id, [("search", [2, 1, 0], [0, 0, 1]), ("lift", [0, 0, 0], [1, 0, 0])],
                        target=(400.0, 600.0, 0.0), **kwargs)


def graded_batteries(robots):
    """Batteries 0.1 .. 0.9 in ten steps (none near 0.4 or 0.5)."""
    for i, r in enumerate(robots):
        r.battery = 0.1 + 0.8 * (i % 10) / 9
    return robots


@pytest.fixture
def ready(rig):
    """Node with defaults and a generated fleet of N robots, ready."""
    rig.start_node()
    rig.start_fleet(generate_robots(N, seed=11))
    rig.wait_ready()
    return rig


def test_assignment_covers_request(ready):
    req = covering_request()
    sent = time.monotonic()
    a = ready.solve(req)
    round_trip = time.monotonic() - sent
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert_covers(a, req, ready.robots)
    assert_objectives(a, req, ready.robots)
    assert_subtask_split(a, req, ready.robots)
    assert a.candidates == N, f"min_battery 0: all {N} idle robots are candidates, got {a.candidates}"
    assert a.front_size >= 1
    assert a.algorithm == "qmopso", "the default algorithm is qmopso"
    # The solve is part of the round trip the test saw (a consistency check of
    # the reported time, not a bound on it).
    assert 0.0 < a.solve_seconds <= round_trip, f"solve_seconds {a.solve_seconds} outside (0, {round_trip}]"


def test_members_become_busy(ready):
    states = ready.outputs.states.mark()
    req = covering_request("t-busy")
    a = ready.solve(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    for rid in a.robot_ids:
        t = ready.outputs.wait_transition(rid, ALLOCATED, BUSY, since=states)
        assert t.task_id == "t-busy", describe_transition(t)
    k = len(a.robot_ids)
    ready.outputs.wait_status_counts(busy=k, idle=N - k, allocated=0, tasks_active=1, tasks_queued=0)


@pytest.mark.parametrize("min_battery, threshold", [(0.5, 0.5), (-1.0, 0.4)], ids=["explicit", "node-default"])
def test_min_battery_filters_candidates(rig, min_battery, threshold):
    """Only robots with battery >= min_battery are candidates (< 0: the node's
    default min_battery, 0.4)."""
    rig.start_node()
    rig.start_fleet(graded_batteries(generate_robots(N, seed=12)))
    rig.wait_ready()
    req = make_request("t-battery", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=min_battery)
    a = rig.solve(req)
    expected = sum(1 for r in rig.robots.values() if f32(r.battery) >= threshold)
    assert a.candidates == expected, f"{a.candidates} candidates, expected {expected} with battery >= {threshold}"
    assert_status(a, CoalitionAssignment.ASSIGNED)
    low = [i for i in a.robot_ids if rig.robots[i].battery < threshold]
    assert not low, f"members below min_battery {threshold}: {low}"


def test_transitions_move_only_the_members(rig):
    """Members go IDLE->ALLOCATED->BUSY with the task id when the coalition is
    committed; candidates not selected and non-candidates do not move (the
    node solves on a snapshot of the idle fleet and locks nobody)."""
    rig.start_node()
    rig.start_fleet(graded_batteries(generate_robots(N, seed=13)))
    rig.wait_ready()
    mark = rig.outputs.states.mark()
    req = make_request("t-trans", [("s", [1, 1, 0], [1, 0, 0])], max_robots=3, min_battery=0.5)
    a = rig.solve(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    candidates = {i for i, r in rig.robots.items() if f32(r.battery) >= 0.5}
    assert a.candidates == len(candidates)
    # Two transitions per member.
    rig.outputs.wait_transitions(lambda t: True, 2 * len(a.robot_ids), since=mark,
                                 what="member transitions")
    rig.outputs.wait_status_counts(allocated=0, busy=len(a.robot_ids))
    seqs = rig.outputs.sequences(since=mark)
    assert set(seqs) == set(a.robot_ids), f"robots with transitions {sorted(seqs)} != members {sorted(a.robot_ids)}"
    for rid, seq in seqs.items():
        want = [(IDLE, ALLOCATED), (ALLOCATED, BUSY)]
        assert seq == want, f"{rid}: transitions {seq}, expected {want}"
    wrong = [describe_transition(t) for t in rig.outputs.transitions(since=mark) if t.task_id != "t-trans"]
    assert not wrong, f"transitions without the task id: {wrong}"


# A hand-made scenario whose feasible front in coverage `task` is exactly {a}
# and {c, d}: {c, d} arrives first (6 s), {a} is cheaper (2.0) and smaller
# (1 robot). In coverage `subtasks` {a} cannot staff both sub-tasks alone.
SCENARIO_ROBOTS = [
    Robot("a", [1, 0, 0], [1, 0, 0], 0.9, 1.0, 2.0, [10.0, 0.0, 0.0]),
    Robot("b", [1, 0, 0], [1, 0, 0], 0.9, 2.0, 3.0, [1000.0, 0.0, 0.0]),
    Robot("c", [1, 0, 0], [0, 0, 0], 0.9, 1.0, 1.0, [5.0, 0.0, 0.0]),
    Robot("d", [0, 0, 0], [1, 0, 0], 0.9, 1.0, 1.5, [0.0, 6.0, 0.0]),
]


def scenario_task(weights):
    return {
        "id": "t-scenario", "target": [0.0, 0.0, 0.0],
        "subtasks": [{"name": "search", "sensing": [1, 0, 0], "actuating": [0, 0, 0]},
                     {"name": "lift", "sensing": [0, 0, 0], "actuating": [1, 0, 0]}],
        "locational_constraints": [], "max_robots": 50, "max_time": 1e9, "max_cost": 1e9,
        "min_battery": 0.4, "criteria_weights": weights, "coverage": "task",
    }


def solve_scenario(rig, tmp_path, task):
    """Writes the hand-made fleet and `task` to a scenario file, starts the node
    and that fleet, and sends the file's task: (request, answer)."""
    path = tmp_path / "scenario.json"
    write_scenario(path, SCENARIO_ROBOTS, task)
    robots, task = load_scenario(path)
    rig.start_node()
    rig.start_fleet(robots)
    rig.wait_ready()
    req = request_from_scenario(task)
    return req, rig.solve(req)


@pytest.mark.parametrize("weights, selected", [
    ({"time": 1.0, "cost": 0.0, "robots": 0.0}, ["c", "d"]),
    ({"time": 0.0, "cost": 1.0, "robots": 0.0}, ["a"]),
    ({"time": 0.0, "cost": 0.0, "robots": 1.0}, ["a"]),
], ids=["time", "cost", "robots"])
def test_scenario_file_selection_follows_weights(rig, tmp_path, weights, selected):
    """A fleet and task from a scenario file: PROMETHEE II with the request's
    weights picks the expected member of the two-point front."""
    req, a = solve_scenario(rig, tmp_path, scenario_task(weights))
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert list(a.robot_ids) == selected
    assert a.front_size == 2, f"the feasible front is {{a}} and {{c, d}}, got front_size {a.front_size}"
    assert_objectives(a, req, rig.robots)
    assert_subtask_split(a, req, rig.robots)
    if selected == ["c", "d"]:
        split = {s.name: list(s.robot_ids) for s in a.subtasks}
        assert split == {"search": ["c"], "lift": ["d"]}, split
        assert all(s.covered for s in a.subtasks)


def test_late_subscriber_gets_assignment(ready, session):
    """Assignments are transient local: a subscriber created after the answer
    still receives it."""
    a = ready.solve(covering_request("t-late"))
    assert_status(a, CoalitionAssignment.ASSIGNED)
    late = NodeOutputs(session, "/")
    got = late.wait_assignment("t-late", timeout=15.0)
    assert list(got.robot_ids) == list(a.robot_ids) and got.status == a.status


def test_same_request_twice_same_answer(ready):
    """Re-sending a request re-publishes the stored answer; no second coalition."""
    req = covering_request("t-twice")
    first = ready.solve_settled(req)
    assert_status(first, CoalitionAssignment.ASSIGNED)
    k = len(first.robot_ids)
    ready.outputs.wait_status_counts(busy=k, allocated=0)
    states = ready.outputs.states.mark()
    second = ready.solve(covering_request("t-twice"))
    assert (second.status, list(second.robot_ids), second.time, second.cost) == \
        (first.status, list(first.robot_ids), first.time, first.cost)
    # A fleet status published after the second answer: nothing moved.
    status = ready.outputs.status.mark()
    ready.outputs.wait_status_counts(since=status, busy=k, idle=N - k, allocated=0, tasks_active=1)
    moved = [describe_transition(t) for t in ready.outputs.transitions(since=states)]
    assert not moved, f"the repeated request moved robots: {moved}"


def test_other_request_same_id_rejected(ready):
    """A different request under an answered task id is REJECTED naming task_id,
    and the first coalition stays as it was."""
    first = ready.solve_settled(covering_request("t-dup"))
    assert_status(first, CoalitionAssignment.ASSIGNED)
    k = len(first.robot_ids)
    ready.outputs.wait_status_counts(busy=k, allocated=0)
    states = ready.outputs.states.mark()
    other = make_request("t-dup", [("s", [1, 0, 0], [0, 0, 0])], min_battery=0.0)
    a = ready.solve(other)
    assert_status(a, CoalitionAssignment.REJECTED)
    assert "task_id" in a.reason, f"reason {a.reason!r} does not name task_id"
    status = ready.outputs.status.mark()
    ready.outputs.wait_status_counts(since=status, busy=k, idle=N - k, allocated=0)
    moved = [describe_transition(t) for t in ready.outputs.transitions(since=states)]
    assert not moved, f"the rejected request moved robots: {moved}"


def test_scenario_file_in_subtasks_coverage_staffs_each_sub_task(rig, tmp_path):
    """The same fleet in coverage `subtasks`: {a} alone cannot serve both
    sub-tasks, {a, d} and {a, c} are dominated by {c, d}, so the front is {c, d}
    even under the cost weight, each sub-task with its own member."""
    task = scenario_task({"time": 0.0, "cost": 1.0, "robots": 0.0})
    task["coverage"] = "subtasks"
    req, a = solve_scenario(rig, tmp_path, task)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert list(a.robot_ids) == ["c", "d"]
    assert a.front_size == 1, f"the feasible front is {{c, d}}, got front_size {a.front_size}"
    assert_subtask_split(a, req, rig.robots)
    split = {s.name: list(s.robot_ids) for s in a.subtasks}
    assert split == {"search": ["c"], "lift": ["d"]}, split
