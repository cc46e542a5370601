"""The node is an ordinary ROS 2 node in the graph: its name, every topic of
the spec with its coalition_msgs type and QoS, and remapping of its namespace
and name (spec: the node's ROS interface)."""

from coalition_msgs.msg import CoalitionAssignment

from harness import ParamClient, generate_robots, make_request, names
from harness.checks import assert_covers, assert_status
from harness.graph import graph_problems

GRAPH_TIMEOUT_S = 20.0


def wait_graph(session, namespace="/", node_name=names.NODE_NAME):
    problems = []

    def complete():
        problems[:] = graph_problems(session.node, namespace, node_name)
        return not problems

    try:
        session.wait_until(complete, GRAPH_TIMEOUT_S, "the node's graph entries")
    except AssertionError as e:
        raise AssertionError(f"{e}:\n  " + "\n  ".join(problems)) from None


def test_graph_shows_node_topics_types_and_qos(rig, session):
    rig.start_node()
    wait_graph(session)


def test_namespace_remap_moves_every_topic(make_rig, session):
    rig = make_rig("/team1")
    rig.start_node(["-r", "__ns:=/team1"])
    wait_graph(session, "/team1")
    # Nothing of the node stayed in the root namespace.
    topics = dict(session.node.get_topic_names_and_types())
    at_root = [names.topic("/", rel) for rel in names.EXPECTED_ENDPOINTS if names.topic("/", rel) in topics]
    assert not at_root, f"topics left in the root namespace: {at_root}"
    assert (names.NODE_NAME, "/") not in session.node.get_node_names_and_namespaces()
    # And it works there: fleet and request under /team1, answer on
    # /team1/coalition/assignments.
    rig.start_fleet(generate_robots(10, seed=81))
    rig.wait_ready()
    req = make_request("t-ns", [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.0)
    a = rig.solve(req)
    assert rig.outputs.assignments.topic == "/team1/coalition/assignments"
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert_covers(a, req, rig.robots)
    # Its parameter services moved along.
    client = ParamClient(session, "/team1/coalition_node")
    client.wait_ready()
    assert "algorithm" in client.list()


def test_node_name_remap(rig, session):
    rig.start_node(["-r", "__node:=bar"])
    wait_graph(session, "/", "bar")
    assert (names.NODE_NAME, "/") not in session.node.get_node_names_and_namespaces()
    client = ParamClient(session, "/bar")
    client.wait_ready()
    assert "algorithm" in client.list()
