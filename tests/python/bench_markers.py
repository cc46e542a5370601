"""Measures the node's RViz markers as rclpy receives them (not a test):
for fleets of N robots, the messages per picture, their serialized sizes,
and how many pictures arrived whole; once with the tests' Fast DDS profile
(4 MB socket buffers) and once, with --default-buffers, with Fast DDS's
default buffers (what RViz and most users have). Writes (appends)
results/markers.md.

    launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_markers.py
    launch_scripts/netns_run.sh .venv/bin/python tests/python/bench_markers.py --default-buffers
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_BUFFERS = "--default-buffers" in sys.argv
if DEFAULT_BUFFERS:
    # Before rclpy loads: a profile file that changes nothing.
    _empty = Path(tempfile.mkdtemp()) / "empty_profile.xml"
    _empty.write_text('<?xml version="1.0" encoding="UTF-8" ?>\n'
                      '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n')
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(_empty)

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import Rig, RosSession, generate_robots  # noqa: E402
from harness.node_proc import REPO_ROOT  # noqa: E402
from test_markers import MAX_MESSAGE_BYTES, Pictures  # noqa: E402

CASES = [(1000, 4.0, 0.5), (10_000, 1.0, 2.0)]  # robots, markers_rate_hz, fleet period
PICTURES = 20


def measure(n, rate, period, log_dir):
    with RosSession() as s:
        rig = Rig(s, log_dir)
        rig.start_node(["-p", f"markers_rate_hz:={rate}"])
        pictures = Pictures(s)
        rig.start_fleet(generate_robots(n, seed=13), period_s=period)
        rig.wait_ready(timeout=180.0)
        first = len(pictures.stamps())
        s.wait_until(lambda: len(pictures.stamps()) >= first + PICTURES + 1, PICTURES / rate + 60, "pictures")
        stamps = pictures.stamps()[first:first + PICTURES]
        whole = sum(1 for st in stamps if len(pictures.robot_points(st)) == n)
        msgs = [len(pictures.by_stamp[st]) for st in stamps]
        seconds = [a + b * 1e-9 for a, b in stamps]
        gaps = sorted(y - x for x, y in zip(seconds, seconds[1:]))
        rig.close()
        return {"robots": n, "rate": rate, "pictures": len(stamps), "whole": whole,
                "messages": f"{min(msgs)}-{max(msgs)}", "max_bytes": max(pictures.sizes),
                "median_gap": gaps[len(gaps) // 2]}


def main():
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n, rate, period in CASES:
            rows.append(measure(n, rate, period, Path(d)))
            print(rows[-1], flush=True)
    out = REPO_ROOT / "results" / "markers.md"
    flag = " --default-buffers" if DEFAULT_BUFFERS else ""
    profile = ("Fast DDS defaults (an empty profile)" if DEFAULT_BUFFERS
               else "tests/python/fastdds_profile.xml: 4 MB socket buffers, 100 ms heartbeat")
    head = [] if out.exists() else ["# RViz markers received with rclpy", ""]
    lines = head + [
        f"## {profile}",
        "",
        f"Run {time.strftime('%Y-%m-%d %H:%M')}; `bash launch_scripts/netns_run.sh .venv/bin/python "
        f"tests/python/bench_markers.py{flag}`.",
        f"Machine: {platform.node()}, load average {open('/proc/loadavg').read().split()[:3]}; node and "
        "rclpy on the same 2 cores.",
        f"{PICTURES} consecutive pictures after the fleet was known; a picture is the messages with one "
        f"header.stamp; limit {MAX_MESSAGE_BYTES} bytes a message (serialized size in rclpy).",
        "",
        "| robots | markers_rate_hz | pictures | whole (every robot) | messages / picture | largest message (bytes) "
        "| median stamp gap (s) |",
        "|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['robots']:,} | {r['rate']} | {r['pictures']} | {r['whole']} | {r['messages']} "
                     f"| {r['max_bytes']:,} | {r['median_gap']:.3f} |")
    with open(out, "a") as f:
        f.write(("\n" if head == [] else "") + "\n".join(lines) + "\n")
    print(f"written {out}")


if __name__ == "__main__":
    main()
