"""Checks of the ROS graph through rclpy's graph API (what `ros2 node list`,
`ros2 topic list -t` and `ros2 topic info -v` show)."""

from __future__ import annotations

from typing import List

from rclpy.node import Node

from . import names


def graph_problems(node: Node, namespace: str = "/", node_name: str = names.NODE_NAME) -> List[str]:
    """What the graph lacks for the node `namespace/node_name` to be seen as
    the spec's table says: the node itself, and on every topic an endpoint of
    that node with the `coalition_msgs/msg/...` type and the expected
    reliability and durability. Empty when all is there."""
    ns = names.normalize_namespace(namespace)
    problems = []
    nodes = node.get_node_names_and_namespaces()
    if (node_name, ns) not in nodes:
        problems.append(f"node {node_name!r} in namespace {ns!r} not in the graph {sorted(nodes)}")
    types = dict(node.get_topic_names_and_types())
    for rel, (direction, type_name, reliability, durability) in names.EXPECTED_ENDPOINTS.items():
        full = names.topic(ns, rel)
        want_type = f"coalition_msgs/msg/{type_name}"
        if want_type not in types.get(full, []):
            problems.append(f"{full}: type {want_type} not listed (types {types.get(full)})")
        infos = (node.get_subscriptions_info_by_topic(full) if direction == "in"
                 else node.get_publishers_info_by_topic(full))
        mine = [i for i in infos if i.node_name == node_name and i.node_namespace == ns]
        kind = "subscription" if direction == "in" else "publisher"
        if not mine:
            seen = [(i.node_name, i.node_namespace) for i in infos]
            problems.append(f"{full}: no {kind} of {ns}/{node_name} (endpoints of {seen})")
            continue
        for info in mine:
            if info.topic_type != want_type:
                problems.append(f"{full}: {kind} type {info.topic_type}, expected {want_type}")
            q = info.qos_profile
            if q.reliability != reliability:
                problems.append(f"{full}: {kind} reliability {q.reliability.name}, expected {reliability.name}")
            if q.durability != durability:
                problems.append(f"{full}: {kind} durability {q.durability.name}, expected {durability.name}")
    return problems
