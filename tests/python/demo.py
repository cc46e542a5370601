"""The main job's demo: coalition_node with params/coalition_node.yaml, a
simulated fleet and a stream of task requests; every answer is printed as it
arrives.

Run it through launch_scripts/run.sh (which does the set-up and the network
namespace), or directly:
    launch_scripts/netns_run.sh .venv/bin/python tests/python/demo.py [--robots N]
        [--requests K] [--seed S] [--interval SECONDS]
The options can also come from the environment: DEMO_ROBOTS, DEMO_REQUESTS,
DEMO_SEED, DEMO_INTERVAL.

The request stream (K requests, one every --interval seconds, K >= 4): task
requests in the style of the spec's generator (3 sub-tasks, every requirement
a uniform integer in 1..=D with D in 2..4, the constraints s1=a1, s2=a2, s3=a3
"same", max_robots 50, min_battery 0.4), except that
  - one is infeasible: sub-task 1 needs 10,000 units of sensing kind 0, more
    than the whole fleet carries,
  - one is invalid (a negative requirement), to show REJECTED and its reason,
  - after two thirds of the stream a TaskEvent COMPLETED releases the members
    of the first task.
Ctrl-C stops it early: the node gets one SIGINT and must exit with code 0.

--map FILE writes an SVG map at the end: the fleet, the target of the first
assigned task and its team per sub-task (with `coalition map`).
--external-node talks to a node started by someone else (`ros2 launch
coalition demo.launch.py` starts the node and this script) in ROS_DOMAIN_ID
and --namespace, instead of starting one.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coalition_msgs.msg import CoalitionAssignment, FleetStatus, RobotStateTransition, TaskEvent  # noqa: E402

from harness import (FleetSimulator, RosSession, TaskClient, generate_robots, make_request, names,  # noqa: E402
                     write_scenario)
from harness.node_proc import REPO_ROOT  # noqa: E402
from harness.session import WaitTimeout  # noqa: E402
from node_launch import NodeRunner  # noqa: E402

STATUS = {CoalitionAssignment.ASSIGNED: "ASSIGNED", CoalitionAssignment.INFEASIBLE: "INFEASIBLE",
          CoalitionAssignment.REJECTED: "REJECTED"}

# Columns of the answer table: (title, width).
COLUMNS = [("task", 6), ("status", 10), ("time s", 8), ("cost", 8), ("robots", 6), ("candidates", 10),
           ("front", 5), ("solve ms", 8), ("e2e ms", 8)]


def parse_args() -> argparse.Namespace:
    env = os.environ.get
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", type=int, default=int(env("DEMO_ROBOTS", 1000)), help="fleet size (1000)")
    p.add_argument("--requests", type=int, default=int(env("DEMO_REQUESTS", 12)), help="task requests (12)")
    p.add_argument("--seed", type=int, default=int(env("DEMO_SEED", 1)), help="fleet and task seed (1)")
    p.add_argument("--interval", type=float, default=float(env("DEMO_INTERVAL", 1.5)),
                   help="seconds between requests (1.5)")
    p.add_argument("--params", default=str(REPO_ROOT / "params" / "coalition_node.yaml"),
                   help="the node's parameter file")
    p.add_argument("--log", default=str(REPO_ROOT / "target" / "demo" / "coalition_node.log"),
                   help="where the node's log goes")
    p.add_argument("--map", default=env("DEMO_MAP", str(REPO_ROOT / "target" / "demo" / "map.svg")),
                   help="SVG map of the fleet and the first assigned team ('' for none)")
    p.add_argument("--external-node", action="store_true",
                   help="use a running node (ROS_DOMAIN_ID, --namespace) instead of starting one")
    p.add_argument("--namespace", default="/", help="the node's namespace (with --external-node)")
    a = p.parse_args()
    if a.robots < 1 or a.requests < 1 or a.interval < 0:
        p.error("--robots and --requests must be >= 1, --interval >= 0")
    return a


def generated_request(task_id: str, rng: random.Random):
    """A task request in the style of the spec's generator."""
    demand = rng.randint(2, 4)
    subtasks = [(f"sub{k}", [rng.randint(1, demand) for _ in range(3)],
                 [rng.randint(1, demand) for _ in range(3)]) for k in (1, 2, 3)]
    target = (round(rng.uniform(0, 1000), 1), round(rng.uniform(0, 1000), 1), 0.0)
    req = make_request(task_id, subtasks, constraints=[(k, k, 0) for k in range(3)], target=target,
                       max_robots=50, max_time=1e9, max_cost=1e9, min_battery=0.4)
    return req, f"D={demand}"


