"""The hot standby across hosts (harness/standby.py): two coordinator instances
in hosts a and b (a: rank 0, b: rank 1), the fleet and the operators in a
third host, each host a network namespace joined to the others only through a
bridge (harness/hosts.py).

- a single instance announces itself ACTIVE and answers at the term it announces;
- kill -9 of the active during a burst of 200 requests on 1,000 robots (twice):
  every request answered once per term and with one coalition, no robot in two
  coalitions across both instances' outputs, the standby takes over at term+1
  (the time from the kill to its first output is reported; bench_failover.py
  measures its distribution against the 1 s target);
- the active's link cut for 5 s and restored: the standby takes over during the
  cut, after the heal only the new term's outputs continue, no request is
  answered twice with different coalitions;
- a standby started after the active answered 1,000 requests catches up, takes
  over and re-publishes exactly the active assignments, field by field.
"""

from __future__ import annotations

import time

import pytest

from harness.standby import (ACTIVE, ASSIGNED, STANDBY, StandbyRig, burst_requests, check_answers,
                             kill_during_burst, without_header_and_term)

DOMAIN_ID = 23
COMPLETED = 0  # TaskEvent.COMPLETED


@pytest.fixture
def standby_rig(tmp_path):
    rigs = []

    def make(**kwargs) -> StandbyRig:
        rig = StandbyRig(tmp_path / f"rig{len(rigs)}", DOMAIN_ID, tag=str(len(rigs)), **kwargs)
        rigs.append(rig)
        return rig
    try:
        yield make
    finally:
        for rig in rigs:
            rig.close()


def _answer(task, term, robots, status=ASSIGNED, stamp=0):
    return (0.0, {"task_id": task, "term": term, "revision": 0, "status": status, "robot_ids": robots,
                  "subtasks": [], "header": {"stamp": {"sec": stamp, "nanosec": 0}}})


def test_checker_finds_each_violation():
    good = [_answer("t0", 1, ["r1"]), _answer("t1", 1, ["r2"]), _answer("t0", 2, ["r1"], stamp=1),
            _answer("t0", 2, ["r1"], stamp=1)]  # the last: the same sample delivered twice
    best, problems = check_answers(good, ["t0", "t1"])
    assert problems == [] and best["t0"]["term"] == 2 and best["t1"]["term"] == 1
    _, problems = check_answers(good + [_answer("t1", 1, ["r2"], stamp=5)], ["t0", "t1"])
    assert problems == ["t1: answered 2 times at term 1"]
    _, problems = check_answers(good + [_answer("t1", 2, ["r3"], stamp=5)], ["t0", "t1"])
    assert problems == ["t1: 2 different answers: [(0, ('r2',), ()), (0, ('r3',), ())]"]
    _, problems = check_answers(good + [_answer("t2", 2, ["r1"])], ["t0", "t1", "t2"])
    assert problems == ["robot r1 in the coalitions of t0 and t2"]
    _, problems = check_answers(good, ["t0", "t1", "t9"])
    assert problems == ["1 requests unanswered: ['t9']"]


@pytest.mark.timeout(120)
def test_single_instance_answers_at_its_term(standby_rig):
    rig = standby_rig()
    rig.start_node("a", 0)
    rig.fleet.call("fleet", n=20, seed=3)
    rig.fleet.call("ready", timeout=60)
    leader = rig.wait_role("a", ACTIVE)
    rig.fleet.call("send", requests=burst_requests(5, seed=1))
    rig.wait_answered([f"t{i}" for i in range(5)], 60)
    terms = {a["term"] for _, a in rig.answers()}
    assert terms == {leader["term"]}, (terms, leader)
    assert leader["instance_rank"] == 0 and leader["node_name"].endswith("coalition_node_a"), leader


@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize("seed", [1, 2])
def test_kill_active_during_burst(standby_rig, seed):
    rig = standby_rig()
    rig.start_pair(1000, seed, period_s=1.0)
    # Kill after a seeded number of answers: 0 (before any) .. half the burst.
    result = kill_during_burst(rig, burst_requests(200, seed=seed), kill_after=(37 * seed) % 100)
    print(f"seed {seed}: kill to the standby's first output {result['latency']:.3f} s, "
          f"{result['answered_before_kill']} answered before the kill")
    assert result["problems"] == [], result
    assert result["new_term"] == result["old_term"] + 1, result


