"""A fleet publisher process for bench_node.py (not a test).

Publishes the capabilities of robots [start, end) of generate_robots(N, seed)
once, then battery and pose on command (pre-serialized CDR bytes, which
rclpy publishes about 35% faster than message objects; header stamps are
zero, the node does not read them). Several of these processes together
play one large fleet, so that rclpy's publish loop (one Python thread each)
is not the only limit. Commands come one a line on stdin, each answered by
one JSON line on stdout:
  matched                      wait until the node's three readers are matched
  periodic PERIOD              battery + pose of every robot every PERIOD s
                               (in batches spread over the period), in the
                               background, until the next command
  flood RATE SECONDS LOW HIGH  RATE messages/s (battery and pose count one
                               each) for SECONDS with battery LOW, then one
                               last round of every robot at the same rate
                               with battery HIGH; then silence
  quit
With --sink it subscribes to coalition/robot_states instead and counts the
transitions (commands `matched`, `count`, `quit`): a monitoring client that
makes the node really send its transitions.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coalition_msgs.msg import RobotBattery, RobotCapabilities, RobotPose  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from harness import RosSession, generate_robots, names  # noqa: E402
from harness.session import wait_subscribers  # noqa: E402


def cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system


class FleetWorker:
    def __init__(self, a: argparse.Namespace):
        self.robots = generate_robots(a.robots, a.seed)[a.start:a.end]
        self.session = RosSession(f"bench_fleet_{a.start}", domain_id=a.domain)
        node = self.session.node
        self.caps_pub = node.create_publisher(RobotCapabilities, names.topic("/", names.CAPABILITIES),
                                              names.qos_capabilities(len(self.robots)))
        periodic_qos = names.qos(1000, reliable=False)
        self.battery_pub = node.create_publisher(RobotBattery, names.topic("/", names.BATTERY), periodic_qos)
        self.pose_pub = node.create_publisher(RobotPose, names.topic("/", names.POSE), periodic_qos)
        self.poses = []
        for r in self.robots:
            p = RobotPose()
            p.robot_id = r.id
            p.position.x, p.position.y, p.position.z = (float(v) for v in r.position)
            self.poses.append(serialize_message(p))
        self.own_battery = [self._battery(r.id, r.battery) for r in self.robots]
        self._batteries: dict = {}
        self._stop = threading.Event()
        self._thread = None
        self.periodic_sent = 0
        for r in self.robots:
            m = RobotCapabilities()
            m.robot_id = r.id
            m.sensing = [float(v) for v in r.sensing]
            m.actuating = [float(v) for v in r.actuating]
            m.speed = float(r.speed)
            m.deployment_cost = float(r.cost)
            self.caps_pub.publish(m)

    @staticmethod
    def _battery(rid: str, value: float) -> bytes:
        b = RobotBattery()
        b.robot_id = rid
        b.percentage = float(value)
        return serialize_message(b)

    def batteries(self, value: float) -> list:
        if value not in self._batteries:
            self._batteries[value] = [self._battery(r.id, value) for r in self.robots]
        return self._batteries[value]

    def matched(self) -> dict:
        for pub in (self.caps_pub, self.battery_pub, self.pose_pub):
            wait_subscribers(self.session, pub, 1, 60.0)
        return {"ok": True}

    def stop_background(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None
        self._stop = threading.Event()

    def periodic(self, period: float) -> dict:
        self.stop_background()
        stop = self._stop

        def run():
            n = len(self.robots)
            batch = 250
            starts = list(range(0, n, batch))
            slot = period / max(1, len(starts))
            next_time = time.monotonic()
            bpub, ppub = self.battery_pub.publish, self.pose_pub.publish
            while not stop.is_set():
                for s in starts:
                    for i in range(s, min(n, s + batch)):
                        bpub(self.own_battery[i])
                        ppub(self.poses[i])
                    self.periodic_sent += 2 * (min(n, s + batch) - s)
                    next_time += slot
                    delay = next_time - time.monotonic()
                    if delay < 0:
                        next_time = time.monotonic()
                    elif stop.wait(delay):
                        return

        self._thread = threading.Thread(target=run, name="periodic", daemon=True)
        self._thread.start()
        return {"ok": True}

    def _paced(self, pairs, rate: float, until: float = None) -> tuple:
        """Publish (battery, pose) pairs from the iterator at `rate` msg/s;
        stop when it ends or at `until`. (sent messages, seconds)."""
        bpub, ppub = self.battery_pub.publish, self.pose_pub.publish
        pairs_per_s = rate / 2.0
        t0 = time.monotonic()
        sent = 0
        it = iter(pairs)
        done = False
        while not done:
            now = time.monotonic()
            if until is not None and now >= until:
                break
            due = int((now - t0) * pairs_per_s) + 1 - sent
            if due <= 0:
                time.sleep(min(0.001, (sent - (now - t0) * pairs_per_s) / pairs_per_s))
                continue
            for _ in range(min(due, 100)):
                pair = next(it, None)
                if pair is None:
                    done = True
                    break
                bpub(pair[0])
                ppub(pair[1])
                sent += 1
        return 2 * sent, time.monotonic() - t0

    def flood(self, rate: float, seconds: float, low: float, high: float) -> dict:
        self.stop_background()
        n = len(self.robots)
        lows, highs = self.batteries(low), self.batteries(high)

        def cycle():
            while True:
                for i in range(n):
                    yield lows[i], self.poses[i]

        c0 = cpu_seconds()
        t0 = time.monotonic()
        sent, elapsed = self._paced(cycle(), rate, until=t0 + seconds)
        f0 = time.monotonic()
        fsent, felapsed = self._paced(zip(highs, self.poses), rate)
        f1 = time.monotonic()
        return {"sent": sent, "seconds": elapsed, "rate": sent / elapsed if elapsed > 0 else 0.0,
                "final_sent": fsent, "final_start": f0, "final_end": f1,
                "final_rate": fsent / felapsed if felapsed > 0 else 0.0,
                "cpu": cpu_seconds() - c0, "wall": f1 - t0, "start": t0}


def sink(domain: int) -> int:
    """--sink: subscribe to coalition/robot_states and count; commands
    `count` (answered with the count so far) and `quit`."""
    from coalition_msgs.msg import RobotStateTransition

    session = RosSession("bench_states_sink", domain_id=domain)
    count = [0]

    def on_transition(_msg) -> None:
        count[0] += 1

    sub = session.node.create_subscription(RobotStateTransition, names.topic("/", names.ROBOT_STATES),
                                           on_transition, names.QOS_ROBOT_STATES)
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        if words[0] == "quit":
            break
        if words[0] == "matched":
            session.wait_until(lambda: sub.get_publisher_count() >= 1, 60.0, "the robot_states publisher")
            out = {"ok": True}
        elif words[0] == "count":
            out = {"count": count[0], "cpu": cpu_seconds()}
        else:
            out = {"error": f"unknown command {words[0]!r}"}
        print(json.dumps(out), flush=True)
    session.close()
    return 0


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--sink", action="store_true", help="count coalition/robot_states instead")
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--robots", type=int, default=0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--start", type=int, default=0)
    p.add_argument("--end", type=int, default=None)
    a = p.parse_args()
    if a.sink:
        return sink(a.domain)
    if a.end is None:
        a.end = a.robots
    w = FleetWorker(a)
    print(json.dumps({"ready": True, "robots": len(w.robots)}), flush=True)
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        cmd = words[0]
        try:
            if cmd == "matched":
                out = w.matched()
            elif cmd == "periodic":
                out = w.periodic(float(words[1]))
            elif cmd == "flood":
                out = w.flood(float(words[1]), float(words[2]), float(words[3]), float(words[4]))
            elif cmd == "stop":
                w.stop_background()
                out = {"ok": True, "periodic_sent": w.periodic_sent}
            elif cmd == "quit":
                break
            else:
                out = {"error": f"unknown command {cmd!r}"}
        except Exception as e:  # reported to the parent, which fails the run
            out = {"error": f"{type(e).__name__}: {e}"}
        print(json.dumps(out), flush=True)
    w.stop_background()
    w.session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