def plan(k: int, rng: random.Random) -> list:
    """The stream: a list of ("request", msg, note) and ("event", task_id, note)."""
    steps = []
    infeasible_at = min(k - 1, max(1, k // 3)) if k >= 2 else -1
    invalid_at = min(k - 1, max(2, k // 2)) if k >= 3 else -1
    if invalid_at == infeasible_at:
        invalid_at = -1
    event_after = max(1, (2 * k) // 3) if k >= 4 else -1
    for i in range(k):
        tid = f"t-{i + 1:02d}"
        if i == infeasible_at:
            req, _ = generated_request(tid, rng)
            req.subtasks[0].sensing[0] = 10000.0
            steps.append(("request", req, "needs 10,000 units of sensing 0"))
        elif i == invalid_at:
            req, _ = generated_request(tid, rng)
            req.subtasks[1].sensing[2] = -1.0
            steps.append(("request", req, "a negative requirement"))
        else:
            req, note = generated_request(tid, rng)
            steps.append(("request", req, note))
        if i + 1 == event_after:
            steps.append(("event", "t-01", "COMPLETED"))
    return steps


def task_json(req) -> dict:
    """A TaskRequest in the scenario file's task form (problem.md)."""
    relation = {0: "same", 1: "different"}
    return {
        "id": req.task_id,
        "target": [req.target.x, req.target.y, req.target.z],
        "subtasks": [{"name": st.name, "sensing": list(st.sensing), "actuating": list(st.actuating)}
                     for st in req.subtasks],
        "locational_constraints": [{"sensor": c.sensor, "actuator": c.actuator, "relation": relation[c.relation]}
                                   for c in req.locational_constraints],
        "max_robots": req.max_robots, "max_time": req.max_time, "max_cost": req.max_cost,
        "min_battery": req.min_battery,
        "criteria_weights": {"time": 1.0, "cost": 0.0, "robots": 0.0},
    }


def coalition_cli() -> str:
    """The `coalition` tool: on PATH, beside an installed package, or the cargo build."""
    found = shutil.which("coalition")
    if found:
        return found
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        candidate = Path(prefix) / "lib" / "coalition" / "coalition"
        if prefix and candidate.exists():
            return str(candidate)
    return str(REPO_ROOT / "target" / "release" / "coalition")


class Demo:
    def __init__(self, args: argparse.Namespace):
        self.args = args
        self.out_lock = threading.Lock()
        self.width = min(max(shutil.get_terminal_size((100, 24)).columns, 80), 140)
        self.sent_at: dict = {}
        self.answers: dict = {}
        self.released: dict = {}  # task id -> robots released by an event
        self.last_status = None
        self.status_count = 0
        self.session = None
        self.node = None
        self.fleet = None
        self.robots = []

    def say(self, text: str = "") -> None:
        with self.out_lock:
            print(text, flush=True)

    # -- callbacks (executor thread) -------------------------------------------------
    def on_assignment(self, a: CoalitionAssignment) -> None:
        now = time.monotonic()
        if a.task_id in self.answers:
            return
        self.answers[a.task_id] = a
        sent = self.sent_at.get(a.task_id)
        e2e = f"{(now - sent) * 1000:.0f}" if sent is not None else "-"
        self.say(self.format_answer(a, e2e))
        self.session.notify()

    def on_status(self, s: FleetStatus) -> None:
        self.last_status = s
        self.status_count += 1
        self.session.notify()

    def on_transition(self, t: RobotStateTransition) -> None:
        if t.from_state == RobotStateTransition.BUSY and t.to_state == RobotStateTransition.IDLE:
            self.released[t.task_id] = self.released.get(t.task_id, 0) + 1
            self.session.notify()

    # -- formatting --------------------------------------------------------------
    @staticmethod
    def header() -> str:
        return "  ".join(f"{t:<{w}}" if i < 2 else f"{t:>{w}}" for i, (t, w) in enumerate(COLUMNS))

    def format_answer(self, a: CoalitionAssignment, e2e: str) -> str:
        status = STATUS.get(a.status, str(a.status))
        assigned = a.status == CoalitionAssignment.ASSIGNED
        cells = [a.task_id, status,
                 f"{a.time:.1f}" if assigned else "-",
                 f"{a.cost:.2f}" if assigned else "-",
                 str(a.robot_count) if assigned else "-",
                 str(a.candidates), str(a.front_size),
                 f"{a.solve_seconds * 1000:.1f}", e2e]
        row = "  ".join(f"{c:<{w}}" if i < 2 else f"{c:>{w}}" for i, (c, (_, w)) in enumerate(zip(cells, COLUMNS)))
        lines = [row]
        indent = " " * 8
        if a.reason:
            lines += textwrap.wrap(f"reason: {a.reason}", self.width, initial_indent=indent,
                                   subsequent_indent=indent + "        ")
        for st in a.subtasks:
            flag = "covered" if st.covered else "NOT covered"
            head = f"{st.name:<6} {flag:<11} "
            lines += textwrap.wrap(head + " ".join(st.robot_ids) if st.robot_ids else head + "(no members)",
                                   self.width, initial_indent=indent,
                                   subsequent_indent=indent + " " * len(head))
        return "\n".join(lines)

    @staticmethod
    def format_status(s: FleetStatus) -> str:
        return (f"fleet status: {s.robots_known} robots known, {s.idle} idle, {s.allocated} allocated, "
                f"{s.busy} busy, {s.offline} offline; {s.tasks_queued} task(s) queued, "
                f"{s.tasks_active} active")

    # -- the run -----------------------------------------------------------------
    def run(self) -> int:
        a = self.args
        self.say(f"coalition demo: {a.robots} robots (seed {a.seed}), {a.requests} task requests, "
                 f"one every {a.interval:g} s")
        domain = int(os.environ.get("ROS_DOMAIN_ID", "0")) if a.external_node else None
        self.session = s = RosSession("coalition_demo", domain_id=domain)
        node = s.node
        node.create_subscription(CoalitionAssignment, names.topic(a.namespace, names.ASSIGNMENTS),
                                 self.on_assignment, names.QOS_ASSIGNMENTS)
        node.create_subscription(FleetStatus, names.topic(a.namespace, names.FLEET_STATUS), self.on_status,
                                 names.QOS_FLEET_STATUS)
        node.create_subscription(RobotStateTransition, names.topic(a.namespace, names.ROBOT_STATES),
                                 self.on_transition, names.QOS_ROBOT_STATES)
        tasks = TaskClient(s, a.namespace)
        if a.external_node:
            self.say(f"node: the running one in namespace {a.namespace}, ROS_DOMAIN_ID {s.domain_id}")
        else:
            self.node = NodeRunner(["--ros-args", "--params-file", a.params], s.domain_id, Path(a.log))
            self.say(f"node: {' '.join(self.node.command[:1] + ['--ros-args', '--params-file', a.params])}")
            self.say(f"      pid {self.node.pid}, ROS_DOMAIN_ID {s.domain_id}, log {a.log}")
        self.robots = generate_robots(a.robots, a.seed)
        self.fleet = FleetSimulator(s, self.robots, a.namespace, period_s=1.0, batch_size=500)
        self.fleet.start()
        t0 = time.monotonic()
        try:
            tasks.wait_matched(30.0)
            self.fleet.wait_matched(30.0)
            s.wait_until(lambda: self.last_status is not None and self.last_status.robots_known == a.robots
                         and self.last_status.idle == a.robots, 60.0, "the whole fleet known and idle")
            self.fleet.wait_rounds(2, 30.0)
        except WaitTimeout as e:
            tail = self.node.log_tail() if self.node is not None else "(an external node)"
            self.say(f"not ready: {e}\nnode log tail:\n{tail}")
            return 1
        self.say(f"ready after {time.monotonic() - t0:.1f} s; battery and pose of every robot at 1 Hz")
        self.say(self.format_status(self.last_status))
        self.say()
        self.say(self.header())
        self.say("-" * len(self.header()))

        rng = random.Random(a.seed * 7919 + 17)
        steps = plan(a.requests, rng)
        next_at = time.monotonic()
        for kind, what, note in steps:
            if kind == "event":
                task_id = what
                s.wait_until(lambda: task_id in self.answers, 30.0, f"the answer to {task_id}")
                members = len(self.answers[task_id].robot_ids)
                tasks.send_event(task_id, TaskEvent.COMPLETED)
                try:
                    s.wait_until(lambda: self.released.get(task_id, 0) >= members, 5.0, "the release")
                except WaitTimeout:
                    pass
                self.say(f"{task_id:<6}  event COMPLETED: {self.released.get(task_id, 0)} of {members} "
                         f"member(s) released (BUSY -> IDLE)")
                continue
            delay = next_at - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            next_at = max(next_at + a.interval, time.monotonic())
            self.sent_at[what.task_id] = time.monotonic()
            tasks.send(what)
        ids = [w.task_id for k, w, _ in steps if k == "request"]
        try:
            s.wait_until(lambda: all(i in self.answers for i in ids), 60.0, "every answer")
        except WaitTimeout as e:
            self.say(f"missing answers: {[i for i in ids if i not in self.answers]} ({e})")
        # One fresh fleet status after the last answer.
        seen = self.status_count
        try:
            s.wait_until(lambda: self.status_count > seen, 3.0, "a fleet status")
        except WaitTimeout:
            pass
        self.say("-" * len(self.header()))
        counts = {}
        for ans in self.answers.values():
            counts[STATUS.get(ans.status, "?")] = counts.get(STATUS.get(ans.status, "?"), 0) + 1
        self.say("answers: " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items())))
        if self.last_status is not None:
            self.say(self.format_status(self.last_status))
        if a.map:
            self.write_map(steps, Path(a.map))
        return 0 if len(self.answers) == len(ids) else 1

    def write_map(self, steps, path: Path) -> None:
        """The fleet, the first assigned task's target and its team per
        sub-task, drawn by `coalition map`."""
        first = next((w for k, w, _ in steps if k == "request" and w.task_id in self.answers
                      and self.answers[w.task_id].status == CoalitionAssignment.ASSIGNED), None)
        if first is None:
            self.say("no assigned task: no map")
            return
        answer = self.answers[first.task_id]
        path.parent.mkdir(parents=True, exist_ok=True)
        scenario = path.with_suffix(".scenario.json")
        teams = path.with_suffix(".teams.json")
        write_scenario(scenario, self.robots, task_json(first))
        teams.write_text(json.dumps([{"name": st.name, "robots": list(st.robot_ids), "covered": bool(st.covered)}
                                     for st in answer.subtasks]))
        cmd = [coalition_cli(), "map", str(scenario), "--teams", str(teams), "--out", str(path)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        self.say(f"map of {first.task_id}: {path}" if r.returncode == 0 else f"no map: {r.stderr.strip()}")

    def close(self) -> int:
        """Stop the fleet, the node (one SIGINT) and the session; the node's exit code."""
        code = 0
        if self.fleet is not None:
            self.fleet.stop()
        if self.node is not None:
            rc = self.node.stop(10.0)
            if rc == 0:
                self.say("node stopped (SIGINT, exit code 0)")
            else:
                self.say(f"node did not stop cleanly: exit code {rc}; log tail:\n{self.node.log_tail()}")
                code = 1
        if self.session is not None:
            self.session.close()
        return code


def main() -> int:
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        print("refusing to run: DDS traffic must stay on this machine; run through "
              "launch_scripts/run.sh or launch_scripts/netns_run.sh", file=sys.stderr)
        return 2
    args = parse_args()

    def on_term(_sig, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    # Ctrl-C stops the demo even when started from a shell that ignores SIGINT
    # in background jobs.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    demo = Demo(args)
    code = 0
    try:
        code = demo.run()
    except KeyboardInterrupt:
        demo.say("\ninterrupted: stopping")
        code = 130
    finally:
        # A second Ctrl-C during the clean-up must not leave the node behind.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        stop = demo.close()
    return code or stop


if __name__ == "__main__":
    sys.exit(main())
