"""TaskEvent COMPLETED / FAILED / CANCELLED releases a task's members back to
IDLE, each with a published transition (spec: Behaviour)."""

import pytest

from coalition_msgs.msg import CoalitionAssignment, TaskEvent

from harness import BUSY, IDLE, describe_transition, generate_robots, make_request
from harness.checks import assert_status

N = 30


@pytest.fixture
def ready(rig):
    rig.start_node()
    rig.start_fleet(generate_robots(N, seed=41))
    rig.wait_ready()
    return rig


def assign(rig, task_id):
    """A coalition of at least two robots (4 units of sensing kind 0 need two
    robots: at most 3 each), all BUSY."""
    req = make_request(task_id, [("s", [4, 0, 0], [0, 1, 0])], max_robots=6, min_battery=0.0)
    a = rig.solve_settled(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert len(a.robot_ids) >= 2
    rig.outputs.wait_status_counts(busy=len(a.robot_ids), allocated=0, tasks_active=1)
    return a


@pytest.mark.parametrize("event", [TaskEvent.COMPLETED, TaskEvent.FAILED, TaskEvent.CANCELLED],
                         ids=["completed", "failed", "cancelled"])
def test_event_releases_every_member(ready, event):
    a = assign(ready, "t-event")
    mark = ready.outputs.states.mark()
    ready.tasks.send_event("t-event", event)  # no robot ids: every member
    for rid in a.robot_ids:
        t = ready.outputs.wait_transition(rid, BUSY, IDLE, since=mark)
        assert t.task_id == "t-event", describe_transition(t)
    ready.outputs.wait_status_counts(idle=N, busy=0, allocated=0, tasks_active=0)
    others = [describe_transition(t) for t in ready.outputs.transitions(since=mark)
              if t.robot_id not in a.robot_ids]
    assert not others, f"robots outside the task moved: {others}"


def test_event_with_robot_ids_releases_only_those(ready):
    a = assign(ready, "t-partial")
    released, kept = a.robot_ids[0], list(a.robot_ids[1:])
    mark = ready.outputs.states.mark()
    ready.tasks.send_event("t-partial", TaskEvent.CANCELLED, [released])
    ready.outputs.wait_transition(released, BUSY, IDLE, since=mark)
    status_mark = ready.outputs.status.mark()
    ready.outputs.wait_status_counts(since=status_mark, busy=len(kept), idle=N - len(kept), tasks_active=1)
    moved = [describe_transition(t) for t in ready.outputs.transitions(since=mark) if t.robot_id != released]
    assert not moved, f"members not named in the event moved: {moved}"


def test_released_robots_are_candidates_again(ready):
    assign(ready, "t-first")
    ready.tasks.send_event("t-first", TaskEvent.COMPLETED)
    ready.outputs.wait_status_counts(idle=N, busy=0, tasks_active=0)
    b = ready.solve(make_request("t-second", [("s", [1, 0, 0], [0, 0, 0])], min_battery=0.0))
    assert_status(b, CoalitionAssignment.ASSIGNED)
    assert b.candidates == N, f"after COMPLETED all {N} robots are candidates, got {b.candidates}"
