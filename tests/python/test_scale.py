"""A fleet of 10,000 robots at 1 Hz: the node takes every robot in and still
forms a coalition (the spec's capabilities depth default is 10,000)."""

import pytest

from coalition_msgs.msg import CoalitionAssignment

from harness import f32, generate_robots, make_request
from harness.checks import assert_covers, assert_status

N = 10_000


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_ten_thousand_robots(rig):
    rig.start_node()
    rig.start_fleet(generate_robots(N, seed=91), period_s=1.0, batch_size=500)
    rig.outputs.wait_matched()
    rig.tasks.wait_matched()
    rig.fleet.wait_matched()
    rig.outputs.wait_status_counts(timeout=90.0, robots_known=N, idle=N, offline=0)
    # Battery and pose of every robot went out twice since (1 s a round).
    rig.fleet.wait_rounds(2, timeout=30.0)
    req = make_request("t-large", [("a", [5, 5, 5], [0, 0, 0]), ("b", [0, 0, 0], [5, 5, 5])],
                       max_robots=50, min_battery=0.4)
    a = rig.solve(req, timeout=120.0)
    expected = sum(1 for r in rig.robots.values() if f32(r.battery) >= f32(0.4))
    assert a.candidates == expected, f"{a.candidates} candidates, {expected} robots have battery >= 0.4"
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert_covers(a, req, rig.robots)
    k = len(a.robot_ids)
    rig.outputs.wait_status_counts(timeout=30.0, busy=k, idle=N - k, offline=0)
