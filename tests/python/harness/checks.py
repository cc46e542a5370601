"""Assertions shared by the scenario tests: checks of an assignment against
the request and the fleet (shared/spec/problem.md)."""

from __future__ import annotations

import math
from typing import Dict

from coalition_msgs.msg import CoalitionAssignment, TaskRequest

from .fleet import Robot, coalition_supply
from .outputs import describe_assignment
from .tasks import requirement

TOLERANCE = 1e-9


def assert_status(a: CoalitionAssignment, status: int) -> None:
    assert a.status == status, f"unexpected answer: {describe_assignment(a)}"


def assert_covers(a: CoalitionAssignment, request: TaskRequest, robots: Dict[str, Robot]) -> None:
    """The members exist, are listed once and sorted, respect max_robots and
    together supply the task's requirement (S = sum_k S_k, A = sum_k A_k)."""
    ids = list(a.robot_ids)
    assert ids, f"an ASSIGNED answer without members: {describe_assignment(a)}"
    assert len(set(ids)) == len(ids), f"a member listed twice: {ids}"
    assert ids == sorted(ids), f"robot_ids not sorted: {ids}"
    unknown = [i for i in ids if i not in robots]
    assert not unknown, f"members not in the fleet: {unknown}"
    assert a.robot_count == len(ids), f"robot_count {a.robot_count} != {len(ids)} members"
    if request.max_robots:
        assert len(ids) <= request.max_robots, f"{len(ids)} members > max_robots {request.max_robots}"
    need_s, need_a = requirement(request)
    have_s, have_a = coalition_supply(robots, ids)
    for j, (have, need) in enumerate(zip(have_s, need_s)):
        assert have >= need - TOLERANCE, f"sensing[{j}]: members supply {have} < {need} required"
    for j, (have, need) in enumerate(zip(have_a, need_a)):
        assert have >= need - TOLERANCE, f"actuating[{j}]: members supply {have} < {need} required"


def assert_objectives(a: CoalitionAssignment, request: TaskRequest, robots: Dict[str, Robot]) -> None:
    """time = the last member's arrival (distance / speed), cost = the sum of
    the members' deployment costs (problem.md's objectives)."""
    members = [robots[i] for i in a.robot_ids]
    target = (request.target.x, request.target.y, request.target.z)
    time = max(math.dist(m.position, target) / m.speed for m in members)
    cost = math.fsum(m.cost for m in members)
    assert math.isclose(a.time, time, rel_tol=1e-6, abs_tol=1e-6), f"time {a.time} != {time}"
    assert math.isclose(a.cost, cost, rel_tol=1e-6, abs_tol=1e-6), f"cost {a.cost} != {cost}"


def assert_subtask_split(a: CoalitionAssignment, request: TaskRequest, robots: Dict[str, Robot]) -> None:
    """One entry per sub-task in request order; each member serves exactly one
    sub-task; a sub-task marked covered is covered by its own members."""
    names = [st.name for st in request.subtasks]
    assert [s.name for s in a.subtasks] == names, f"sub-tasks {[s.name for s in a.subtasks]} != {names}"
    served = [rid for s in a.subtasks for rid in s.robot_ids]
    assert sorted(served) == sorted(a.robot_ids), \
        f"sub-task members {sorted(served)} are not the members {sorted(a.robot_ids)}, each once"
    for st_req, st in zip(request.subtasks, a.subtasks):
        have_s, have_a = coalition_supply(robots, st.robot_ids) if st.robot_ids else (
            [0.0] * len(st_req.sensing), [0.0] * len(st_req.actuating))
        really = all(h >= n - TOLERANCE for h, n in zip(have_s, st_req.sensing)) and \
            all(h >= n - TOLERANCE for h, n in zip(have_a, st_req.actuating))
        assert st.covered == really, f"sub-task {st.name!r}: covered={st.covered} but its members " \
            f"{list(st.robot_ids)} supply sensing {have_s}, actuating {have_a}"
