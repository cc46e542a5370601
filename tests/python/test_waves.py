"""Requests published together are planned as one wave; a critical request
takes robots from routine tasks (preemption), which get new revisions; a
deadline no coalition meets is INFEASIBLE with the earliest arrival found."""

from coalition_msgs.msg import CoalitionAssignment

from harness import ALLOCATED, BUSY, IDLE, Robot, generate_robots, make_request
from harness.checks import assert_covers, assert_status

NEED = [("s", [1, 0, 0], [0, 1, 0])]


def line_robots(n, x0=0.0):
    """`n` alike robots on a line (one sensing unit of kind 0, one actuating
    unit of kind 1), robot i at x = x0 + 10 i."""
    return [Robot(id=f"p{i}", sensing=[1.0, 0.0, 0.0], actuating=[0.0, 1.0, 0.0], battery=0.9,
                  speed=1.0, cost=1.0, position=[x0 + 10.0 * i, 0.0, 0.0]) for i in range(n)]


def test_requests_published_together_are_one_wave(rig):
    # A window long enough that the publishing loop's gaps stay inside it.
    rig.start_node(["-p", "planning_window_s:=0.5"])
    rig.start_fleet(generate_robots(80, seed=71))
    rig.wait_ready()
    mark = rig.outputs.assignments.mark()
    requests = {}
    for k in range(8):
        req = make_request(f"t-wave-{k}", [("s", [2, 0, 0], [0, 2, 0])], min_battery=0.0,
                           target=(120.0 * k, 900.0 - 100.0 * k, 0.0), priority=k % 3)
        requests[req.task_id] = req
        rig.tasks.send(req)
    answers = {t: rig.outputs.wait_assignment(t, timeout=60.0, since=mark) for t in requests}
    owner = {}
    for task_id, a in answers.items():
        assert_status(a, CoalitionAssignment.ASSIGNED)
        assert_covers(a, requests[task_id], rig.robots)
        assert "planned together with the 7 other request(s)" in a.reason, a.reason
        assert a.algorithm == "planner", a.algorithm
        for rid in a.robot_ids:
            assert rid not in owner, f"{rid} is in both {owner[rid]} and {task_id}"
            owner[rid] = task_id
    rig.outputs.wait_status_counts(busy=len(owner), tasks_active=len(requests), tasks_queued=0)
    again = rig.outputs.assignments.messages(mark)
    assert len([a for a in again if a.revision == 0]) == len(requests), "each request answered once"


def test_a_critical_request_preempts_routine_tasks(rig):
    rig.start_node()
    rig.start_fleet(line_robots(6))
    rig.wait_ready()
    routine = [make_request(f"t-routine-{k}", [("s", [3, 0, 0], [0, 3, 0])], min_battery=0.0,
                            target=(0.0, 0.0, 0.0)) for k in range(2)]
    first = {}
    for req in routine:
        a = rig.solve_settled(req)
        assert_status(a, CoalitionAssignment.ASSIGNED)
        first[req.task_id] = set(a.robot_ids)
    rig.outputs.wait_status_counts(busy=6, idle=0)
    states = rig.outputs.states.mark()
    mark = rig.outputs.assignments.mark()
    critical = make_request("t-critical", [("s", [2, 0, 0], [0, 2, 0])], min_battery=0.0,
                            target=(0.0, 0.0, 0.0), priority=5)
    rig.tasks.send(critical)
    a = rig.outputs.wait_assignment("t-critical", since=mark)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert "preemption" in a.reason, a.reason
    taken = set(a.robot_ids)
    losers = [t for t, members in first.items() if members & taken]
    assert losers, "the critical task took robots of a routine task"
    for task_id in losers:
        rev = rig.outputs.assignments.wait_for(lambda m, t=task_id: m.task_id == t and m.revision == 1,
                                               30.0, f"revision 1 of {task_id}", since=mark)
        assert "t-critical" in rev.reason, rev.reason
        assert not (set(rev.robot_ids) & taken), "a robot in two coalitions"
        assert_status(rev, CoalitionAssignment.INFEASIBLE)  # no idle robot, the other routine task's equal priority
    for rid in taken:
        rig.outputs.wait_transition(rid, BUSY, IDLE, since=states)
        t = rig.outputs.wait_transition(rid, ALLOCATED, BUSY, since=states)
        assert t.task_id == "t-critical", t.task_id


