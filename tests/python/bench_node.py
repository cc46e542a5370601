"""Benchmarks of the real coalition_node over ROS 2. Not a test.

    launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_node.py [--quick]

Measures, against target/release/coalition_node (copied to a temporary
directory first, so a concurrent rebuild cannot swap it mid-run):
1. Request-to-assignment latency at fleets of 1,000 and 10,000 robots
   (battery and pose at 1 Hz from fleet publisher processes): 100 requests in
   the spec generator's style (3 sub-tasks, three `same` constraints,
   max_robots 50, min_battery 0.4; demand D = 4 at 1,000 robots and D = 20 at
   10,000, the spec's benchmark setting), sent one at a time (the next after
   the previous answer), each answer's members released with a TaskEvent
   COMPLETED. End-to-end = publish at the client to receipt at the client;
   solve = the answer's solve_seconds; other = end-to-end - solve, split with
   the answer's header stamp (the node stamps it when the solve is done; same
   machine, same clock) into "in" (request delivery, queueing, candidate
   filtering and locking, solver thread start) and "out" (the fleet update
   after the solve, then the answer, which goes out before that update's
   state transitions, delivered to rclpy).
2. The highest rate of robot state messages (battery + pose) the node keeps
   up with, at 10,000 robots with stale_after_s 2.0: for each rate, the fleet
   publishers send battery 0.2 for a few seconds, then one last round of
   every robot at battery 0.9 at the same rate, then stop. 0.5 s after that
   round a probe request with min_battery 0.5 asks for candidates: their
   number is how many robots' last message had been received and applied
   (the node exposes no message counter; lost or still-queued messages show as
   missing candidates). Also checked: no robot OFFLINE in any fleet status
   once the flood has run one round, and the latency of a request sent in the
   middle of the flood. A rate passes when the publishers reached 95% of it,
   >= 99.5% of the robots were fresh and none went OFFLINE.
3. Peak RSS (VmHWM) of the node at 10,000 robots, after each of those runs.
Writes results/node_bench.md (--quick: results/node_bench_quick.md) and prints it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from coalition_msgs.msg import CoalitionAssignment, FleetStatus, TaskEvent  # noqa: E402

from harness import RosSession, TaskClient, make_request, names  # noqa: E402
from harness.node_proc import REPO_ROOT, node_binary  # noqa: E402
from harness.session import WaitTimeout  # noqa: E402
from node_launch import NodeRunner  # noqa: E402

STATUS = {CoalitionAssignment.ASSIGNED: "ASSIGNED", CoalitionAssignment.INFEASIBLE: "INFEASIBLE",
          CoalitionAssignment.REJECTED: "REJECTED"}
PARAMS_FILE = REPO_ROOT / "params" / "coalition_node.yaml"


def log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def loadavg() -> str:
    with open("/proc/loadavg", encoding="ascii") as f:
        return " ".join(f.read().split()[:3])


def machine_busy() -> tuple:
    """(busy jiffies, total jiffies) of all CPUs, from /proc/stat."""
    with open("/proc/stat", encoding="ascii") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    idle = v[3] + v[4]
    return sum(v) - idle, sum(v)


def percentile(xs, q: float) -> float:
    """Linear-interpolated percentile (numpy's default), q in [0, 100]."""
    s = sorted(xs)
    if not s:
        return float("nan")
    k = (len(s) - 1) * q / 100.0
    lo = int(k)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def stamp_seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class Client:
    """The benchmark's rclpy side in one DDS domain: task client, answers
    (with receipt times) and fleet status."""

    def __init__(self, name: str):
        self.session = s = RosSession(name)
        self.tasks = TaskClient(s)
        self.lock = threading.Lock()
        self.answers: dict = {}
        self.statuses: list = []  # (monotonic, FleetStatus)
        s.node.create_subscription(CoalitionAssignment, names.topic("/", names.ASSIGNMENTS), self._on_answer,
                                   names.QOS_ASSIGNMENTS)
        self.status_sub = s.node.create_subscription(FleetStatus, names.topic("/", names.FLEET_STATUS),
                                                     self._on_status, names.QOS_FLEET_STATUS)

    def _on_answer(self, a) -> None:
        mono, wall = time.monotonic(), time.time()
        with self.lock:
            self.answers.setdefault(a.task_id, (mono, wall, a))
        self.session.notify()

    def _on_status(self, st) -> None:
        with self.lock:
            self.statuses.append((time.monotonic(), st))
        self.session.notify()

    def last_status(self):
        with self.lock:
            return self.statuses[-1][1] if self.statuses else None

    def statuses_between(self, t0: float, t1: float) -> list:
        with self.lock:
            return [st for t, st in self.statuses if t0 <= t <= t1]

    def wait_fleet(self, n: int, timeout: float) -> None:
        def ok():
            st = self.last_status()
            return st is not None and st.robots_known == n and st.idle == n
        try:
            self.session.wait_until(ok, timeout, f"{n} robots known and idle")
        except WaitTimeout as e:
            raise SystemExit(f"{e}; last status: {self.last_status()}") from None

    def solve(self, req, timeout: float = 60.0) -> dict:
        """Send, wait for the answer; timings in seconds."""
        wall0 = time.time()
        mono0 = time.monotonic()
        self.tasks.send(req)
        tid = req.task_id
        try:
            self.session.wait_until(lambda: tid in self.answers, timeout, f"the answer to {tid}")
        except WaitTimeout as e:
            raise SystemExit(str(e)) from None
        mono1, wall1, a = self.answers[tid]
        stamp = stamp_seconds(a.header.stamp)
        e2e = mono1 - mono0
        return {"answer": a, "e2e": e2e, "solve": a.solve_seconds, "other": e2e - a.solve_seconds,
                "in": stamp - wall0 - a.solve_seconds, "out": wall1 - stamp}

    def close(self) -> None:
        self.session.close()


class Workers:
    """Fleet publisher processes (bench_fleet.py), each with a slice of the
    fleet; or (sink=True) one process counting coalition/robot_states."""

    def __init__(self, domain: int, robots: int, count: int, seed: int, sink: bool = False):
        self.procs = []
        bounds = [robots * i // count for i in range(count + 1)]
        for i in range(count):
            cmd = [sys.executable, str(HERE / "bench_fleet.py"), "--domain", str(domain)]
            cmd += ["--sink"] if sink else ["--robots", str(robots), "--seed", str(seed), "--start", str(bounds[i]),
                                            "--end", str(bounds[i + 1])]
            self.procs.append(subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                               cwd=REPO_ROOT))
        for p in self.procs:
            self._read(p)

    @staticmethod
    def _read(p) -> dict:
        line = p.stdout.readline()
        if not line:
            raise SystemExit(f"fleet publisher {p.args} exited (code {p.poll()})")
        out = json.loads(line)
        if "error" in out:
            raise SystemExit(f"fleet publisher: {out['error']}")
        return out

    def send(self, cmd: str) -> None:
        for p in self.procs:
            p.stdin.write(cmd + "\n")
            p.stdin.flush()

    def replies(self) -> list:
        return [self._read(p) for p in self.procs]

    def command(self, cmd: str) -> list:
        self.send(cmd)
        return self.replies()

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                try:
                    p.stdin.write("quit\n")
                    p.stdin.flush()
                except (BrokenPipeError, OSError):
                    pass
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def generated_request(task_id: str, rng: random.Random, demand: int):
    subtasks = [(f"sub{k}", [rng.randint(1, demand) for _ in range(3)],
                 [rng.randint(1, demand) for _ in range(3)]) for k in (1, 2, 3)]
    target = (round(rng.uniform(0, 1000), 1), round(rng.uniform(0, 1000), 1), 0.0)
    return make_request(task_id, subtasks, constraints=[(k, k, 0) for k in range(3)], target=target,
                        max_robots=50, max_time=1e9, max_cost=1e9, min_battery=0.4)


class Bench:
    def __init__(self, a: argparse.Namespace):
        self.a = a
        self.tmp = Path(tempfile.mkdtemp(prefix="coalition_bench_"))
        src = node_binary()
        if not src.is_file():
            raise SystemExit(f"{src} not found: run launch_scripts/setup.sh")
        self.binary = self.tmp / "coalition_node"
        shutil.copy2(src, self.binary)
        self.binary_info = f"{src} (modified {time.strftime('%Y-%m-%d %H:%M', time.localtime(src.stat().st_mtime))})"
        self.logs = REPO_ROOT / "target" / "bench"
        self.logs.mkdir(parents=True, exist_ok=True)
        self.problems: list = []

    def start_node(self, name: str, domain: int, extra=()) -> NodeRunner:
        args = ["--ros-args", "--params-file", str(PARAMS_FILE), *extra]
        return NodeRunner(args, domain, self.logs / f"{name}.log", binary=self.binary)

    def stop_node(self, node: NodeRunner, what: str) -> None:
        code = node.stop(10.0)
        if code != 0:
            self.problems.append(f"{what}: the node exited with code {code} after SIGINT "
                                 f"(log {node.log_path})")

    # -- 1. latency ------------------------------------------------------------------
    def latency(self, n: int, requests: int, demand: int, publishers: int, states: bool = False) -> dict:
        log(f"latency: {n} robots, {requests} requests (D={demand}), {publishers} fleet publisher(s)"
            f"{', a robot_states subscriber' if states else ''}")
        c = Client(f"bench_latency_{n}{'_states' if states else ''}")
        node = self.start_node(f"latency_{n}{'_states' if states else ''}", c.session.domain_id)
        workers = Workers(c.session.domain_id, n, publishers, self.a.seed)
        sink = Workers(c.session.domain_id, 0, 1, 0, sink=True) if states else None
        try:
            c.tasks.wait_matched(60.0)
            if sink is not None:
                sink.command("matched")
            workers.command("matched")
            workers.command("periodic 1.0")
            t_ready = time.monotonic()
            c.wait_fleet(n, 120.0)
            log(f"  fleet known and idle after {time.monotonic() - t_ready:.1f} s")
            time.sleep(2.5)  # two more rounds: battery and pose of every robot known
            rng = random.Random(self.a.seed * 1000 + n)
            samples = []
            expected = 0  # transitions the node should publish
            count0 = sink.command("count")[0]["count"] if sink is not None else 0
            cpu0, wall0 = node.cpu_seconds(), time.monotonic()
            for i in range(-3, requests):  # three warm-up requests
                r = c.solve(generated_request(f"lat{n}-{i + 3}", rng, demand))
                a = r["answer"]
                if a.status != CoalitionAssignment.REJECTED:
                    expected += 2 * a.candidates  # lock, then BUSY or back to IDLE
                if a.status == CoalitionAssignment.ASSIGNED:
                    c.tasks.send_event(a.task_id, TaskEvent.COMPLETED)
                    expected += len(a.robot_ids)  # BUSY -> IDLE
                if i >= 0:
                    samples.append(r)
            cpu1, wall1 = node.cpu_seconds(), time.monotonic()
            received = None
            delivered_after = None
            if sink is not None:
                # Wait until every transition arrived (reliable), or the count
                # stops growing for 5 s, or 120 s.
                last, stable_since = -1, time.monotonic()
                while True:
                    now_count = sink.command("count")[0]["count"] - count0
                    now = time.monotonic()
                    if now_count != last:
                        last, stable_since = now_count, now
                        delivered_after = now - wall1
                    if now_count >= expected or now - stable_since > 5.0 or now - wall1 > 120.0:
                        break
                    time.sleep(0.2)
                received = last
            time.sleep(1.5)
            st = c.last_status()
            hwm, rss = node.status_kb("VmHWM"), node.status_kb("VmRSS")
            statuses = {}
            for r in samples:
                k = STATUS.get(r["answer"].status, "?")
                statuses[k] = statuses.get(k, 0) + 1
            res = {"robots": n, "requests": len(samples), "demand": demand, "statuses": statuses,
                   "states": states, "transitions": (received, expected, delivered_after, wall1 - wall0),
                   "candidates": statistics.median(r["answer"].candidates for r in samples),
                   "members": statistics.median(r["answer"].robot_count for r in samples),
                   "node_cpu": (cpu1 - cpu0) / (wall1 - wall0), "hwm_kb": hwm, "rss_kb": rss,
                   "final_status": st}
            for key in ("e2e", "solve", "other", "in", "out"):
                xs = [r[key] * 1000 for r in samples]
                res[key] = (statistics.median(xs), percentile(xs, 99), max(xs))
            log(f"  e2e median {res['e2e'][0]:.1f} ms p99 {res['e2e'][1]:.1f} ms; solve median "
                f"{res['solve'][0]:.1f} ms; other median {res['other'][0]:.1f} ms; statuses {statuses}; "
                f"VmHWM {hwm} kB")
            if received is not None:
                log(f"  robot_states subscriber received {received:,} transitions of {expected:,} expected, "
                    f"the last {delivered_after:.1f} s after the last answer")
            if st is not None and (st.busy or st.allocated or st.offline):
                self.problems.append(f"latency {n}: after the run the fleet status was {st}")
        finally:
            workers.close()
            if sink is not None:
                sink.close()
            self.stop_node(node, f"latency {n}")
            c.close()
        # The node logs at exit how many transitions its bounded queue dropped
        # for a slow subscriber (the oldest pending ones; the topic is keep last).
        dropped = 0
        for line in node.log_path.read_text(encoding="utf-8", errors="replace").splitlines():
            m = re.search(r"(\d+) state transition\(s\) dropped in all", line)
            if m:
                dropped = int(m.group(1))
        res["dropped"] = dropped
        if received is not None and received + dropped != expected:
            self.problems.append(f"latency {n} with a robot_states subscriber: it received {received:,} "
                                 f"transitions and the node dropped {dropped:,}, {expected:,} expected")
        return res

    # -- 2. message rate ---------------------------------------------------------------
    def rates(self, n: int, rates: list, seconds: float, publishers: int) -> dict:
        log(f"message rate: {n} robots, rates {rates} msg/s, {seconds:g} s each, {publishers} publisher(s)")
        c = Client(f"bench_rate_{n}")
        node = self.start_node(f"rate_{n}", c.session.domain_id, ["-p", "stale_after_s:=2.0"])
        workers = Workers(c.session.domain_id, n, publishers, self.a.seed)
        steps = []
        try:
            c.tasks.wait_matched(60.0)
            workers.command("matched")
            workers.command("periodic 1.0")
            c.wait_fleet(n, 120.0)
            workers.command("stop")
            rng = random.Random(5)
            for k, rate in enumerate(rates):
                round_s = 2 * n / rate
                drops0 = node.udp_drops()
                t0 = time.monotonic()
                workers.send(f"flood {rate / publishers:.1f} {seconds} 0.2 0.9")
                # Node CPU over the first half of the flood (no request yet).
                time.sleep(0.3)
                threads0 = node.thread_cpu()
                cpu0, mb0, c0 = node.cpu_seconds(), machine_busy(), time.monotonic()
                time.sleep(max(0.1, seconds / 2 - 0.3))
                threads1 = node.thread_cpu()
                cpu1, mb1, c1 = node.cpu_seconds(), machine_busy(), time.monotonic()
                # A request in the middle of the flood (all robots have battery 0.2).
                mid = c.solve(make_request(f"mid{k}", [("a", [2, 1, 0], [1, 0, 0])], max_robots=5,
                                           min_battery=0.1), timeout=60.0)
                reps = workers.replies()
                if mid["answer"].status == CoalitionAssignment.ASSIGNED:
                    c.tasks.send_event(mid["answer"].task_id, TaskEvent.COMPLETED)
                final_end = max(r["final_end"] for r in reps)
                time.sleep(max(0.0, final_end + 0.5 - time.monotonic()))
                probe = c.solve(make_request(f"probe{k}", [("a", [1, 0, 0], [0, 0, 0])], max_robots=1,
                                             min_battery=0.5), timeout=60.0)
                drops1 = node.udp_drops()
                pa = probe["answer"]
                if pa.status == CoalitionAssignment.ASSIGNED:
                    c.tasks.send_event(pa.task_id, TaskEvent.COMPLETED)
                warm = t0 + round_s + 1.5
                window = c.statuses_between(warm, final_end)
                offline = max((st.offline for st in window), default=None)
                known = min((st.robots_known for st in window), default=None)
                sent = sum(r["sent"] for r in reps)
                flood_s = max(r["seconds"] for r in reps)
                achieved = sent / flood_s
                final_rate = sum(r["final_sent"] for r in reps) / (
                    max(r["final_end"] for r in reps) - min(r["final_start"] for r in reps))
                pub_cpu = sum(r["cpu"] for r in reps) / max(r["wall"] for r in reps)
                fresh = pa.candidates / n
                busy, total = mb1[0] - mb0[0], mb1[1] - mb0[1]
                step = {
                    "rate": rate, "achieved": achieved, "final_rate": final_rate, "fresh": fresh,
                    "offline": offline, "known": known, "statuses": len(window),
                    "node_cpu": (cpu1 - cpu0) / (c1 - c0), "pub_cpu": pub_cpu,
                    "udp_drops": None if drops0 is None or drops1 is None else drops1 - drops0,
                    "machine": busy / total if total else float("nan"),
                    "mid_e2e": mid["e2e"] * 1000, "mid_solve": mid["solve"] * 1000,
                    "mid_candidates": mid["answer"].candidates,
                    "threads": {t: threads1.get(t, 0) - threads0.get(t, 0) for t in threads1},
                    "wall": c1 - c0,
                }
                step["publisher_bound"] = achieved < 0.95 * rate
                # The node's verdict, at the rate actually sent.
                step["pass"] = fresh >= 0.995 and offline == 0
                steps.append(step)
                top = sorted(step["threads"].items(), key=lambda kv: -kv[1])[:3]
                wall_s = step["wall"]
                top_text = ", ".join(f"{t} {v / wall_s:.0%}" for t, v in top)
                log(f"  {rate:>6} msg/s: sent {achieved:,.0f}/s (last round {final_rate:,.0f}/s), fresh "
                    f"{fresh:.2%}, max offline {offline} over {len(window)} statuses, node UDP drops "
                    f"{step['udp_drops']}, node CPU "
                    f"{step['node_cpu']:.0%} ({top_text}), "
                    f"publishers CPU {pub_cpu:.0%}, machine {step['machine']:.0%}; mid-flood request "
                    f"{step['mid_e2e']:.0f} ms (solve {step['mid_solve']:.0f} ms, {step['mid_candidates']} "
                    f"candidates) -> {'pass' if step['pass'] else 'FAIL'}"
                    f"{' (publisher-bound)' if step['publisher_bound'] else ''}")
                # Let the robots go stale and the releases settle before the next rate.
                time.sleep(1.0)
            hwm, rss = node.status_kb("VmHWM"), node.status_kb("VmRSS")
            return {"robots": n, "steps": steps, "hwm_kb": hwm, "rss_kb": rss, "publishers": publishers,
                    "seconds": seconds}
        finally:
            workers.close()
            self.stop_node(node, "message rate")
            c.close()


def fmt_ms(t) -> str:
    return f"{t[0]:.1f} / {t[1]:.1f}"


def report(a, bench: Bench, lat: list, rate: dict, load_start: str, load_end: str, started: str,
           wall: float) -> str:
    git = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=REPO_ROOT, capture_output=True,
                         text=True).stdout.strip()
    L = []
    L.append("# coalition_node benchmarks")
    L.append("")
    L.append(f"Run {started}{' (--quick)' if a.quick else ''}, {wall:.0f} s; `bash launch_scripts/netns_run.sh "
             f".venv/bin/python tests/python/bench_node.py{' --quick' if a.quick else ''}`.")
    L.append(f"Node: {bench.binary_info}, git `{git}`, params/coalition_node.yaml (qmopso, scaled profile, "
             f"population 100, 100 iterations).")
    L.append(f"Machine: {os.cpu_count()} CPUs, {platform.platform()}; load average (1/5/15 min) "
             f"{load_start} at the start, {load_end} at the end (other builds may have been running).")
    L.append("Clients: rclpy (Jazzy, Fast DDS) in this process; robot battery and pose from separate "
             "rclpy publisher processes (tests/python/bench_fleet.py), all on the same 2 cores as the node.")
    L.append("")
    L.append("## Request-to-assignment latency")
    L.append("")
    L.append("Sequential requests (the next after the previous answer), each answer's members released by "
             "TaskEvent COMPLETED (3 warm-up requests not counted); fleet battery and pose at 1 Hz throughout. "
             "ms, median / p99 (interpolated). other = end-to-end - solve_seconds = in + out: in = request "
             "delivery, queueing, candidate filtering and locking, solver start (up to the answer's header stamp, "
             "minus the solve); out = from that stamp through the fleet update (members BUSY, the other "
             "candidates IDLE) and publishing the answer, which goes out before the state transitions of that "
             "update, to receipt in rclpy. Node CPU = % of one core over the requests. Without a subscriber on "
             "coalition/robot_states the node's transitions go nowhere; the row with one (a separate rclpy "
             "process) shows what a monitoring client costs.")
    L.append("")
    L.append("| robots | requests (D) | answers | candidates (median) | members (median) | end-to-end | solve | "
             "other | other: in | other: out | max e2e | node CPU | node VmHWM |")
    L.append("|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in lat:
        ans = ", ".join(f"{v} {k}" for k, v in sorted(r["statuses"].items()))
        who = f"{r['robots']:,}" + (" + robot_states subscriber" if r["states"] else "")
        L.append(f"| {who} | {r['requests']} (D={r['demand']}) | {ans} | {r['candidates']:.0f} | "
                 f"{r['members']:.0f} | {fmt_ms(r['e2e'])} | {fmt_ms(r['solve'])} | {fmt_ms(r['other'])} | "
                 f"{fmt_ms(r['in'])} | {fmt_ms(r['out'])} | {r['e2e'][2]:.1f} | {r['node_cpu']:.0%} | "
                 f"{(r['hwm_kb'] or 0) / 1024:.1f} MB |")
    for r in lat:
        if r["states"]:
            got, exp, after, span = r["transitions"]
            after = after or 0.0
            L.append("")
            dropped = r.get("dropped", 0)
            L.append(f"The robot_states subscriber (rclpy) received {got:,} of the {exp:,} transitions the node had "
                     f"to publish (2 per candidate and request, 1 per member released), the last {after:.1f} s "
                     f"after the last answer: about {got / max(after + span, 1e-9):,.0f} transitions/s from the "
                     f"first request on; the answers did not wait for them. The node dropped {dropped:,} (the "
                     f"oldest pending ones, once its bounded queue in front of the writer was full; the topic is "
                     f"keep last 1000, so DDS lets a slow reader miss old samples too)"
                     f"{'' if got + dropped == exp else ', and the rest is MISSING'}. Node peak RSS in that run: "
                     f"{(r['hwm_kb'] or 0) / 1024:.1f} MB.")
    L.append("")
    L.append("## Robot state message rate (battery + pose) at 10,000 robots")
    L.append("")
    L.append(f"Criterion: for {rate['seconds']:g} s the {rate['publishers']} publisher processes send battery "
             "0.2, then one last round of every robot at battery 0.9 at the same rate, then stop; 0.5 s later "
             "a probe request (min_battery 0.5) counts candidates = robots whose last message the node had "
             "received and applied (fresh). The node keeps up with the rate it was sent when fresh >= 99.5% "
             "and no robot was OFFLINE (stale_after_s 2.0) in any fleet status after the first round. "
             "Publishers reached the target when they sent >= 95% of it (else the publisher side was the "
             "bottleneck). Node UDP drops: datagrams the kernel dropped on the node's sockets (receive buffer "
             "full; /proc/net/udp) during the step. Node CPU is % of one core (user + system, all threads) over "
             "the first half of the flood (before the mid-flood request), and per "
             "message sent; machine = both cores busy. The mid-flood request asks for 5 robots out of all "
             "10,000 (all candidates: 20,000 lock/release transitions).")
    L.append("")
    L.append("| target msg/s | sent msg/s | last round msg/s | fresh | max OFFLINE | node UDP drops | node keeps up | "
             "publishers reached target | node CPU | node CPU per msg | publishers CPU | machine busy | "
             "mid-flood request e2e (solve) |")
    L.append("|---:|---:|---:|---:|---:|---:|---|---|---:|---:|---:|---:|---:|")
    for s in rate["steps"]:
        per_msg = s["node_cpu"] / s["achieved"] * 1e6 if s["achieved"] else float("nan")
        L.append(f"| {s['rate']:,} | {s['achieved']:,.0f} | {s['final_rate']:,.0f} | {s['fresh']:.2%} | "
                 f"{s['offline']} | {s['udp_drops']} | {'yes' if s['pass'] else 'NO'} | {'no' if s['publisher_bound'] else 'yes'} | "
                 f"{s['node_cpu']:.0%} | {per_msg:.1f} us | {s['pub_cpu']:.0%} | {s['machine']:.0%} | "
                 f"{s['mid_e2e']:.0f} ms ({s['mid_solve']:.0f} ms) |")
    passed = [s for s in rate["steps"] if s["pass"]]
    best = max(passed, key=lambda s: s["achieved"]) if passed else None
    L.append("")
    if best:
        L.append(f"Highest rate the node kept up with: {best['achieved']:,.0f} msg/s sent (target step "
                 f"{best['rate']:,}; the goal is 20,000 msg/s = 10,000 robots at 1 Hz battery + pose).")
    else:
        L.append("The node kept up with none of the rates.")
    failed = [s for s in rate["steps"] if not s["pass"]]
    if failed:
        L.append("Rates the node did not keep up with: " + ", ".join(
            f"{s['achieved']:,.0f} msg/s (fresh {s['fresh']:.2%}, max OFFLINE {s['offline']})" for s in failed) + ".")
    bound = [s for s in rate["steps"] if s["publisher_bound"]]
    if bound:
        L.append(f"Publisher-bound from the {min(s['rate'] for s in bound):,} msg/s step on: the rclpy publishers "
                 f"sent at most {max(s['achieved'] for s in rate['steps']):,.0f} msg/s on the 2 cores they share "
                 "with the node, so higher rates were not reached; the node's limit lies above what was sent.")
    costs = sorted(s["node_cpu"] / s["achieved"] for s in rate["steps"] if s["achieved"] and s["node_cpu"] > 0)
    if costs:
        L.append(f"Node CPU per message ranged {costs[0] * 1e6:.1f}-{costs[-1] * 1e6:.1f} us (median "
                 f"{statistics.median(costs) * 1e6:.1f} us; noisy: both cores were busy, see machine busy and "
                 f"the load average). A rough extrapolation, not a measurement: one free core would absorb "
                 f"about {1 / statistics.median(costs):,.0f} msg/s at the median cost "
                 f"({1 / costs[-1]:,.0f} at the worst).")
    top = rate["steps"][-1]
    threads = sorted(top["threads"].items(), key=lambda kv: -kv[1])
    L.append(f"Node threads at {top['rate']:,} msg/s (CPU % of one core): "
             + ", ".join(f"{t} {v / top['wall']:.0%}" for t, v in threads if v > 0) + ".")
    L.append("")
    L.append("## Peak memory at 10,000 robots")
    L.append("")
    L.append("| run | VmHWM (peak RSS) | VmRSS at the end | target |")
    L.append("|---|---:|---:|---:|")
    for r in lat:
        if r["robots"] >= 10000:
            what = "latency run + robot_states subscriber" if r["states"] else "latency run"
            L.append(f"| {what} ({r['requests'] + 3} requests) | {(r['hwm_kb'] or 0) / 1024:.1f} MB | "
                     f"{(r['rss_kb'] or 0) / 1024:.1f} MB | 100 MB |")
    L.append(f"| message rate run (up to {rate['steps'][-1]['rate']:,} msg/s) | {(rate['hwm_kb'] or 0) / 1024:.1f} MB"
             f" | {(rate['rss_kb'] or 0) / 1024:.1f} MB | 100 MB |")
    if bench.problems:
        L.append("")
        L.append("## Problems seen")
        L.append("")
        L.extend(f"- {p}" for p in bench.problems)
    L.append("")
    return "\n".join(L)


def main() -> int:
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        print("refusing to run: run through launch_scripts/netns_run.sh (DDS must stay on loopback)",
              file=sys.stderr)
        return 2
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="20 requests, fewer and shorter rate steps")
    p.add_argument("--requests", type=int, default=None, help="requests per fleet size (100; quick 20)")
    p.add_argument("--rates", default=None,
                   help="comma-separated msg/s (default 20000,30000,40000,50000,60000,80000; quick 20000,40000)")
    p.add_argument("--step-seconds", type=float, default=None, help="flood seconds per rate (4; quick 3)")
    p.add_argument("--publishers", type=int, default=2, help="fleet publisher processes at 10,000 robots (2)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--skip-latency", action="store_true")
    p.add_argument("--out", default=None,
                   help="results/node_bench.md (--quick: results/node_bench_quick.md, so a quick run does not "
                        "overwrite the full one)")
    a = p.parse_args()
    requests = a.requests or (20 if a.quick else 100)
    rates = [int(x) for x in a.rates.split(",")] if a.rates else (
        [20000, 40000] if a.quick else [20000, 30000, 40000, 50000, 60000, 80000])
    seconds = a.step_seconds or (3.0 if a.quick else 4.0)

    started = time.strftime("%Y-%m-%d %H:%M:%S")
    load_start = loadavg()
    t0 = time.monotonic()
    bench = Bench(a)
    log(f"load average {load_start}; node binary {bench.binary_info}")
    try:
        lat = []
        if not a.skip_latency:
            lat.append(bench.latency(1000, requests, 4, 1))
            lat.append(bench.latency(10000, requests, 20, a.publishers))
            lat.append(bench.latency(10000, max(5, requests // 10), 20, a.publishers, states=True))
        rate = bench.rates(10000, rates, seconds, a.publishers)
    finally:
        shutil.rmtree(bench.tmp, ignore_errors=True)
    text = report(a, bench, lat, rate, load_start, loadavg(), started, time.monotonic() - t0)
    out = Path(a.out or REPO_ROOT / "results" / ("node_bench_quick.md" if a.quick else "node_bench.md"))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print()
    print(text)
    log(f"written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
