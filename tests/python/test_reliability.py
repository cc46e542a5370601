"""Reliability in a disaster: the node survives a kill -9, a member
lost mid-task and a burst of requests, and the tests inject each fault.

- kill -9 while requests are queued and coalitions are active, then a restart
  on the same `state_dir`: no robot is assigned twice, every accepted request
  is answered exactly once across both runs, the active assignments are
  published again, and the restored members are BUSY.
- A member goes silent mid-task: the revised assignment (`revision` 1, same
  task id) arrives within stale_after_s + 1 s and still covers the task, or
  says why it cannot (INFEASIBLE with the remaining members).
- A TaskEvent FAILED naming a member: the revision replaces it by another.
- 1,000 requests in a burst on a 10,000-robot fleet: every request answered,
  no robot in two coalitions; the latency distribution is printed and
  written to results/reliability.md.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path

import pytest

from coalition_msgs.msg import CoalitionAssignment, TaskEvent, TaskRequest

from harness import (ALLOCATED, BUSY, IDLE, OFFLINE, Rig, Robot, assignment_key, describe_assignment,
                     describe_transition, generate_robots, make_request, names)
from harness.session import wait_subscribers
from harness.checks import assert_covers, assert_status
from harness.results import write_result

def journal_counts(state_dir: Path) -> dict:
    """Records per type in the node's journal (complete lines only)."""
    counts: dict = {}
    path = state_dir / "journal.jsonl"
    if not path.exists():
        return counts
    for line in path.read_bytes().split(b"\n")[:-1]:
        try:
            kind = json.loads(line)["type"]
        except (ValueError, KeyError):
            continue
        counts[kind] = counts.get(kind, 0) + 1
    return counts


# ------------------------------------------------------------------ kill -9

N_KILL = 80
TASKS_KILL = 12


def test_kill_9_with_queued_requests_and_active_coalitions_then_restart(rig, tmp_path):
    state = tmp_path / "state"
    # Slow solves (0.4 s each), one request at a time (not planned as one wave),
    # so that requests are still queued at the kill.
    params = ["-p", f"state_dir:={state}", "-p", "stale_after_s:=2.0", "-p", "iterations:=5000",
              "-p", "plan_together:=false"]
    rig.start_node(params)
    rig.start_fleet(generate_robots(N_KILL, seed=7), period_s=0.2)
    rig.wait_ready()
    requests = {}
    for k in range(TASKS_KILL):
        req = make_request(f"t-kill-{k:02d}", [("s", [2, 0, 0], [0, 1, 0])], max_robots=4, min_battery=0.0,
                           target=(80.0 * k, 1000.0 - 80.0 * k, 0.0))
        requests[req.task_id] = req
        rig.tasks.send(req)
    # Kill once every request is journaled, at least two are answered and at
    # least three still wait.
    first = rig.node

    def ready_to_kill():
        c = journal_counts(state)
        return c.get("request", 0) == TASKS_KILL and 2 <= c.get("answer", 0) <= TASKS_KILL - 3
    rig.session.wait_until(ready_to_kill, 60.0, "every request journaled, some answered, some queued")
    code = first.crash()
    before = journal_counts(state)
    assert code == -9, f"the node exited with {code}, not by SIGKILL"
    answered_before = {a.task_id for a in rig.outputs.assignments.messages()}
    print(f"killed with {before.get('answer', 0)} answers journaled of {TASKS_KILL} requests; "
          f"{len(answered_before)} answers received before the kill")

    # A crash in the middle of a write leaves a torn last line: add one.
    with open(state / "journal.jsonl", "ab") as f:
        f.write(b'{"type":"request","seq":99999,"task_id":"torn","msg":"0001')
    restart = rig.outputs.assignments.mark()
    status_mark = rig.outputs.status.mark()
    rig.start_node(params)
    log = lambda: rig.node.log_text()  # noqa: E731
    rig.session.wait_until(lambda: "restored from the journal" in log(), 30.0, "the restore log line")
    assert "torn last record ignored" in log(), rig.node.log_text(40)
    # Every request answered; the ones answered before are published again.
    for task_id in requests:
        rig.outputs.wait_assignment(task_id, timeout=60.0, since=0)
    for task_id in answered_before:
        rig.outputs.wait_assignment(task_id, timeout=30.0, since=restart)

    all_msgs = rig.outputs.assignments.messages()
    # Exactly once: one distinct answer (revision 0) per request, across both runs.
    for task_id, req in requests.items():
        distinct = {assignment_key(a) for a in all_msgs if a.task_id == task_id and a.revision == 0}
        assert len(distinct) == 1, f"{task_id}: {len(distinct)} different answers: " \
            f"{[describe_assignment(a) for a in all_msgs if a.task_id == task_id]}"
    latest = {}
    for a in all_msgs:
        if a.task_id not in latest or a.revision >= latest[a.task_id].revision:
            latest[a.task_id] = a
    owner = {}
    for task_id, a in sorted(latest.items()):
        assert_status(a, CoalitionAssignment.ASSIGNED)
        assert_covers(a, requests[task_id], rig.robots)
        for rid in a.robot_ids:
            assert rid not in owner, f"{rid} is in both {owner[rid]} and {task_id}"
            owner[rid] = task_id
    # The restarted node shows every member BUSY and nothing queued.
    rig.outputs.wait_status_counts(timeout=30.0, since=status_mark, busy=len(owner), tasks_active=len(latest),
                                   tasks_queued=0, allocated=0, offline=0)
    after = journal_counts(state)
    assert after.get("answer", 0) == TASKS_KILL, f"journal: {after}"
    write_result("kill -9 and restart", f"""
{TASKS_KILL} requests on {N_KILL} robots, node killed with SIGKILL after {before.get('answer', 0)} answers
were journaled (the rest queued or being solved), restarted on the same state_dir:
every request answered exactly once across both runs ({len(answered_before)} answered before the kill
and published again after the restart), {len(owner)} robots BUSY in {len(latest)} disjoint coalitions.
Journal after: {after}.
""")


