"""Two coordinator instances (an active and a hot standby) in two hosts, the fleet
and the operators in a third, and the checks of the failover contract
(docs/interface.md): used by tests/python/test_failover.py and
tests/python/bench_failover.py.

The instances run under one namespace as `coalition_node_a` (host a) and
`coalition_node_b` (host b), each with its own `instance_rank` and `state_dir`;
they announce themselves on `coalition/leader`. Outputs are told apart by their
term: clients keep the outputs of the highest term they have seen.
"""

from __future__ import annotations

import random
import time
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from coalition_msgs.msg import Leader

from .hosts import Hosts
from .node_proc import NodeProcess
from .remote import RemoteFleet

ACTIVE, STANDBY, SYNCING = Leader.ROLE_ACTIVE, Leader.ROLE_STANDBY, Leader.ROLE_SYNCING
ROLE_NAMES = {ACTIVE: "ACTIVE", STANDBY: "STANDBY", SYNCING: "SYNCING"}
ASSIGNED = 0
NODE_NAMES = {"a": "coalition_node_a", "b": "coalition_node_b"}
# Parameters of every instance: a fast fleet status and a fixed seed.
NODE_PARAMS = ("status_period_s:=0.2", "seed:=1")


def burst_requests(count: int, seed: int, prefix: str = "t") -> List[dict]:
    """`count` small requests (one sub-task, quantities 0..2, one to three
    robots each on problem.md's fleet), as `make_request` keyword arguments."""
    rng = random.Random(seed)
    out = []
    for i in range(count):
        while True:
            sensing = [rng.randint(0, 2) for _ in range(3)]
            actuating = [rng.randint(0, 1) for _ in range(3)]
            if sum(sensing) + sum(actuating) > 0:
                break
        out.append(dict(task_id=f"{prefix}{i}", subtasks=[("s", sensing, actuating)],
                        target=[rng.uniform(0, 1000), rng.uniform(0, 1000), 0.0]))
    return out


def without_header_and_term(answer: dict) -> dict:
    """An assignment's fields apart from those a re-publication changes."""
    return {k: v for k, v in answer.items() if k not in ("header", "term")}


def _coalition(answer: dict) -> tuple:
    return (answer["status"], tuple(answer["robot_ids"]),
            tuple((s.get("name"), tuple(s.get("robot_ids", ()))) for s in answer.get("subtasks", ())))


def check_answers(answers: Iterable[Tuple[float, dict]], task_ids: Sequence[str]) -> Tuple[Dict[str, dict], List[str]]:
    """The contract's checks over every assignment received (both instances,
    every term): each task is answered (revision 0) exactly once per term and
    with one coalition over all terms, and no robot is a member of two tasks'
    coalitions. Returns (task id -> its answer at the highest term, problems)."""
    problems: List[str] = []
    seen = set()
    per_term: Dict[tuple, List[dict]] = {}
    coalitions: Dict[str, set] = {}
    best: Dict[str, dict] = {}
    for _, a in answers:
        key = (a["task_id"], a["revision"], a["term"], a["header"]["stamp"]["sec"], a["header"]["stamp"]["nanosec"])
        if key in seen:  # the same sample delivered again (a reader that re-matched)
            continue
        seen.add(key)
        if a["revision"] != 0:
            continue
        per_term.setdefault((a["task_id"], a["term"]), []).append(a)
        coalitions.setdefault(a["task_id"], set()).add(_coalition(a))
        if a["task_id"] not in best or a["term"] > best[a["task_id"]]["term"]:
            best[a["task_id"]] = a
    for (task, term), msgs in sorted(per_term.items()):
        if len(msgs) > 1:
            problems.append(f"{task}: answered {len(msgs)} times at term {term}")
    for task, cs in sorted(coalitions.items()):
        if len(cs) > 1:
            problems.append(f"{task}: {len(cs)} different answers: {sorted(cs)}")
    missing = [t for t in task_ids if t not in best]
    if missing:
        problems.append(f"{len(missing)} requests unanswered: {missing[:10]}")
    owner: Dict[str, str] = {}
    for (task, _term), msgs in sorted(per_term.items()):
        for a in msgs:
            if a["status"] != ASSIGNED:
                continue
            for rid in a["robot_ids"]:
                if owner.setdefault(rid, task) != task:
                    problems.append(f"robot {rid} in the coalitions of {owner[rid]} and {task}")
    return best, problems


