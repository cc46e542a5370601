"""Every validation rule: an invalid request is REJECTED with a reason that
names the field, and nothing about the fleet changes (spec: Behaviour)."""

import math

import pytest

from coalition_msgs.msg import CoalitionAssignment, LocationalConstraint, SubTask

from harness import Rig, SAME, describe_transition, generate_robots, make_request
from harness.checks import assert_status

N = 10
NAN = math.nan
INF = math.inf


@pytest.fixture(scope="module")
def ready(module_session, tmp_path_factory):
    """One node and fleet for the whole module (every request is invalid, so
    the fleet never changes)."""
    rig = Rig(module_session, tmp_path_factory.mktemp("validation"))
    try:
        rig.start_node()
        rig.start_fleet(generate_robots(N, seed=31, id_prefix="v"))
        rig.wait_ready()
        yield rig
    finally:
        try:
            rig.close()
        finally:
            if rig.node is not None:
                rig.node.kill()


def valid_request(task_id):
    """A valid request for the 3 x 3 fleet; each case below breaks one field."""
    return make_request(task_id, [("a", [1, 0, 0], [0, 1, 0]), ("b", [0, 1, 0], [0, 0, 0])],
                        constraints=[(0, 1, SAME)], max_robots=5, max_time=1e9, max_cost=1e9,
                        min_battery=0.0, weights=(1.0, 0.0, 0.0))


def set_subtask(k, field, value):
    def mutate(m):
        setattr(m.subtasks[k], field, value)
    return mutate


def set_constraint(field, value):
    def mutate(m):
        setattr(m.locational_constraints[0], field, value)
    return mutate


def set_field(field, value):
    def mutate(m):
        setattr(m, field, value)
    return mutate


def set_target(axis, value):
    def mutate(m):
        setattr(m.target, axis, value)
    return mutate


def zero_requirements(m):
    for st in m.subtasks:
        st.sensing = [0.0, 0.0, 0.0]
        st.actuating = [0.0, 0.0, 0.0]


def extra_subtask_short(m):
    st = SubTask()
    st.name = "c"
    st.sensing = [1.0]
    st.actuating = [0.0, 0.0, 0.0]
    m.subtasks.append(st)


def second_constraint_bad(m):
    lc = LocationalConstraint()
    lc.sensor, lc.actuator, lc.relation = 0, 5, SAME
    m.locational_constraints.append(lc)


# (case id, mutation, text the reason must contain)
CASES = [
    ("empty-task-id", set_field("task_id", ""), "task_id"),
    ("no-subtasks", set_field("subtasks", []), "subtasks"),
    ("no-positive-requirement", zero_requirements, "subtasks"),
    ("sensing-too-short", set_subtask(0, "sensing", [1.0, 0.0]), "subtasks[0].sensing"),
    ("sensing-too-long", set_subtask(0, "sensing", [1.0, 0.0, 0.0, 0.0]), "subtasks[0].sensing"),
    ("actuating-too-long", set_subtask(0, "actuating", [0.0, 1.0, 0.0, 0.0]), "subtasks[0].actuating"),
    ("second-subtask-length", set_subtask(1, "sensing", [0.0, 1.0]), "subtasks[1].sensing"),
    ("third-subtask-length", extra_subtask_short, "subtasks[2].sensing"),
    ("sensing-nan", set_subtask(0, "sensing", [NAN, 0.0, 0.0]), "subtasks[0].sensing"),
    ("sensing-negative", set_subtask(0, "sensing", [1.0, -1.0, 0.0]), "subtasks[0].sensing"),
    ("actuating-inf", set_subtask(0, "actuating", [0.0, INF, 0.0]), "subtasks[0].actuating"),
    ("actuating-negative", set_subtask(1, "actuating", [0.0, 0.0, -0.5]), "subtasks[1].actuating"),
    ("constraint-sensor-range", set_constraint("sensor", 3), "locational_constraints[0].sensor"),
    ("constraint-actuator-range", set_constraint("actuator", 99), "locational_constraints[0].actuator"),
    ("second-constraint-range", second_constraint_bad, "locational_constraints[1].actuator"),
    ("constraint-relation", set_constraint("relation", 2), "locational_constraints[0].relation"),
    ("weight-time-negative", set_field("weight_time", -1.0), "weight_time"),
    ("weight-cost-nan", set_field("weight_cost", NAN), "weight_cost"),
    ("weight-robots-negative", set_field("weight_robots", -0.1), "weight_robots"),
    ("min-battery-above-one", set_field("min_battery", 1.5), "min_battery"),
    ("min-battery-nan", set_field("min_battery", NAN), "min_battery"),
    ("target-nan", set_target("x", NAN), "target"),
    ("target-inf", set_target("z", -INF), "target"),
    ("max-time-negative", set_field("max_time", -1.0), "max_time"),
    ("max-cost-nan", set_field("max_cost", NAN), "max_cost"),
]


def test_unbroken_request_is_valid(ready):
    """The request the cases below break is itself valid, so each case is
    rejected for its own field. Its requirement is raised beyond the fleet
    (still valid) so that it ends INFEASIBLE and the fleet stays idle."""
    req = valid_request("v-baseline")
    req.subtasks[0].sensing = [1000.0, 0.0, 0.0]
    mark = ready.outputs.states.mark()
    a = ready.solve(req)
    assert a.status == CoalitionAssignment.INFEASIBLE, \
        f"the unbroken request must be valid (INFEASIBLE here), got status {a.status}: {a.reason!r}"
    # No robot moved for it (the node locks no candidate while it solves).
    ready.outputs.wait_status_counts(idle=N, allocated=0, busy=0)
    moved = [t for t in ready.outputs.transitions(since=mark) if t.task_id == "v-baseline"]
    assert not moved, f"{len(moved)} transitions for an INFEASIBLE answer"


@pytest.mark.parametrize("mutate, field", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_invalid_request_rejected_naming_field(ready, request, mutate, field):
    task_id = f"v-{request.node.callspec.id}"
    req = valid_request(task_id)
    mutate(req)
    states = ready.outputs.states.mark()
    a = ready.solve(req)
    assert_status(a, CoalitionAssignment.REJECTED)
    assert field in a.reason, f"reason {a.reason!r} does not name {field!r}"
    assert not list(a.robot_ids), "a REJECTED answer has no members"
    # The fleet is unchanged: a fleet status published after the answer shows
    # every robot idle, and no transition was published.
    status = ready.outputs.status.mark()
    ready.outputs.wait_status_counts(since=status, robots_known=N, idle=N, allocated=0, busy=0,
                                     tasks_active=0)
    moved = [describe_transition(t) for t in ready.outputs.transitions(since=states)]
    assert not moved, f"an invalid request moved robots: {moved}"
