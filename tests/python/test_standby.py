"""Two instances of the node in one namespace (one host, loopback): the
second follows the first's journal as a standby and publishes nothing but
its announcements; killed, the active is replaced within the lease by the
standby, which publishes the active assignments again at the next term and
answers what the old one had not; and when the standby is lost, the active
answers on alone. The multi-host checks (links cut, the
fleet on another host) are in test_failover.py."""

from __future__ import annotations

from coalition_msgs.msg import CoalitionAssignment, Leader
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy

from harness import Collector, generate_robots, make_request, names

LEASE = "failover_lease_s:=0.5"


def _leader_collector(session):
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=100)
    return Collector(session, Leader, names.topic("/", names.LEADER), qos)


def _request(i: int):
    return make_request(f"t{i}", [("s", [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])])


def _latest(leaders, name):
    got = [m for m in leaders.messages() if m.node_name == name]
    return got[-1] if got else None


def test_a_standby_follows_publishes_nothing_and_takes_over_after_a_kill(session, rig, tmp_path):
    leaders = _leader_collector(session)
    a = rig.start_node(["-r", "__node:=coalition_node_a", "-p", LEASE, "-p", "instance_rank:=0",
                        "-p", f"state_dir:={tmp_path / 'a'}"])
    rig.start_fleet(generate_robots(30, seed=4))
    rig.wait_ready()
    first = [rig.solve(_request(i)) for i in range(3)]
    assert all(x.status == CoalitionAssignment.ASSIGNED for x in first)
    assert {x.term for x in first} == {1}, [x.term for x in first]
    b = rig.start_node(["-r", "__node:=coalition_node_b", "-p", LEASE, "-p", "instance_rank:=1",
                        "-p", f"state_dir:={tmp_path / 'b'}"])
    session.wait_until(lambda: (m := _latest(leaders, "/coalition_node_b")) is not None
                       and m.role == Leader.ROLE_STANDBY and m.term == 1 and m.journal_seq > 0,
                       30, "coalition_node_b announcing STANDBY in term 1 with the journal")
    # While a standby is live, answers wait for it: the next answer still comes.
    mark = rig.outputs.assignments.mark()
    fourth = rig.solve(_request(3))
    assert fourth.status == CoalitionAssignment.ASSIGNED and fourth.term == 1
    seq_b = _latest(leaders, "/coalition_node_b").journal_seq
    assert seq_b >= _latest(leaders, "/coalition_node_a").journal_seq - 2
    # Only one instance answered each request.
    assert len([m for m in rig.outputs.assignments.messages()[mark:] if m.task_id == "t3"]) == 1
    a.crash()
    # The standby takes term 2 and publishes the active assignments again.
    again = rig.outputs.assignments.wait_for(lambda m: m.term == 2 and m.task_id == "t0", 10,
                                             "t0 published again at term 2")
    old = first[0]
    for f in ("task_id", "status", "reason", "robot_ids", "time", "cost", "revision", "algorithm"):
        assert getattr(again, f) == getattr(old, f), f
    # It answers new requests at term 2, without reusing busy members.
    fifth = rig.solve(_request(4))
    assert fifth.status == CoalitionAssignment.ASSIGNED and fifth.term == 2
    busy = {r for x in first + [fourth] for r in x.robot_ids}
    assert not busy & set(fifth.robot_ids)
    assert _latest(leaders, "/coalition_node_b").role == Leader.ROLE_ACTIVE
    rig.node = b


def test_the_active_answers_on_after_its_standby_is_lost(session, rig, tmp_path):
    """While a standby is live the active holds each output for its
    acknowledgement; once the standby is killed its announcements stop, and
    after a lease the active publishes on its own journal alone: the request
    sent right after the kill is answered, once, at term 1, and a later one too."""
    leaders = _leader_collector(session)
    a = rig.start_node(["-r", "__node:=coalition_node_a", "-p", LEASE, "-p", "instance_rank:=0",
                        "-p", f"state_dir:={tmp_path / 'a'}"])
    rig.start_fleet(generate_robots(30, seed=5))
    rig.wait_ready()
    assert rig.solve(_request(0)).term == 1
    b = rig.start_node(["-r", "__node:=coalition_node_b", "-p", LEASE, "-p", "instance_rank:=1",
                        "-p", f"state_dir:={tmp_path / 'b'}"])
    session.wait_until(lambda: (m := _latest(leaders, "/coalition_node_b")) is not None
                       and m.role == Leader.ROLE_STANDBY and m.journal_seq > 0,
                       30, "coalition_node_b announcing STANDBY with the journal")
    held = rig.solve(_request(1))
    assert held.status == CoalitionAssignment.ASSIGNED and held.term == 1
    b.crash()
    rig.node = a  # the rig stops its node at the end: a, still running
    mark = rig.outputs.assignments.mark()
    after = [rig.solve(_request(i)) for i in (2, 3)]
    assert [(x.status, x.term) for x in after] == [(CoalitionAssignment.ASSIGNED, 1)] * 2
    answers = [m.task_id for m in rig.outputs.assignments.messages()[mark:]]
    assert sorted(answers) == ["t2", "t3"], answers
    assert _latest(leaders, "/coalition_node_a").role == Leader.ROLE_ACTIVE
    assert a.running
