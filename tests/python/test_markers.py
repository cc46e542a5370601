"""RViz markers on coalition/markers (visualization_msgs/MarkerArray) received
with rclpy: every robot in every picture, never above the configured rate,
coloured by state, the tasks' targets, teams and labels, no message over the
size limit, and at 10,000 robots not one message lost.

A picture is the set of MarkerArray messages with one header.stamp (the node
cuts a picture into messages of at most 64 KiB); the rate is counted on the
node's stamps, so it does not depend on how fast this machine delivers."""

from __future__ import annotations

import threading
from collections import defaultdict

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from coalition_msgs.msg import CoalitionAssignment

from harness import generate_robots, make_request

MAX_MESSAGE_BYTES = 64 * 1024
# RViz's MarkerArray display subscribes reliable, volatile; the depth holds
# several pictures' chunks.
MARKER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
BUSY_RGB = (0.2, 0.45, 1.0)


class Pictures:
    """MarkerArray messages grouped by stamp, with their serialized sizes."""

    def __init__(self, session, topic="/coalition/markers"):
        self.session = session
        self.lock = threading.Lock()
        self.by_stamp = defaultdict(list)
        self.sizes = []
        session.node.create_subscription(MarkerArray, topic, self._on, MARKER_QOS)

    def _on(self, msg: MarkerArray):
        size = len(serialize_message(msg))
        with self.lock:
            self.sizes.append(size)
            if msg.markers:
                h = msg.markers[0].header.stamp
                self.by_stamp[(h.sec, h.nanosec)].append(msg)
        self.session.notify()

    def stamps(self):
        with self.lock:
            return sorted(self.by_stamp)

    def markers(self, stamp):
        with self.lock:
            return [m for msg in self.by_stamp[stamp] for m in msg.markers]

    def robot_points(self, stamp):
        pts = []
        for m in self.markers(stamp):
            if m.ns == "robots" and m.action == Marker.ADD:
                assert m.type == Marker.SPHERE_LIST and len(m.points) == len(m.colors)
                pts += [((p.x, p.y, p.z), (round(c.r, 2), round(c.g, 2), round(c.b, 2)))
                        for p, c in zip(m.points, m.colors)]
        return pts

    def complete(self, n_robots):
        """Stamps whose pictures hold every robot (the first picture seen may
        have started before the subscription matched)."""
        return [s for s in self.stamps() if len(self.robot_points(s)) == n_robots]


def positions(robots):
    return sorted(tuple(float(v) for v in r.position) for r in robots)


def start(rig, robots, rate_hz, period_s):
    rig.start_node(["-p", f"markers_rate_hz:={rate_hz}"])
    pictures = Pictures(rig.session)
    rig.start_fleet(robots, period_s=period_s)
    rig.wait_ready(timeout=120.0)
    return pictures


def test_markers_1000_robots_at_the_configured_rate_with_every_robot(rig):
    robots = generate_robots(1000, seed=11)
    pictures = start(rig, robots, rate_hz=4.0, period_s=0.5)
    rig.session.wait_until(lambda: len(pictures.complete(1000)) >= 12, 60.0, "12 complete pictures")
    complete = pictures.complete(1000)
    want = positions(robots)
    for s in complete:
        got = sorted(p for p, _ in pictures.robot_points(s))
        assert got == want, f"picture {s}: robots differ from the fleet"
        frames = {m.header.frame_id for m in pictures.markers(s)}
        assert frames == {"map"}, frames
    # Never above the configured rate: 4 Hz, so the pictures whose node stamps
    # lie between the first and the last are at most one per 0.25 s (and one
    # of slack for a late first tick); a count, no wall time.
    seconds = [sec + ns * 1e-9 for sec, ns in pictures.stamps()]
    assert all(a < b for a, b in zip(seconds, seconds[1:]))
    window = seconds[-1] - seconds[0]
    assert len(seconds) - 1 <= window * 4.0 + 2, f"{len(seconds)} pictures in {window:.2f} s of node time"
    # Once the fleet is known, every picture arrived whole. One writer sends
    # the pictures in order, reliably: every picture older than the newest
    # complete one must be whole (newer ones may still be arriving on a loaded
    # machine).
    complete = pictures.complete(1000)
    partial = [s for s in pictures.stamps() if complete[0] < s < complete[-1] and s not in complete]
    assert not partial, f"{len(partial)} partial picture(s)"
    assert max(pictures.sizes) <= MAX_MESSAGE_BYTES, max(pictures.sizes)


def test_markers_show_the_task_target_team_and_label(rig):
    robots = generate_robots(200, seed=12)
    pictures = start(rig, robots, rate_hz=5.0, period_s=0.25)
    request = make_request("mk-1", [("s1", [2, 1, 0], [1, 0, 0])], target=(321.0, 123.0, 0.0), max_robots=20)
    answer = rig.solve_settled(request)
    assert answer.status == CoalitionAssignment.ASSIGNED, answer.reason
    mark = len(pictures.stamps())

    def labelled():
        for s in pictures.stamps()[mark:]:
            ms = pictures.markers(s)
            if any(m.ns == "labels" and m.text.startswith("mk-1 ASSIGNED") for m in ms):
                return s
        return None

    rig.session.wait_until(lambda: labelled() is not None, 10.0, "a picture with the task's label")
    ms = pictures.markers(labelled())
    target = [m for m in ms if m.ns == "targets"]
    assert len(target) == 1 and (target[0].pose.position.x, target[0].pose.position.y) == (321.0, 123.0)
    team = [m for m in ms if m.ns == "teams"]
    assert len(team) == 1 and team[0].type == Marker.LINE_LIST
    assert len(team[0].points) == 2 * len(answer.robot_ids)
    busy = [c for _, c in pictures.robot_points(labelled()) if c == BUSY_RGB]
    assert len(busy) == len(answer.robot_ids)
    label = [m for m in ms if m.ns == "labels"][0]
    assert label.text == f"mk-1 ASSIGNED ({len(answer.robot_ids)} robots)"


@pytest.mark.slow
@pytest.mark.timeout(420)
def test_markers_10000_robots_without_a_lost_message(rig):
    robots = generate_robots(10_000, seed=13)
    pictures = start(rig, robots, rate_hz=1.0, period_s=2.0)
    rig.session.wait_until(lambda: len(pictures.complete(10_000)) >= 6, 120.0, "6 complete pictures")
    stamps = pictures.stamps()
    whole = pictures.complete(10_000)
    first_complete = whole[0]
    # Every picture between the first and the newest whole one is whole: every
    # message of it arrived (one writer, in order, reliable; newer pictures may
    # still be arriving).
    lost = [s for s in stamps if first_complete < s < whole[-1]
            and len(pictures.robot_points(s)) != 10_000]
    assert not lost, f"{len(lost)} picture(s) missing robots: a message was lost"
    want = positions(robots)
    for s in pictures.complete(10_000)[:3]:
        assert sorted(p for p, _ in pictures.robot_points(s)) == want
    assert max(pictures.sizes) <= MAX_MESSAGE_BYTES, max(pictures.sizes)
    per_picture = len(pictures.by_stamp[first_complete])
    assert per_picture >= 6, f"10,000 robots in {per_picture} message(s): not chunked"
