"""Benchmark of many requests published together, over ROS 2 against
target/release/coalition_node. Not a test.

    launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_waves.py [--cases big,scarce]

Each case publishes its requests back to back (priorities 0-2, seeded) on a
generated fleet, once with the defaults (requests pending together planned as
one wave, `plan_together` true) and once one by one in arrival order
(`plan_together:=false`, first come, first served), in this same run:

- big: 10,000 robots, 200 requests;
- scarce: 300 robots, 60 requests (robots run short).

Checked per run: every request answered once, no robot in two coalitions, every
coalition passing the model check (the bench exits non-zero when a run fails one,
after writing the table). Reported: tasks staffed per priority level,
summed arrival time of the staffed tasks (the answers' `time`), the last
answer's delay after the last request was published, and the median latency.
Writes results/waves.md and prints it.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from coalition_msgs.msg import CoalitionAssignment, TaskRequest  # noqa: E402

from bench_concurrency import close, collect, loadavg, start  # noqa: E402
from harness import RosSession, generate_robots, make_request, names  # noqa: E402
from harness.checks import assert_covers  # noqa: E402
from harness.node_proc import REPO_ROOT  # noqa: E402
from harness.session import wait_subscribers  # noqa: E402

CASES = {"big": (10_000, 200, 101), "scarce": (300, 60, 102)}
MODES = {"waves": [], "one by one": ["-p", "plan_together:=false"]}


def requests(n: int, seed: int):
    rng = random.Random(seed)
    out = []
    for k in range(n):
        sensing = [float(rng.randint(0, 2)) for _ in range(3)]
        actuating = [float(rng.randint(0, 2)) for _ in range(3)]
        if not any(sensing + actuating):
            sensing[0] = 1.0
        out.append(make_request(f"w{k:03d}", [("s", sensing, actuating)], min_battery=0.2,
                                target=(rng.uniform(0, 1000), rng.uniform(0, 1000), 0.0),
                                priority=rng.randint(0, 2)))
    return out


def run(session, tmp: Path, case: str, mode: str):
    robots_n, n, seed = CASES[case]
    robots = generate_robots(robots_n, seed=seed)
    rig = start(session, tmp / f"{case}-{mode}".replace(" ", "-"), MODES[mode], robots, depth=2 * n)
    try:
        pub = session.node.create_publisher(TaskRequest, names.topic("/", names.TASK_REQUESTS), names.qos(n))
        wait_subscribers(session, pub)
        reqs = requests(n, seed)
        by_id = {r.task_id: r for r in reqs}
        mark = rig.outputs.assignments.mark()
        load = loadavg()
        sent = {}
        for r in reqs:
            pub.publish(r)
            sent[r.task_id] = time.monotonic()
        got, count = collect(rig, mark, set(by_id), 300.0)
        last_sent = max(sent.values())
        owner, bad, staffed, total = {}, [], {}, 0.0
        for tid, (_, a) in got.items():
            level = by_id[tid].priority
            staffed.setdefault(level, [0, 0])[1] += 1
            if a.status != CoalitionAssignment.ASSIGNED:
                continue
            staffed[level][0] += 1
            total += a.time
            try:
                assert_covers(a, by_id[tid], rig.robots)
            except AssertionError as e:
                bad.append(f"{tid}: {e}")
            for rid in a.robot_ids:
                if rid in owner:
                    bad.append(f"{rid} in {owner[rid]} and {tid}")
                owner[rid] = tid
        lat = [got[t][0] - sent[t] for t in by_id]
        return {
            "case": case, "mode": mode, "answered": len(got), "once": all(c == 1 for c in count.values()),
            "staffed": staffed, "sum_time": total, "bad": bad,
            "last": max(arrived for arrived, _ in got.values()) - last_sent,
            "median": statistics.median(lat), "load": load,
        }
    finally:
        close(rig)


def table(rows):
    out = ["| case | mode | answered (each once) | staffed by priority 2 / 1 / 0 | staffed | summed arrival (s) | "
           "last answer after last request (s) | latency median (s) | model check failures | load at start |",
           "|---|---|---:|---|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        s = r["staffed"]
        levels = " / ".join(f"{s.get(p, [0, 0])[0]} of {s.get(p, [0, 0])[1]}" for p in (2, 1, 0))
        out.append(f"| {r['case']} | {r['mode']} | {r['answered']} ({r['once']}) | {levels} | "
                   f"{sum(v[0] for v in s.values())} | {r['sum_time']:.1f} | {r['last']:.2f} | "
                   f"{r['median']:.2f} | {len(r['bad'])} | {r['load']} |")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="big,scarce")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases.split(","):
            for mode in MODES:
                print(f"[bench] {case} / {mode}", flush=True)
                # A session (DDS domain) of its own: no robot of a run before is heard.
                with RosSession() as session:
                    rows.append(run(session, Path(tmp), case, mode))
    git = __import__("subprocess").run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                       cwd=REPO_ROOT).stdout.strip()
    lines = ["# Many requests published together: waves against one by one", "",
             f"Run {time.strftime('%Y-%m-%d %H:%M:%S')}, git `{git}`: "
             f"`launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_waves.py --cases {args.cases}`.",
             "Requests published back to back by rclpy (priorities 0-2, seeded); `waves`: the defaults "
             "(`plan_together` true, `planning_window_s` 0.005); `one by one`: `-p plan_together:=false` "
             "(first come, first served, several solves at once). Node parameters otherwise as in "
             "bench_concurrency.py (`stale_after_s` 30).", ""] + table(rows)
    for r in rows:
        for b in r["bad"][:5]:
            lines.append(f"- {r['case']} / {r['mode']}: {b}")
    text = "\n".join(lines) + "\n"
    (REPO_ROOT / "results" / "waves.md").write_text(text, encoding="utf-8")
    print(text)
    failed = [f"{r['case']} / {r['mode']}" for r in rows if not r["once"] or r["bad"]]
    if failed:
        sys.exit(f"[bench] checks failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
