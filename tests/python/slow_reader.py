"""A slow coalition/robot_states reader (a benchmark helper, not a test).

    slow_reader.py OUT.json [--delay-ms 2] [--idle-s 8] [--max-s 600]

Subscribes with the spec's QoS (reliable, volatile, keep last 1000), sleeps
`delay_ms` in every callback, and once no message came for `idle_s` (after
the first) writes what it learnt to OUT.json: messages received, the last
(state, task id) of every robot, and every robot's BUSY arrivals (task ids).
Run it in the node's DDS domain (ROS_DOMAIN_ID) inside the loopback netns.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import rclpy  # noqa: E402
from coalition_msgs.msg import RobotStateTransition  # noqa: E402

from harness import names  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--delay-ms", type=float, default=2.0)
    ap.add_argument("--idle-s", type=float, default=8.0)
    ap.add_argument("--max-s", type=float, default=600.0)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("slow_states_reader")
    last = {}
    busy = {}
    count = [0]
    seen = [None]

    def on_msg(m: RobotStateTransition) -> None:
        count[0] += 1
        seen[0] = time.monotonic()
        last[m.robot_id] = (m.to_state, m.task_id)
        if m.to_state == RobotStateTransition.BUSY:
            busy.setdefault(m.robot_id, []).append(m.task_id)
        time.sleep(args.delay_ms / 1000.0)

    node.create_subscription(RobotStateTransition, names.topic("/", names.ROBOT_STATES), on_msg, names.qos(1000))
    Path(args.out + ".ready").write_text("ready")
    start = time.monotonic()
    while rclpy.ok() and time.monotonic() - start < args.max_s:
        rclpy.spin_once(node, timeout_sec=0.2)
        if seen[0] is not None and time.monotonic() - seen[0] > args.idle_s:
            break
    Path(args.out).write_text(json.dumps({"messages": count[0], "last": last, "busy": busy}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