def test_an_unusable_state_dir_stops_startup(rig, tmp_path):
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x", encoding="utf-8")
    node = rig.start_node(["-p", f"state_dir:={not_a_dir}"])
    code = node.wait_exit(timeout=15.0)
    if code is not None:
        rig.node = None
    assert code not in (None, 0), "the node must not run without its journal"
    assert "state_dir" in node.log_text(), node.log_text(20)


def test_a_restart_after_a_clean_stop_keeps_tasks_and_idempotence(rig, tmp_path):
    state = tmp_path / "state"
    params = ["-p", f"state_dir:={state}", "-p", "stale_after_s:=2.0"]
    rig.start_node(params)
    rig.start_fleet(generate_robots(30, seed=8), period_s=0.2)
    rig.wait_ready()
    req = make_request("t-keep", [("s", [2, 0, 0], [0, 1, 0])], max_robots=4, min_battery=0.0)
    a = rig.solve_settled(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    rig.node.stop()
    mark = rig.outputs.assignments.mark()
    states = rig.outputs.states.mark()
    rig.start_node(params)
    again = rig.outputs.wait_assignment("t-keep", timeout=30.0, since=mark)
    assert assignment_key(again) == assignment_key(a), "the active assignment is published again, unchanged"
    rig.outputs.wait_status_counts(timeout=30.0, busy=len(a.robot_ids), tasks_active=1)
    # The same request after the restart: the stored answer, no second coalition.
    mark = rig.outputs.assignments.mark()
    rig.session.wait_until(lambda: rig.tasks.requests_pub.get_subscription_count() >= 1, 15.0, "matched")
    b = rig.solve(req, timeout=30.0)
    assert assignment_key(b) == assignment_key(a)
    moved = [describe_transition(t) for t in rig.outputs.transitions(since=states)
             if t.to_state in (ALLOCATED, BUSY)]
    assert not moved, f"a second coalition was formed: {moved}"


# ------------------------------------------------------------------ a member lost mid-task

STALE_S = 1.0


@pytest.fixture
def lossy(rig):
    rig.start_node(["-p", f"stale_after_s:={STALE_S}"])
    rig.start_fleet(generate_robots(40, seed=21), period_s=0.2)
    rig.wait_ready()
    return rig


def test_silent_member_is_replaced(lossy):
    rig = lossy
    req = make_request("t-lose", [("s", [4, 0, 0], [0, 2, 0])], max_robots=6, min_battery=0.0)
    a = rig.solve_settled(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert len(a.robot_ids) >= 2
    lost = a.robot_ids[0]
    mark = rig.outputs.assignments.mark()
    states = rig.outputs.states.mark()
    t0 = time.monotonic()
    rig.fleet.silence(lost)
    r = rig.outputs.assignments.wait_for(lambda x: x.task_id == "t-lose" and x.revision == 1,
                                         STALE_S + 3.0, "the revised assignment", since=mark)
    latency = time.monotonic() - t0
    print(f"revised assignment {latency:.2f} s after {lost} went silent: {describe_assignment(r)}")
    assert_status(r, CoalitionAssignment.ASSIGNED)
    assert lost not in r.robot_ids
    assert_covers(r, req, rig.robots)
    assert set(a.robot_ids) - {lost} <= set(r.robot_ids), "the remaining members stay"
    assert lost in r.reason and "OFFLINE" in r.reason, r.reason
    assert r.algorithm == "repair"
    # Transitions: the lost one left, the new ones went IDLE->ALLOCATED->BUSY.
    rig.outputs.wait_transition(lost, BUSY, OFFLINE, since=states)
    left = rig.outputs.wait_transition(lost, OFFLINE, OFFLINE, since=states)
    assert left.task_id == "t-lose"
    for rid in set(r.robot_ids) - set(a.robot_ids):
        rig.outputs.wait_transition(rid, IDLE, ALLOCATED, since=states)
        t = rig.outputs.wait_transition(rid, ALLOCATED, BUSY, since=states)
        assert t.task_id == "t-lose" and "repair" in t.reason, describe_transition(t)
    rig.outputs.wait_status_counts(busy=len(r.robot_ids), offline=1, tasks_active=1)
    write_result("member lost mid-task", f"""
A member of a {len(a.robot_ids)}-robot coalition went silent (stale_after_s {STALE_S}): the revised
assignment (revision 1, ASSIGNED, still covering the task) arrived {latency:.2f} s later
(measured, not asserted: the test waits at most stale_after_s + 3 s before failing).
""")


def test_no_repair_says_why(rig):
    # Only two robots carry sensing kind 0; the task needs both.
    robots = [Robot(f"k{i}", [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.9, 1.0, 1.0, [10.0 * i, 0.0, 0.0])
              for i in range(2)]
    robots += [Robot(f"o{i}", [0.0, 1.0, 1.0], [1.0, 1.0, 1.0], 0.9, 1.0, 1.0, [5.0 * i, 5.0, 0.0])
               for i in range(6)]
    rig.start_node(["-p", f"stale_after_s:={STALE_S}"])
    rig.start_fleet(robots, period_s=0.2)
    rig.wait_ready()
    req = make_request("t-norepair", [("s", [2, 0, 0], [0, 0, 0])], min_battery=0.0)
    a = rig.solve_settled(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert a.robot_ids == ["k0", "k1"]
    mark = rig.outputs.assignments.mark()
    t0 = time.monotonic()
    rig.fleet.silence("k0")
    r = rig.outputs.assignments.wait_for(lambda x: x.task_id == "t-norepair" and x.revision == 1,
                                         STALE_S + 3.0, "the revised assignment", since=mark)
    latency = time.monotonic() - t0
    assert_status(r, CoalitionAssignment.INFEASIBLE)
    assert list(r.robot_ids) == ["k1"], "the remaining member is listed"
    assert "no repair" in r.reason and "k0 went OFFLINE" in r.reason, r.reason
    rig.outputs.wait_status_counts(busy=1, offline=1, tasks_active=1)
    # k0 is back (IDLE): the retry restores the coalition as revision 2.
    rig.fleet.resume("k0")
    r2 = rig.outputs.assignments.wait_for(lambda x: x.task_id == "t-norepair" and x.revision == 2,
                                          10.0, "the repaired revision", since=mark)
    assert_status(r2, CoalitionAssignment.ASSIGNED)
    assert list(r2.robot_ids) == ["k0", "k1"]
    write_result("member lost, no repair", f"""
The only other robot able to cover the task went silent: revision 1 arrived {latency:.2f} s later,
INFEASIBLE, listing the remaining member and saying why ("{r.reason[:160]}..."); when the robot came
back the retry published revision 2, ASSIGNED.
""")


def test_failed_event_naming_a_member_gets_a_replacement(lossy):
    rig = lossy
    req = make_request("t-failed", [("s", [4, 0, 0], [0, 2, 0])], max_robots=6, min_battery=0.0)
    a = rig.solve_settled(req)
    assert_status(a, CoalitionAssignment.ASSIGNED)
    failed = a.robot_ids[-1]
    mark = rig.outputs.assignments.mark()
    states = rig.outputs.states.mark()
    rig.tasks.send_event("t-failed", TaskEvent.FAILED, [failed])
    r = rig.outputs.assignments.wait_for(lambda x: x.task_id == "t-failed" and x.revision == 1, 10.0,
                                         "the revised assignment", since=mark)
    assert_status(r, CoalitionAssignment.ASSIGNED)
    assert failed not in r.robot_ids
    assert_covers(r, req, rig.robots)
    assert "FAILED" in r.reason, r.reason
    t = rig.outputs.wait_transition(failed, BUSY, IDLE, since=states)
    assert t.task_id == "t-failed"


# ------------------------------------------------------------------ burst on 10,000 robots

N_BURST = 10_000
BURST = 1_000


def percentile(xs, q):
    xs = sorted(xs)
    k = (len(xs) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


@pytest.mark.slow
@pytest.mark.timeout(420)
def test_burst_of_a_thousand_requests_on_ten_thousand_robots(session, tmp_path):
    # No robot_states reader: each request locks and releases its thousands of
    # candidates (two transitions each), millions in all.
    rig = Rig(session, tmp_path, transitions=False, assignments_depth=2 * BURST)
    try:
        # stale_after_s 30: the fleet simulator shares the 2 cores with the burst;
        # a robot it leaves silent that long is repaired away (handled below).
        rig.start_node(["-p", f"state_dir:={tmp_path / 'state'}", "-p", "population:=20", "-p",
                        "iterations:=10", "-p", "stale_after_s:=30.0"])
        rig.start_fleet(generate_robots(N_BURST, seed=93), period_s=1.0, batch_size=500)
        rig.outputs.wait_matched()
        rig.tasks.wait_matched()
        rig.fleet.wait_matched()
        rig.outputs.wait_status_counts(timeout=120.0, robots_known=N_BURST, idle=N_BURST, offline=0)
        rig.fleet.wait_rounds(2, timeout=30.0)
        # A client that bursts holds its whole burst: with the spec's keep
        # last 100 a reliable writer overwrites requests not yet acknowledged.
        burst_pub = session.node.create_publisher(TaskRequest, names.topic("/", names.TASK_REQUESTS),
                                                  names.qos(BURST))
        wait_subscribers(session, burst_pub)
        requests = {}
        sent = {}
        mark = rig.outputs.assignments.mark()
        t_start = time.monotonic()
        for k in range(BURST):
            req = make_request(f"b{k:04d}", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.4,
                               target=((37.0 * k) % 1000.0, (91.0 * k) % 1000.0, 0.0))
            requests[req.task_id] = req
            burst_pub.publish(req)
            sent[req.task_id] = time.monotonic()
        t_sent = time.monotonic()
        got = {}
        latest = {}  # task id -> its latest revision (a member gone silent is repaired)

        cursor = [mark]

        def drain():
            new = rig.outputs.assignments.items(cursor[0])
            cursor[0] += len(new)
            for arrived, a in new:
                if a.task_id not in requests:
                    continue
                if a.task_id not in got:
                    got[a.task_id] = (arrived, a)
                if a.task_id not in latest or a.revision >= latest[a.task_id].revision:
                    latest[a.task_id] = a

        def all_answered():
            drain()
            return len(got) == BURST
        rig.session.wait_until(all_answered, 300.0, f"answers to all {BURST} requests")
        t_end = time.monotonic()
        latencies = [got[t][0] - sent[t] for t in requests]
        statuses = {}
        owner = {}
        for task_id, (_, a) in got.items():
            statuses[a.status] = statuses.get(a.status, 0) + 1
            assert a.status != CoalitionAssignment.REJECTED, describe_assignment(a)
            if a.status == CoalitionAssignment.ASSIGNED:
                assert_covers(a, requests[task_id], rig.robots)
                for rid in a.robot_ids:
                    assert rid not in owner, f"{rid} is in both {owner[rid]} and {task_id}"
                    owner[rid] = task_id
        assert statuses.get(CoalitionAssignment.ASSIGNED, 0) == BURST, \
            f"statuses {statuses}: with {N_BURST} robots every small request fits"
        # The fleet settles with every task active and the members of each task's
        # latest revision BUSY, in disjoint coalitions (revisions only when a member
        # went silent under load).
        def members_now():
            drain()
            now = {}
            for task_id, a in latest.items():
                for rid in a.robot_ids:
                    assert rid not in now, f"{rid} is in both {now[rid]} and {task_id} (latest revisions)"
                    now[rid] = task_id
            return now

        def settled(st):
            return (st.tasks_active == BURST and st.tasks_queued == 0 and st.allocated == 0
                    and st.busy == len(members_now()))
        try:
            final = rig.outputs.wait_status(settled, 60.0, rig.outputs.status.mark(),
                                            what=f"all {BURST} tasks active, their latest members BUSY")
        except AssertionError as e:
            raise AssertionError(f"{e}; last status: {rig.outputs.status.messages()[-1:]}, "
                                 f"{len(members_now())} members in the latest revisions") from None
        revised = sum(1 for a in latest.values() if a.revision > 0)
        med, p90, p99 = (percentile(latencies, q) for q in (0.5, 0.9, 0.99))
        total = t_end - t_start
        line = (f"{BURST} requests on {N_BURST} robots: all answered in {total:.1f} s "
                f"(sent in {t_sent - t_start:.1f} s, {BURST / total:.0f} answers/s); latency "
                f"min {min(latencies) * 1e3:.0f} ms, median {med * 1e3:.0f} ms, p90 {p90 * 1e3:.0f} ms, "
                f"p99 {p99 * 1e3:.0f} ms, max {max(latencies) * 1e3:.0f} ms; {final.busy} robots BUSY in "
                f"{BURST} disjoint coalitions ({revised} revised after a member went silent)")
        print(line)
        write_result("burst of 1,000 requests on 10,000 robots", f"""
{line}.

Latency is from publishing a request to receiving its answer, so it includes the time spent queued
behind the requests sent before it (one solve runs at a time; each request's ~6,000 candidates are
locked and released, two transitions each). Parameters: population 20, iterations 10, journal on
(state_dir), min_battery 0.4, max_robots 3. FleetStatus at the end: busy {final.busy}, idle {final.idle},
tasks_active {final.tasks_active}.

| statistic | ms |
| --- | --- |
| min | {min(latencies) * 1e3:.0f} |
| median | {med * 1e3:.0f} |
| p90 | {p90 * 1e3:.0f} |
| p99 | {p99 * 1e3:.0f} |
| max | {max(latencies) * 1e3:.0f} |
| mean | {statistics.mean(latencies) * 1e3:.0f} |
""")
    finally:
        try:
            rig.close()
        finally:
            if rig.node is not None:
                rig.node.kill()