class StandbyRig:
    """Hosts a, b and fleet; the driver in the fleet host watching the root
    namespace; instances started with `start_node`."""

    def __init__(self, log_dir: Path, domain_id: int, tag: str = ""):
        self.log_dir = Path(log_dir)
        self.domain_id = domain_id
        self.hosts = Hosts(["a", "b", "fleet"], tag=tag)
        self.nodes: Dict[str, NodeProcess] = {}
        self._starts = 0
        try:
            self.fleet = RemoteFleet(self.hosts, "fleet", domain_id, self.log_dir / "remote.log")
            self.fleet.call("watch")
        except BaseException:
            self.hosts.close()
            raise

    def start_node(self, host: str, rank: int, params: Sequence[str] = ()) -> NodeProcess:
        """coalition_node as `NODE_NAMES[host]` in `host`, rank `rank`, a state
        directory of its own, `NODE_PARAMS` and `params` ("name:=value")."""
        self._starts += 1
        state_dir = self.log_dir / f"state_{host}_{self._starts}"
        state_dir.mkdir(parents=True, exist_ok=True)
        args = ["--ros-args", "-r", f"__node:={NODE_NAMES[host]}", "-p", f"instance_rank:={rank}",
                "-p", f"state_dir:={state_dir}"]
        for p in (*NODE_PARAMS, *params):
            args += ["-p", p]
        node = NodeProcess(args, self.domain_id, self.log_dir / f"node_{host}_{self._starts}.log",
                           env=self.hosts.env(self.domain_id), prefix=self.hosts.prefix(host))
        self.nodes[host] = node
        return node

    # -- coalition/leader ----------------------------------------------------------------
    def leaders(self, host: Optional[str] = None, since: int = 0) -> List[Tuple[float, dict]]:
        """Announcements received (of `host`'s instance, or all) from index `since` on."""
        return [(t, m) for t, m in self.fleet.received("leader", since)
                if host is None or m["node_name"].rstrip("/").endswith(NODE_NAMES[host])]

    def wait_role(self, host: str, role: int, timeout: float = 60.0, since: int = 0, min_term: int = 0,
                  min_journal: int = 0) -> dict:
        """The first announcement of `host`'s instance in `role` at a term >=
        `min_term` and a journal position >= `min_journal`, from index `since` on."""
        def found():
            return next((m for _, m in self.leaders(host, since) if m["role"] == role and m["term"] >= min_term
                         and m["journal_seq"] >= min_journal), None)
        return self.fleet.wait(found, timeout, f"{NODE_NAMES[host]} {ROLE_NAMES[role]} at term >= {min_term}, "
                                                f"journal >= {min_journal}")

    def wait_pair(self, timeout: float = 60.0) -> dict:
        """Wait until a is ACTIVE and b STANDBY at a's term; returns a's announcement."""
        a = self.wait_role("a", ACTIVE, timeout)
        self.wait_role("b", STANDBY, timeout, min_term=a["term"])
        return a

    def start_pair(self, robots: int, seed: int, params: Sequence[str] = (), period_s: float = 0.25,
                   timeout: float = 120.0) -> dict:
        """The active (a, rank 0) with a fleet of `robots` robots, ready; then
        the standby (b, rank 1), matched too; returns a's announcement once b
        is its standby. b starts after a is matched: when two RustDDS nodes and
        the Fast DDS driver start together, the driver at times never learns
        some endpoints of both nodes (seen in about one start in five here)."""
        self.start_node("a", 0, params)
        self.fleet.call("fleet", n=robots, seed=seed, period_s=period_s)
        self.fleet.call("ready", timeout=timeout)
        self.start_node("b", 1, params)
        self.fleet.call("matched", timeout=timeout, instances=2)
        return self.wait_pair(timeout)

    # -- assignments -----------------------------------------------------------------------
    def answers(self, since: int = 0) -> List[Tuple[float, dict]]:
        return self.fleet.received("assignment", since)

    def wait_answered(self, task_ids: Iterable[str], timeout: float, since: int = 0,
                      min_term: int = 0) -> None:
        """Wait until every task of `task_ids` has an answer at a term >= `min_term`."""
        want = set(task_ids)

        def done():
            got = {a["task_id"] for _, a in self.answers(since) if a["term"] >= min_term}
            return want <= got
        self.fleet.wait(done, timeout, f"answers to {len(want)} requests at term >= {min_term}")

    def first_output_after(self, t: float, min_term: int) -> Optional[float]:
        """Arrival time of the first assignment at a term >= `min_term` that
        arrived after monotonic time `t`."""
        return next((at for at, a in self.answers() if at > t and a["term"] >= min_term), None)

    def close(self) -> None:
        """Stop the instances still running (asserting clean exits), the driver
        and the hosts."""
        try:
            for node in self.nodes.values():
                if node.running:
                    node.stop(timeout=10.0)
        finally:
            for node in self.nodes.values():
                node.kill()
            self.fleet.close()
            self.hosts.close()


def kill_during_burst(rig: StandbyRig, requests: List[dict], kill_after: int, timeout: float = 120.0) -> dict:
    """Send `requests` at once, kill -9 the active (a) when `kill_after` of them
    are answered, and wait until the standby (b) has taken over and every
    request is answered. Returns {"latency": kill to b's first output (s),
    "announced": kill to b's first ACTIVE announcement (s), "old_term",
    "new_term", "answered_before_kill", "problems"}."""
    a = rig.wait_pair()
    mark = rig.fleet.mark("assignment")
    ids = [r["task_id"] for r in requests]
    rig.fleet.call("send", requests=requests)

    def answered():
        return len({x["task_id"] for _, x in rig.answers(mark)}) >= kill_after
    rig.fleet.wait(answered, timeout, f"{kill_after} answers before the kill")
    killed_at = time.monotonic()
    rig.nodes["a"].crash()
    before = len({x["task_id"] for at, x in rig.answers(mark) if at <= killed_at})
    b = rig.wait_role("b", ACTIVE, timeout, min_term=a["term"] + 1)
    rig.wait_answered(ids, timeout, since=mark)
    first = rig.fleet.wait(lambda: rig.first_output_after(killed_at, b["term"]), timeout,
                           "b's first output at its term")
    _, problems = check_answers(rig.answers(mark), ids)
    early = [x["task_id"] for at, x in rig.answers(mark) if x["term"] != a["term"] and at <= killed_at]
    if early:
        problems.append(f"answers at another term than the active's before the kill: {early[:10]}")
    announced = next(t for t, m in rig.leaders("b") if t > killed_at and m["role"] == ACTIVE)
    return {"latency": first - killed_at, "announced": announced - killed_at, "old_term": a["term"],
            "new_term": b["term"],
            "answered_before_kill": before, "problems": problems}