def test_an_unreachable_deadline_is_infeasible_with_the_earliest_arrival(rig):
    rig.start_node()
    rig.start_fleet(line_robots(4, x0=100.0))
    rig.wait_ready()
    req = make_request("t-deadline", NEED, min_battery=0.0, target=(0.0, 0.0, 0.0), deadline=50.0)
    a = rig.solve(req)
    assert_status(a, CoalitionAssignment.INFEASIBLE)
    assert "deadline 50 s: the earliest arrival found is 100.0 s" in a.reason, a.reason


def test_a_wave_is_answered_as_coalition_plan_plans_it(rig, tmp_path):
    """The node's answers to a wave equal the plan `coalition plan` makes of
    the same robots and tasks (the same planner, reproducible by its work
    budget), task by task."""
    import json
    import subprocess

    from harness.node_proc import REPO_ROOT

    robots = generate_robots(60, seed=73)
    for r in robots:
        r.battery = 0.9  # exact in float32, so the node's fleet equals the file's
    rig.start_node(["-p", "planning_window_s:=0.5"])
    rig.start_fleet(robots)
    rig.wait_ready()
    tasks = []
    for k in range(6):
        tasks.append({
            "id": f"t-same-{k}", "target": [150.0 * k, 800.0 - 120.0 * k, 0.0], "priority": k % 2,
            "subtasks": [{"name": "a", "sensing": [2.0, 1.0, 0.0], "actuating": [0.0, 1.0, 1.0]},
                         {"name": "b", "sensing": [0.0, 1.0, 2.0], "actuating": [1.0, 0.0, 0.0]}],
            "locational_constraints": [], "max_robots": 10, "max_time": 1e9, "max_cost": 1e9,
            "min_battery": 0.0, "criteria_weights": {"time": 1.0, "cost": 0.0, "robots": 0.0},
            "coverage": "subtasks"})
    scenario = tmp_path / "wave.json"
    by_id = sorted(robots, key=lambda r: r.id)  # the node's snapshot is sorted by id
    scenario.write_text(json.dumps({"robots": [r.to_json() for r in by_id], "tasks": tasks}))
    out = tmp_path / "plan.json"
    # A day's wall-time cap: the plan stops at its work budget alone (the 2 s default could cut it under load).
    subprocess.run([str(REPO_ROOT / "target" / "release" / "coalition"), "plan", str(scenario), "--out", str(out),
                    "--time-limit", "86400"], check=True, capture_output=True)
    plan = {t["id"]: t for t in json.loads(out.read_text())["tasks"]}
    mark = rig.outputs.assignments.mark()
    for t in tasks:
        rig.tasks.send(make_request(t["id"], [(s["name"], s["sensing"], s["actuating"]) for s in t["subtasks"]],
                                    target=t["target"], max_robots=10, max_time=1e9, max_cost=1e9,
                                    min_battery=0.0, weights=(1.0, 0.0, 0.0), coverage="subtasks",
                                    priority=t["priority"]))
    staffed = 0
    for t in tasks:
        a = rig.outputs.wait_assignment(t["id"], timeout=60.0, since=mark)
        line = plan[t["id"]]
        if line["selected"] is None:
            assert_status(a, CoalitionAssignment.INFEASIBLE)
            continue
        staffed += 1
        assert_status(a, CoalitionAssignment.ASSIGNED)
        assert sorted(a.robot_ids) == sorted(line["selected"]["robots"]), t["id"]
        assert abs(a.time - line["selected"]["time"]) <= 1e-6 * max(1.0, a.time), t["id"]
    assert staffed > 0, "the plan staffs some task"
