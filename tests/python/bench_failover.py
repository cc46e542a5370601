"""Benchmark of the hot standby's takeover, across hosts, against
target/release/coalition_node. Not a test.

    launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_failover.py [--runs 20]
        [--robots 1000] [--requests 200] [--seed 1]

Each run makes fresh hosts (harness/hosts.py: a, b and fleet, network namespaces
joined only through a bridge), starts the active in host a (`instance_rank` 0)
and the standby in host b (rank 1), both with the default `failover_lease_s`,
a fleet of `--robots` robots in host fleet, publishes a burst of `--requests`
requests and kill -9s the active when a seeded number of them (0 to half the
burst) are answered (harness/standby.py, `kill_during_burst`).

Checked per run: every request answered once per term and with one coalition
over both instances' outputs, no robot in two coalitions, the standby taking
over at term + 1. Measured: the time from the kill to the standby's first
output (its first assignment at its term, arrival in the fleet host; the
target is at most 1 s). Writes results/failover.md and prints it; exits 1 when
a run fails a check or misses the target.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from harness.node_proc import REPO_ROOT  # noqa: E402
from harness.standby import StandbyRig, burst_requests, kill_during_burst  # noqa: E402

TARGET_S = 1.0
DOMAIN_ID = 29


def loadavg() -> str:
    with open("/proc/loadavg", encoding="ascii") as f:
        return " ".join(f.read().split()[:3])


def one_run(tmp: Path, run: int, args, kill_after: int) -> dict:
    rig = StandbyRig(tmp / f"run{run}", DOMAIN_ID, tag=f"r{run}")
    try:
        rig.start_pair(args.robots, args.seed + run, period_s=1.0, timeout=180)
        load = loadavg()
        result = kill_during_burst(rig, burst_requests(args.requests, seed=args.seed + run), kill_after)
        result["load"] = load
        return result
    finally:
        rig.close()


def percentile(values, q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def report(args, rows) -> tuple:
    git = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                         cwd=REPO_ROOT).stdout.strip()
    lat = [r["latency"] for r in rows if "latency" in r]
    failed = [r for r in rows if r.get("error") or r.get("problems")]
    late = [x for x in lat if x > TARGET_S]
    binary = os.environ.get("COALITION_NODE_BIN")
    env = f"COALITION_NODE_BIN={binary} " if binary else ""
    lines = ["# Failover: kill -9 of the active during a burst", "",
             f"Run {time.strftime('%Y-%m-%d %H:%M:%S')}, git `{git}`: "
             f"`{env}launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_failover.py --runs {args.runs} "
             f"--robots {args.robots} --requests {args.requests} --seed {args.seed}`.",
             "Each run: fresh hosts a, b, fleet (network namespaces joined only through a bridge, MTU 1500), "
             "the active in a (rank 0), the standby in b (rank 1), default `failover_lease_s`, the fleet "
             f"and the operators in fleet; a burst of {args.requests} requests on {args.robots} robots, "
             "kill -9 of the active after a seeded number of answers. Latency: from the kill to the standby's "
             f"first assignment at its term, as received in the fleet host (target: at most {TARGET_S:.0f} s); "
             "`b announced ACTIVE`: from the kill to b's first ACTIVE announcement on `coalition/leader`.", ""]
    if lat:
        lines += [f"Latency over {len(lat)} runs: min {min(lat):.3f} s, median {statistics.median(lat):.3f} s, "
                  f"p90 {percentile(lat, 0.9):.3f} s, max {max(lat):.3f} s; "
                  f"{len(lat) - len(late)} of {len(lat)} within {TARGET_S:.0f} s.", ""]
    lines += [f"Runs failing a check or erroring: {len(failed)} of {len(rows)}.", "",
              "| run | kill after answers | answered before the kill | term | latency (s) | "
              "b announced ACTIVE (s) | problems | load |",
              "|---:|---:|---:|---|---:|---:|---|---|"]
    for r in rows:
        if r.get("error"):
            lines.append(f"| {r['run']} | {r['kill_after']} | | | | | error: {r['error']} | |")
            continue
        problems = "; ".join(r["problems"][:3]) or "none"
        lines.append(f"| {r['run']} | {r['kill_after']} | {r['answered_before_kill']} | "
                     f"{r['old_term']} -> {r['new_term']} | {r['latency']:.3f} | {r['announced']:.3f} | {problems} | "
                     f"{r['load']} |")
    return "\n".join(lines) + "\n", bool(failed or late or not lat)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--robots", type=int, default=1000)
    ap.add_argument("--requests", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            kill_after = rng.randint(0, args.requests // 2)
            print(f"[bench] run {run}: kill after {kill_after} answers", flush=True)
            try:
                row = one_run(Path(tmp), run, args, kill_after)
            except Exception as e:  # a run that errors is reported, the others still run
                traceback.print_exc()
                row = {"error": f"{type(e).__name__}: {str(e).splitlines()[0][:200]}"}
            rows.append({"run": run, "kill_after": kill_after, **row})
    text, bad = report(args, rows)
    (REPO_ROOT / "results" / "failover.md").write_text(text, encoding="utf-8")
    print(text)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
