"""Benchmarks of concurrent solving, the state stream and bounded input, over
ROS 2 against target/release/coalition_node. Not a test.

    launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_concurrency.py [--only burst,reader,flood]

1. Burst: 1,000 small requests (one sub-task, one sensing and one actuating
   unit, max_robots 3, min_battery 0.4, targets spread over 1 km) published
   back to back on 10,000 robots, default solver parameters (population 100,
   100 iterations), once with concurrent_solves 1 (serial) and once with the
   default (concurrent), in this same run. Checked: every request answered
   once, every answer ASSIGNED and passing the model check (assert_covers),
   no robot in two coalitions.
2. Slow reader: a separate rclpy process reads coalition/robot_states taking
   2 ms per message while 100 requests are solved on 10,000 robots. Checked:
   every member's BUSY with its task arrived, and once drained the reader's
   last known state of every robot equals the node's (members BUSY in their
   task, every other robot IDLE).
3. Flood: 100,000 requests published as fast as rclpy can on 1,000 robots
   (max_queued_requests at its default, 10,000). Checked: node peak RSS
   (VmHWM), every request beyond the bound answered REJECTED naming
   max_queued_requests, the fleet's BUSY robots are exactly the members of the
   accepted requests' answers, and a valid request sent after is answered.
Writes results/concurrency.md and prints it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from coalition_msgs.msg import CoalitionAssignment, TaskRequest  # noqa: E402

from harness import Rig, RosSession, generate_robots, make_request, names  # noqa: E402
from harness.checks import assert_covers  # noqa: E402
from harness.node_proc import REPO_ROOT  # noqa: E402
from harness.session import wait_subscribers  # noqa: E402

N = 10_000
BURST = 1000
READER_REQUESTS = 100
FLOOD = 100_000
FLOOD_ROBOTS = 1000
# Not a solver parameter: the in-process fleet simulator shares the 2 cores.
COMMON = ["-p", "stale_after_s:=30.0"]


def log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def loadavg() -> str:
    with open("/proc/loadavg", encoding="ascii") as f:
        return " ".join(f.read().split()[:3])


def vm(pid: int, key: str) -> float:
    """VmHWM / VmRSS of `pid` in MB."""
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def pct(v, q):
    s = sorted(v)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def burst_requests(prefix: str, n: int):
    return [make_request(f"{prefix}{k:04d}", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.4,
                         target=((37.0 * k) % 1000.0, (91.0 * k) % 1000.0, 0.0)) for k in range(n)]


def start(session, tmp: Path, args, robots, transitions=False, depth=2 * BURST, period_s=1.0):
    rig = Rig(session, tmp, transitions=transitions, assignments_depth=depth)
    rig.start_node(COMMON + list(args))
    rig.start_fleet(robots, period_s=period_s, batch_size=500)
    rig.outputs.wait_matched()
    rig.tasks.wait_matched()
    rig.fleet.wait_matched()
    n = len(robots)
    rig.outputs.wait_status_counts(timeout=120.0, robots_known=n, idle=n, offline=0)
    rig.fleet.wait_rounds(2, timeout=30.0)
    return rig


def close(rig):
    try:
        rig.close()
    finally:
        if rig.node is not None and rig.node.running:
            rig.node.kill()


def collect(rig, mark, ids, timeout):
    """First answer per task id among `ids` (arrival time, message), and how
    many revision-0 answers each got."""
    got, count = {}, {}
    cursor = [mark]

    def drain():
        new = rig.outputs.assignments.items(cursor[0])
        cursor[0] += len(new)
        for arrived, a in new:
            if a.task_id in ids and a.revision == 0:
                count[a.task_id] = count.get(a.task_id, 0) + 1
                got.setdefault(a.task_id, (arrived, a))
        return len(got) == len(ids)
    rig.session.wait_until(drain, timeout, f"answers to {len(ids)} requests")
    time.sleep(0.5)
    drain()
    return got, count


def run_burst(session, tmp: Path, mode: str, extra):
    robots = generate_robots(N, seed=93)
    rig = start(session, tmp / mode, extra, robots)
    try:
        pub = session.node.create_publisher(TaskRequest, names.topic("/", names.TASK_REQUESTS), names.qos(BURST))
        wait_subscribers(session, pub)
        reqs = burst_requests(f"{mode[0]}", BURST)
        by_id = {r.task_id: r for r in reqs}
        mark = rig.outputs.assignments.mark()
        load = loadavg()
        t0 = time.monotonic()
        sent = {}
        for r in reqs:
            pub.publish(r)
            sent[r.task_id] = time.monotonic()
        got, count = collect(rig, mark, set(by_id), 300.0)
        t_end = max(arrived for arrived, _ in got.values())
        owner, statuses, bad = {}, {}, []
        for tid, (_, a) in got.items():
            statuses[a.status] = statuses.get(a.status, 0) + 1
            if a.status == CoalitionAssignment.ASSIGNED:
                try:
                    assert_covers(a, by_id[tid], rig.robots)
                except AssertionError as e:
                    bad.append(f"{tid}: {e}")
                for rid in a.robot_ids:
                    if rid in owner:
                        bad.append(f"{rid} in {owner[rid]} and {tid}")
                    owner[rid] = tid
        lat = [got[t][0] - sent[t] for t in by_id]
        resolves = rig.node.log_text().count("solved again")
        hwm = vm(rig.node.proc.pid, "VmHWM")
        return {
            "mode": mode, "total": t_end - t0, "answered": len(got), "once": all(c == 1 for c in count.values()),
            "statuses": statuses, "model_check_failures": bad, "members": len(owner),
            "median": statistics.median(lat), "p99": pct(lat, 0.99), "max": max(lat),
            "resolves": resolves, "load": load, "hwm": hwm,
        }
    finally:
        close(rig)


def run_reader(session, tmp: Path):
    robots = generate_robots(N, seed=95)
    out = tmp / "reader.json"
    env = dict(os.environ, ROS_DOMAIN_ID=str(session.domain_id))
    reader = subprocess.Popen([sys.executable, str(HERE / "slow_reader.py"), str(out), "--delay-ms", "2",
                               "--idle-s", "10"], env=env)
    rig = start(session, tmp / "reader", [], robots)
    try:
        session.wait_until(lambda: Path(str(out) + ".ready").exists(), 30.0, "slow reader up")
        time.sleep(3.0)
        reqs = burst_requests("s", READER_REQUESTS)
        by_id = {r.task_id: r for r in reqs}
        pub = session.node.create_publisher(TaskRequest, names.topic("/", names.TASK_REQUESTS), names.qos(BURST))
        wait_subscribers(session, pub)
        mark = rig.outputs.assignments.mark()
        t0 = time.monotonic()
        for r in reqs:
            pub.publish(r)
        got, _ = collect(rig, mark, set(by_id), 300.0)
        t_answers = time.monotonic() - t0
        members = {}
        for tid, (_, a) in got.items():
            if a.status == CoalitionAssignment.ASSIGNED:
                for rid in a.robot_ids:
                    members[rid] = tid
        st = rig.outputs.wait_status(lambda s: s.tasks_queued == 0 and s.busy == len(members), 60.0,
                                     rig.outputs.status.mark(), what="settled fleet")
        reader.wait(timeout=900)
        t_drained = time.monotonic() - t0
        seen = json.loads(out.read_text())
        last = seen["last"]
        lost = [rid for rid, tid in members.items() if tid not in seen["busy"].get(rid, [])]
        wrong = []
        for rid in robots:
            want = [2, members[rid.id]] if rid.id in members else [0]
            have = last.get(rid.id)
            if rid.id in members:
                if have != want:
                    wrong.append((rid.id, have, want))
            elif have is not None and have[0] != 0:
                wrong.append((rid.id, have, want))
        log_text = rig.node.log_text()
        merged = [ln for ln in log_text.splitlines() if "merged into a pending one" in ln]
        return {"members": len(members), "messages": seen["messages"], "lost": len(lost), "wrong": len(wrong),
                "wrong_examples": wrong[:5], "answers_s": t_answers, "drained_s": t_drained,
                "status_busy": st.busy, "merged": merged}
    finally:
        if reader.poll() is None:
            reader.kill()
        close(rig)


def run_flood(session, tmp: Path):
    robots = generate_robots(FLOOD_ROBOTS, seed=97)
    for i, r in enumerate(robots):
        r.battery = 0.9 if i % 2 == 0 else 0.3
    rig = start(session, tmp / "flood", [], robots, depth=FLOOD + 10, period_s=1.0)
    try:
        pub = session.node.create_publisher(TaskRequest, names.topic("/", names.TASK_REQUESTS), names.qos(FLOOD))
        wait_subscribers(session, pub)
        reqs = [make_request(f"f{k:06d}", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.5,
                             target=((37.0 * k) % 1000.0, (91.0 * k) % 1000.0, 0.0)) for k in range(FLOOD)]
        mark = rig.outputs.assignments.mark()
        load = loadavg()
        t0 = time.monotonic()
        for r in reqs:
            pub.publish(r)
        t_sent = time.monotonic() - t0
        ids = {r.task_id for r in reqs}
        try:
            got, count = collect(rig, mark, ids, 600.0)
        except Exception as e:  # noqa: BLE001 - report what arrived
            log(f"flood: {e}")
            got = {a.task_id: (t, a) for t, a in rig.outputs.assignments.items(mark) if a.task_id in ids}
            count = {}
        t_all = time.monotonic() - t0
        hwm = vm(rig.node.proc.pid, "VmHWM")
        rejected = [a for _, a in got.values() if a.status == CoalitionAssignment.REJECTED]
        bound = [a for a in rejected if a.reason.startswith("max_queued_requests")]
        members = {}
        for _, a in got.values():
            if a.status == CoalitionAssignment.ASSIGNED:
                for rid in a.robot_ids:
                    members[rid] = a.task_id
        st = rig.outputs.wait_status(lambda s: s.tasks_queued == 0, 60.0, rig.outputs.status.mark(),
                                     what="queue empty")
        after = make_request("after-flood", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.1)
        t1 = time.monotonic()
        a = rig.solve(after, timeout=60.0)
        return {"sent_s": t_sent, "answered": len(got), "all_s": t_all, "rejected": len(rejected),
                "rejected_bound": len(bound), "example": bound[0].reason if bound else "",
                "assigned": sum(1 for _, x in got.values() if x.status == CoalitionAssignment.ASSIGNED),
                "infeasible": sum(1 for _, x in got.values() if x.status == CoalitionAssignment.INFEASIBLE),
                "members": len(members), "status_busy": st.busy, "hwm": hwm, "load": load,
                "once": all(c == 1 for c in count.values()) if count else None,
                "after": (a.status, time.monotonic() - t1, len(a.robot_ids))}
    finally:
        close(rig)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="burst,reader,flood")
    args = ap.parse_args()
    only = set(args.only.split(","))
    res = {}
    start_load = loadavg()
    t_start = time.strftime("%Y-%m-%d %H:%M:%S")
    git = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO_ROOT, capture_output=True,
                         text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if "burst" in only:
            for mode, extra in (("serial", ["-p", "concurrent_solves:=1"]), ("concurrent", [])):
                with RosSession() as s:
                    log(f"burst {mode}")
                    res[mode] = run_burst(s, tmp, mode, extra)
                    log(json.dumps(res[mode]))
        if "reader" in only:
            with RosSession() as s:
                log("slow reader")
                res["reader"] = run_reader(s, tmp)
                log(json.dumps(res["reader"]))
        if "flood" in only:
            with RosSession() as s:
                log("flood")
                res["flood"] = run_flood(s, tmp)
                log(json.dumps(res["flood"]))
    text = report(res, t_start, start_load, git, args.only)
    (REPO_ROOT / "results" / "concurrency.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


def report(res, t_start, start_load, git, only) -> str:
    lines = [
        "# Concurrent solving, the state stream, bounded input",
        "",
        f"Run {t_start}, git `{git}`: `bash launch_scripts/netns_run.sh .venv/bin/python "
        f"tests/python/bench_concurrency.py --only {only}`.",
        f"Machine: {os.cpu_count()} CPUs, {platform.platform()}; load average (1/5/15 min) {start_load} at the "
        f"start, {loadavg()} at the end. Node: target/release/coalition_node, params/coalition_node.yaml "
        "defaults (qmopso, scaled, population 100, 100 iterations, solver_threads 0) with stale_after_s 30 "
        "(the in-process fleet simulator, battery and pose of every robot at 1 Hz, shares the 2 cores).",
        "",
    ]
    if "serial" in res or "concurrent" in res:
        lines += ["## 1,000 requests on 10,000 robots", "",
                  "| mode | all answered in | answers | each once | statuses | model check failures | "
                  "robots in coalitions | latency median / p99 / max | re-solves | node VmHWM | load at start |",
                  "|---|---:|---:|---|---|---:|---:|---:|---:|---:|---|"]
        for m in ("serial", "concurrent"):
            r = res.get(m)
            if not r:
                continue
            st = ", ".join(f"{ {0: 'ASSIGNED', 1: 'INFEASIBLE', 2: 'REJECTED'}[k]} {v}"
                           for k, v in sorted(r["statuses"].items()))
            lines.append(f"| {m} | {r['total']:.1f} s | {r['answered']} | {r['once']} | {st} | "
                         f"{len(r['model_check_failures'])} | {r['members']} (disjoint: "
                         f"{not any(' in ' in x for x in r['model_check_failures'])}) | "
                         f"{r['median']:.2f} / {r['p99']:.2f} / {r['max']:.2f} s | {r['resolves']} | "
                         f"{r['hwm']:.1f} MB | {r['load']} |")
        if "serial" in res and "concurrent" in res:
            lines += ["", f"Concurrent / serial end-to-end time: {res['concurrent']['total'] / res['serial']['total']:.2f} "
                      "(serial = `-p concurrent_solves:=1`, one solve at a time on both cores; concurrent = the "
                      "default, two solves at once on one thread each). Re-solves: selections found taken by an "
                      "earlier commit (count of \"solved again\" in the node log)."]
        lines.append("")
    if "reader" in res:
        r = res["reader"]
        lines += ["## Slow robot_states reader (2 ms per message), 100 requests on 10,000 robots", "",
                  f"Members: {r['members']}; transitions received by the reader: {r['messages']}; member BUSY "
                  f"transitions lost: {r['lost']}; robots whose last state the reader knows wrongly once drained: "
                  f"{r['wrong']} {r['wrong_examples'] if r['wrong'] else ''}; answers all in after "
                  f"{r['answers_s']:.1f} s, reader drained after {r['drained_s']:.1f} s (10 s idle included); "
                  f"FleetStatus busy {r['status_busy']}.", ""]
        for m in r["merged"]:
            lines.append(f"Node log: `{m.strip()[:300]}`")
        lines.append("")
    if "flood" in res:
        r = res["flood"]
        lines += ["## Flood of 100,000 requests on 1,000 robots (max_queued_requests 10,000)", "",
                  f"Published in {r['sent_s']:.1f} s ({FLOOD / r['sent_s']:.0f}/s, rclpy's own loop); answers "
                  f"received for {r['answered']} of {FLOOD} (each once: {r['once']}) after {r['all_s']:.1f} s: "
                  f"ASSIGNED {r['assigned']}, INFEASIBLE {r['infeasible']}, REJECTED {r['rejected']} "
                  f"({r['rejected_bound']} naming max_queued_requests). Node peak RSS (VmHWM): {r['hwm']:.1f} MB "
                  f"(target < 150 MB). Robots in the accepted answers: {r['members']}; FleetStatus busy after: "
                  f"{r['status_busy']}. A valid request after the flood: status {r['after'][0]} "
                  f"({r['after'][2]} robots) in {r['after'][1]:.2f} s. Load at the start: {r['load']}.",
                  "", f"Example reason: \"{r['example']}\"", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
