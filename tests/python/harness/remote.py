"""The fleet and the operators in a host of their own (a network namespace of
`hosts.Hosts`), driven by the test.

The rclpy side of a multi-host test cannot run in the test process (which stays
in the loopback-only namespace of netns_run.sh), so it runs as this module's
driver in the fleet host:

    ip netns exec NS python -m harness.remote

The driver reads one JSON command a line on stdin and writes JSON lines on
stdout: a reply to each command (`{"id": N, "ok": true, ...}` or
`{"id": N, "error": "..."}`), and an event for every message it receives on the
watched topics (`{"ev": "assignment" | "leader", "t": ARRIVAL,
"msg": {...}}`, ARRIVAL being time.monotonic(), the same clock in every namespace
of the machine). Commands (`op`):

- `watch` {namespace}: subscribe to the node's outputs (`NodeOutputs`) and to
  `coalition/leader`, and stream the assignments and the announcements;
- `fleet` {n, seed, period_s}: start a `FleetSimulator` of `generate_robots(n, seed)`;
- `matched` {timeout, instances}: wait until `instances` readers are matched
  on each topic the driver publishes;
- `ready` {timeout, instances}: `matched`, the node's outputs matched, and the
  whole fleet reported idle (`Rig.wait_ready`'s conditions);
- `status` {timeout, COUNT=N...}: wait for a FleetStatus with those counts
  (e.g. idle=250, busy=50), received after the command;
- `send` {requests: [make_request kwargs]}: publish the requests (reply: `t`,
  the monotonic time of the first);
- `event` {task_id, event, robot_ids}: publish a TaskEvent;
- `quit`.

`RemoteFleet` is the test's handle: it starts the driver in a host, sends
commands and keeps the events.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

from coalition_msgs.msg import Leader
from rosidl_runtime_py.convert import message_to_ordereddict

from . import names
from .fleet import FleetSimulator
from .outputs import NodeOutputs
from .session import RosSession, wait_subscribers
from .tasks import TaskClient, make_request

LEADER = "coalition/leader"


# ---------------------------------------------------------------------------- driver side
class _Driver:
    def __init__(self):
        # The domain the test chose (RosSession's default would shift it).
        self.session = RosSession("coalition_remote", domain_id=int(os.environ["ROS_DOMAIN_ID"]))
        self.out_lock = threading.Lock()
        self.outputs = None
        self.tasks = None
        self.fleet = None
        self.collectors: List[tuple] = []  # (event name, Collector)

    def emit(self, obj: dict) -> None:
        line = json.dumps(obj, separators=(",", ":"))
        with self.out_lock:
            sys.stdout.write(line + "\n")
            sys.stdout.flush()

    # -- commands --------------------------------------------------------------------
    def op_watch(self, namespace: str = "/") -> dict:
        self.outputs = NodeOutputs(self.session, namespace, transitions=False, assignments_depth=10000)
        self.tasks = TaskClient(self.session, namespace)
        leader = self.session.subscribe(Leader, names.topic(namespace, LEADER), names.qos(1000))
        self.collectors = [("assignment", self.outputs.assignments), ("leader", leader)]
        threading.Thread(target=self._forward, name="forward", daemon=True).start()
        return {}

    def op_fleet(self, n: int, seed: int = 1, period_s: float = 0.25) -> dict:
        namespace = self.outputs.namespace if self.outputs is not None else "/"
        self.fleet = FleetSimulator.generated(self.session, n, seed, namespace, period_s=period_s).start()
        return {}

    def op_matched(self, timeout: float = 60.0, instances: int = 1) -> dict:
        """Wait until `instances` readers are matched on each topic the driver
        publishes (every instance must hear the fleet and the requests, a
        standby too)."""
        pubs = [self.tasks.requests_pub, self.tasks.events_pub]
        if self.fleet is not None:
            pubs += [self.fleet.capabilities_pub, self.fleet.battery_pub, self.fleet.pose_pub]
        for pub in pubs:
            wait_subscribers(self.session, pub, instances, timeout)
        return {}

    def op_ready(self, timeout: float = 60.0, instances: int = 1) -> dict:
        """`matched`, the node's outputs matched, and Rig.wait_ready's fleet
        conditions (the whole fleet known and idle, two more rounds sent)."""
        self.outputs.wait_matched(timeout)
        self.op_matched(timeout, instances)
        if self.fleet is not None:
            n = len(self.fleet.robots)
            self.outputs.wait_status_counts(timeout, robots_known=n, idle=n, allocated=0, busy=0, offline=0)
            self.fleet.wait_rounds(2, timeout)
        return {}

    def op_status(self, timeout: float = 60.0, **counts) -> dict:
        self.outputs.wait_status_counts(timeout, **counts)  # a status received after this command
        return {}

    def op_send(self, requests: List[dict]) -> dict:
        msgs = [make_request(**r) for r in requests]
        t = time.monotonic()
        for m in msgs:
            self.tasks.send(m)
        return {"t": t}

    def op_event(self, task_id: str, event: int, robot_ids: Optional[List[str]] = None) -> dict:
        self.tasks.send_event(task_id, event, robot_ids or ())
        return {}

    # -- streaming -------------------------------------------------------------------
    def _forward(self) -> None:
        cursors = [0] * len(self.collectors)
        while self.session.context.ok():
            def fresh():
                return any(len(c) > cursors[i] for i, (_, c) in enumerate(self.collectors))
            try:
                self.session.wait_until(fresh, 1.0, "messages")
            except AssertionError:
                continue
            for i, (ev, c) in enumerate(self.collectors):
                items = c.items(cursors[i])
                cursors[i] += len(items)
                for t, msg in items:
                    self.emit({"ev": ev, "t": t, "msg": message_to_ordereddict(msg)})

    def serve(self) -> None:
        for line in sys.stdin:
            if not line.strip():
                continue
            cmd = json.loads(line)
            op, cid = cmd.pop("op"), cmd.pop("id", None)
            if op == "quit":
                break
            try:
                reply = getattr(self, f"op_{op}")(**cmd)
                self.emit({"id": cid, "ok": True, **reply})
            except Exception as e:  # the test gets the failure as the reply
                self.emit({"id": cid, "error": f"{op}: {type(e).__name__}: {e}"})
        if self.fleet is not None:
            self.fleet.stop()
        self.session.close()


def main() -> None:
    _Driver().serve()


# ---------------------------------------------------------------------------- test side
class RemoteError(AssertionError):
    """A command failed in the driver, or the driver is gone."""


class RemoteFleet:
    """The driver running in `host` of `hosts` (a `Hosts`), DDS domain
    `domain_id`; its stderr goes to `log_path`."""

    def __init__(self, hosts, host: str, domain_id: int, log_path: Path):
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, "wb")
        self.proc = hosts.start(host, [sys.executable, "-m", "harness.remote"], hosts.env(domain_id, rclpy=True),
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log)
        self._cond = threading.Condition()
        self._replies: Dict[int, dict] = {}
        self.events: Dict[str, List[tuple]] = {"assignment": [], "leader": []}
        self._next_id = 0
        self._eof = False
        self._reader = threading.Thread(target=self._read, name="remote-read", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for raw in self.proc.stdout:
            obj = json.loads(raw)
            with self._cond:
                if "ev" in obj:
                    self.events[obj["ev"]].append((obj["t"], obj["msg"]))
                else:
                    self._replies[obj["id"]] = obj
                self._cond.notify_all()
        with self._cond:
            self._eof = True
            self._cond.notify_all()

    def log_text(self) -> str:
        self._log.flush()
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def call(self, op: str, **args) -> dict:
        """Send a command and return its reply; a failure raises RemoteError.
        The reply is waited for 60 s, plus the command's own `timeout` (`ready`,
        `status`)."""
        timeout = 60.0 + float(args.get("timeout", 0.0))
        with self._cond:
            cid = self._next_id
            self._next_id += 1
        self.proc.stdin.write((json.dumps({"op": op, "id": cid, **args}) + "\n").encode())
        self.proc.stdin.flush()
        reply = self.wait(lambda: self._replies.get(cid), timeout, f"the reply to {op}")
        if "error" in reply:
            raise RemoteError(f"{reply['error']}\ndriver log:\n{self.log_text()[-4000:]}")
        return reply

    def wait(self, predicate: Callable[[], Any], timeout: float, what: str) -> Any:
        """The first truthy value of `predicate()`, re-checked on every line the
        driver writes (and every 0.1 s); RemoteError after `timeout`."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                value = predicate()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0 or self._eof:
                    why = "the driver exited" if self._eof else f"timed out after {timeout:.0f}s"
                    raise RemoteError(f"{why} waiting for {what}; driver log:\n{self.log_text()[-4000:]}")
                self._cond.wait(min(0.1, left))

    def received(self, ev: str, since: int = 0) -> List[tuple]:
        """(arrival time, message dict) of kind `ev` from index `since` on."""
        with self._cond:
            return list(self.events[ev][since:])

    def mark(self, ev: str) -> int:
        with self._cond:
            return len(self.events[ev])

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(b'{"op": "quit"}\n')
                self.proc.stdin.flush()
                self.proc.wait(timeout=15.0)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._log.close()


if __name__ == "__main__":
    main()
