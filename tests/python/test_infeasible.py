"""A valid request that no coalition can satisfy is answered INFEASIBLE with a
reason, and no robot moves for it."""

import pytest

from coalition_msgs.msg import CoalitionAssignment

from harness import describe_transition, generate_robots, make_request
from harness.checks import assert_status

N = 20


@pytest.fixture
def ready(rig):
    rig.start_node()
    robots = generate_robots(N, seed=21)
    for r in robots:
        r.battery = 0.8
    rig.start_fleet(robots)
    rig.wait_ready()
    return rig


def assert_all_released(rig, mark, answer):
    """Nobody moved for the task (the node locks no candidate while it
    solves), and the fleet is all idle."""
    rig.outputs.wait_status_counts(idle=N, allocated=0, busy=0, tasks_active=0)
    moved = [describe_transition(t) for t in rig.outputs.transitions(since=mark)]
    assert not moved, f"transitions for an INFEASIBLE answer: {moved}"


def test_requirement_beyond_fleet_is_infeasible(ready):
    """More sensing than the whole fleet has (at most 3 per robot)."""
    mark = ready.outputs.states.mark()
    total = sum(r.sensing[0] for r in ready.robots.values())
    req = make_request("t-toomuch", [("s", [total + 1, 0, 0], [0, 0, 0])], min_battery=0.0)
    a = ready.solve(req)
    assert_status(a, CoalitionAssignment.INFEASIBLE)
    assert a.reason.strip(), "an INFEASIBLE answer must say why"
    assert not list(a.robot_ids)
    assert_all_released(ready, mark, a)


def test_no_candidate_is_infeasible(ready):
    """min_battery above every robot's battery leaves no candidate."""
    mark = ready.outputs.states.mark()
    req = make_request("t-nobattery", [("s", [1, 0, 0], [0, 0, 0])], min_battery=0.95)
    a = ready.solve(req)
    assert_status(a, CoalitionAssignment.INFEASIBLE)
    assert a.candidates == 0
    assert a.reason.strip(), "an INFEASIBLE answer must say why"
    assert_all_released(ready, mark, a)
    assert not ready.outputs.transitions(since=mark), "no candidate: nothing should be locked"


def test_threshold_removes_every_coalition(ready):
    """Every coalition needs >= 2 robots (3 sensing units each at most), but
    max_robots is 1."""
    mark = ready.outputs.states.mark()
    req = make_request("t-maxrobots", [("s", [4, 0, 0], [0, 0, 0])], min_battery=0.0, max_robots=1)
    a = ready.solve(req)
    assert_status(a, CoalitionAssignment.INFEASIBLE)
    assert "max_robots" in a.reason, f"the reason must name the threshold that removed the coalitions: {a.reason!r}"
    assert "(1)" in a.reason, f"the reason must quote the limit max_robots = 1: {a.reason!r}"
    assert_all_released(ready, mark, a)
