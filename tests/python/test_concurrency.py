"""Requests that arrive together are queued and answered one by one; a robot
is never in two coalitions at once (paper eq. 16)."""

from coalition_msgs.msg import CoalitionAssignment

from harness import ALLOCATED, BUSY, generate_robots, make_request
from harness.checks import assert_covers, assert_status

N = 120
TASKS = 20


def test_concurrent_requests_get_disjoint_coalitions(rig):
    rig.start_node()
    rig.start_fleet(generate_robots(N, seed=61))
    rig.wait_ready()
    mark = rig.outputs.assignments.mark()
    states = rig.outputs.states.mark()
    requests = {}
    # Published back to back, without waiting for any answer.
    for k in range(TASKS):
        req = make_request(f"t-conc-{k:02d}", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.0,
                           target=(50.0 * k, 1000.0 - 50.0 * k, 0.0))
        requests[req.task_id] = req
        rig.tasks.send(req)
    answers = {}
    for task_id in requests:
        answers[task_id] = rig.outputs.wait_assignment(task_id, timeout=60.0, since=mark)
    owner = {}
    for task_id, a in answers.items():
        assert_status(a, CoalitionAssignment.ASSIGNED)
        assert_covers(a, requests[task_id], rig.robots)
        for rid in a.robot_ids:
            assert rid not in owner, f"{rid} is in both {owner[rid]} and {task_id}"
            owner[rid] = task_id
    # Every member went BUSY with its own task id, and the fleet status agrees.
    for rid, task_id in owner.items():
        t = rig.outputs.wait_transition(rid, ALLOCATED, BUSY, since=states)
        assert t.task_id == task_id, f"{rid} BUSY for {t.task_id!r}, assigned to {task_id!r}"
    rig.outputs.wait_status_counts(busy=len(owner), idle=N - len(owner), allocated=0,
                                   tasks_active=TASKS, tasks_queued=0)