def _leader_mark(rig):
    return rig.fleet.mark("leader")


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_link_cut_and_heal(standby_rig):
    rig = standby_rig()
    # Robots stay known through the cut on both sides (OFFLINE is not what this tests).
    a = rig.start_pair(200, 4, ["stale_after_s:=60.0"])
    before, during, after = (burst_requests(20, seed=s, prefix=p) for s, p in ((5, "c"), (6, "d"), (7, "e")))
    ids = [r["task_id"] for r in before + during + after]
    rig.fleet.call("send", requests=before)
    rig.wait_answered([r["task_id"] for r in before], 60, min_term=a["term"])

    mark = _leader_mark(rig)
    rig.hosts.cut("a")
    cut_at = time.monotonic()
    b = rig.wait_role("b", ACTIVE, 60, since=mark, min_term=a["term"] + 1)
    rig.fleet.call("send", requests=during)
    rig.wait_answered([r["task_id"] for r in during], 60, min_term=b["term"])
    # The scenario's cut lasts 5 s (a duration, not a wait for something).
    time.sleep(max(0.0, cut_at + 5.0 - time.monotonic()))

    mark = _leader_mark(rig)
    rig.hosts.heal("a")
    healed_at = time.monotonic()
    # The old active learns of the higher term and steps down.
    rig.fleet.wait(lambda: any(m["role"] != ACTIVE and m["term"] >= b["term"] for _, m in rig.leaders("a", mark)),
                   60, "the old active to step down after the heal")
    after_mark = rig.fleet.mark("assignment")
    rig.fleet.call("send", requests=after)
    rig.wait_answered([r["task_id"] for r in after], 60, since=after_mark, min_term=b["term"])

    _, problems = check_answers(rig.answers(), ids)
    assert problems == [], problems
    late = [(t - healed_at, x["task_id"]) for t, x in rig.answers(after_mark) if x["term"] != b["term"]]
    assert late == [], f"outputs of another term after the old active stepped down: {late[:10]}"
    old = [t for t, x in rig.answers() if t > healed_at and x["term"] < b["term"]]
    old += [t for t, m in rig.leaders("a", mark) if m["role"] == ACTIVE]
    print(f"old active's last output {max(old) - healed_at if old else 0.0:.3f} s after the heal")
    assert all(x["term"] == b["term"] for _, x in rig.answers() if x["task_id"].startswith(("d", "e"))), \
        "a request of the cut or after it answered at another term than the new active's"


@pytest.mark.slow
@pytest.mark.timeout(420)
def test_late_standby_catches_up_and_takes_over(standby_rig):
    rig = standby_rig()
    fast = ["population:=20", "iterations:=20"]
    rig.start_node("a", 0, fast)
    rig.fleet.call("fleet", n=300, seed=5)
    rig.fleet.call("ready", timeout=60)
    a = rig.wait_role("a", ACTIVE)
    requests = burst_requests(1000, seed=8)
    completed = set()
    for start in range(0, len(requests), 50):
        batch = requests[start:start + 50]
        rig.fleet.call("send", requests=batch)
        rig.wait_answered([r["task_id"] for r in batch], 120)
        answers = {x["task_id"]: x for _, x in rig.answers() if x["task_id"] in {r["task_id"] for r in batch}}
        # Complete four tasks in five: robots come back, the journal holds releases too.
        for k, r in enumerate(batch):
            if answers[r["task_id"]]["status"] == ASSIGNED and k % 5:
                rig.fleet.call("event", task_id=r["task_id"], event=COMPLETED)
                completed.add(r["task_id"])
    latest = {}
    for _, x in rig.answers():
        if x["task_id"] not in latest or x["revision"] >= latest[x["task_id"]]["revision"]:
            latest[x["task_id"]] = x
    active = {t for t, x in latest.items() if x["status"] == ASSIGNED and t not in completed}
    assert len(latest) == 1000 and active, (len(latest), len(active))

    # Every completion is applied before the standby starts: the active's members are BUSY, the rest IDLE.
    busy = sum(len(latest[t]["robot_ids"]) for t in active)
    rig.fleet.call("status", timeout=120, busy=busy, idle=300 - busy, allocated=0, offline=0)
    mark = _leader_mark(rig)
    _, last = rig.fleet.wait(lambda: next((tm for tm in rig.leaders("a", mark)), None), 30,
                             "an announcement of a after the releases")

    rig.start_node("b", 1, fast)
    rig.fleet.call("matched", timeout=60, instances=2)
    rig.wait_role("b", STANDBY, 120, min_term=a["term"], min_journal=last["journal_seq"])
    rig.nodes["a"].crash()
    b = rig.wait_role("b", ACTIVE, 60, min_term=a["term"] + 1)
    rig.fleet.call("send", requests=burst_requests(1, seed=9, prefix="after"))
    # b's answer to it comes after its re-publications (one writer, in order).
    rig.wait_answered(["after0"], 60, min_term=b["term"])
    republished = {x["task_id"]: x for _, x in rig.answers() if x["term"] == b["term"] and x["task_id"] != "after0"}
    extra, missing = sorted(set(republished) - active), sorted(active - set(republished))
    assert not extra and not missing, (f"b re-published {len(extra)} task(s) that are not active ({extra[:8]}) and "
                                       f"missed {len(missing)} of the {len(active)} active ({missing[:8]})")
    diffs = [t for t in sorted(active) if without_header_and_term(republished[t]) != without_header_and_term(latest[t])]
    assert diffs == [], [(latest[t], republished[t]) for t in diffs[:3]]
