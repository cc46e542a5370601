"""A robot silent on battery and pose for longer than stale_after_s goes
OFFLINE; a new message brings it back to IDLE, or to BUSY if it still belongs
to a task (spec: Behaviour, fleet state). A silent member of a coalition is
repaired out of it, so it comes back IDLE."""

import pytest

from coalition_msgs.msg import CoalitionAssignment

from harness import ALLOCATED, BUSY, IDLE, OFFLINE, describe_transition, generate_robots, make_request
from harness.checks import assert_status

N = 12
STALE_S = 1.0


@pytest.fixture
def ready(rig):
    rig.start_node(["-p", f"stale_after_s:={STALE_S}"])
    rig.start_fleet(generate_robots(N, seed=51), period_s=0.2)
    rig.wait_ready()
    return rig


def test_silent_robot_goes_offline_and_comes_back(ready):
    mark = ready.outputs.states.mark()
    ready.fleet.silence("r3")
    ready.outputs.wait_transition("r3", IDLE, OFFLINE, timeout=10 * STALE_S, since=mark)
    ready.outputs.wait_status_counts(offline=1, idle=N - 1)
    ready.fleet.resume("r3")
    ready.outputs.wait_transition("r3", OFFLINE, IDLE, since=mark)
    ready.outputs.wait_status_counts(offline=0, idle=N)
    others = [describe_transition(t) for t in ready.outputs.transitions(since=mark) if t.robot_id != "r3"]
    assert not others, f"robots that kept publishing moved: {others}"


def test_offline_robot_is_not_a_candidate(ready):
    mark = ready.outputs.states.mark()
    ready.fleet.silence("r5")
    ready.outputs.wait_transition("r5", IDLE, OFFLINE, timeout=10 * STALE_S, since=mark)
    a = ready.solve(make_request("t-offline", [("s", [1, 0, 0], [0, 0, 0])], min_battery=0.0))
    assert a.candidates == N - 1, f"an OFFLINE robot is no candidate: {a.candidates} candidates"
    assert "r5" not in a.robot_ids
    assert_status(a, CoalitionAssignment.ASSIGNED)


def test_silent_member_leaves_its_task_and_comes_back_idle(ready):
    """A silent member is repaired out of its coalition (coalition
    repair, see test_reliability.py): it goes BUSY->OFFLINE, leaves the task
    (OFFLINE->OFFLINE with the task id), the revised assignment no longer lists
    it, and when it is heard again it comes back IDLE."""
    mark = ready.outputs.states.mark()
    a = ready.solve_settled(make_request("t-busy", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3,
                                         min_battery=0.0))
    assert_status(a, CoalitionAssignment.ASSIGNED)
    member = a.robot_ids[0]
    ready.outputs.wait_transition(member, ALLOCATED, BUSY, since=mark)
    answers = ready.outputs.assignments.mark()
    ready.fleet.silence(member)
    ready.outputs.wait_transition(member, BUSY, OFFLINE, timeout=10 * STALE_S, since=mark)
    t = ready.outputs.wait_transition(member, OFFLINE, OFFLINE, since=mark)
    assert t.task_id == "t-busy", describe_transition(t)
    revised = ready.outputs.assignments.wait_for(lambda x: x.task_id == "t-busy" and x.revision == 1, 10.0,
                                                 "the revised assignment", since=answers)
    assert member not in revised.robot_ids
    ready.fleet.resume(member)
    t = ready.outputs.wait_transition(member, OFFLINE, IDLE, since=mark)
    assert t.task_id == "", describe_transition(t)
    ready.outputs.wait_status_counts(offline=0, busy=len(revised.robot_ids), tasks_active=1)
