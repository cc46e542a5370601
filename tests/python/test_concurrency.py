"""Requests that arrive together are queued and answered one by one, in the
order they arrived; a robot is never in two coalitions at once (the model's
exclusivity rule, docs/model.md)."""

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
    # One by one, in arrival order (one publisher, reliable: the order sent).
    order = []
    for a in rig.outputs.assignments.messages(since=mark):
        if a.task_id in requests and a.task_id not in order:
            order.append(a.task_id)
    assert order == list(requests), order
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


def latest_snapshot(chunks):
    """The robots of the highest complete snapshot among `chunks`:
    robot id -> (state, task id), with that snapshot's stamp."""
    by_no = {}
    for c in chunks:
        by_no.setdefault(c.snapshot, {})[c.chunk] = c
    for no in sorted(by_no, reverse=True):
        parts = by_no[no]
        first = next(iter(parts.values()))
        if len(parts) == first.chunks:
            robots = {}
            for c in parts.values():
                assert len(c.robot_ids) == len(c.states) == len(c.task_ids)
                robots.update({r: (s, t) for r, s, t in zip(c.robot_ids, c.states, c.task_ids)})
            assert len(robots) == first.robots
            return robots
    return None


def test_a_late_client_gets_every_robots_state_from_the_snapshot(rig, session):
    """A client that joins after the coalitions were formed reads the latest
    transient-local snapshot: every robot, members BUSY in their task, the
    others IDLE, in chunks of at most 1000 robots."""
    from coalition_msgs.msg import RobotStateSnapshot
    from harness import names as nm

    rig.start_node()
    rig.start_fleet(generate_robots(N, seed=62))
    rig.wait_ready()
    owner = {}
    for k in range(3):
        a = rig.solve(make_request(f"t-snap-{k}", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.0,
                                   target=(100.0 * k, 0.0, 0.0)))
        assert_status(a, CoalitionAssignment.ASSIGNED)
        owner.update({rid: a.task_id for rid in a.robot_ids})
    rig.outputs.wait_status_counts(busy=len(owner), tasks_queued=0)
    late = session.subscribe(RobotStateSnapshot, nm.topic("/", nm.ROBOT_STATES_SNAPSHOT),
                             nm.qos(100, transient_local=True))

    def matches():
        robots = latest_snapshot(late.messages())
        if robots is None or len(robots) != N:
            return False
        return all(robots[r] == ((BUSY, owner[r]) if r in owner else (0, "")) for r in rig.robots)
    session.wait_until(matches, 15.0, "a snapshot with every robot's current state")
    assert late.messages() and all(len(c.robot_ids) <= 1000 for c in late.messages())
