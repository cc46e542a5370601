"""Topic names and QoS profiles of the node's ROS contract.

Every name here is relative (as in docs/interface.md); `topic()`
turns one into an absolute name under a namespace, so that every helper of
the harness can be pointed at a remapped node (`-r __ns:=/team1`).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Relative topic names of the contract.
CAPABILITIES = "fleet/capabilities"
BATTERY = "fleet/battery"
POSE = "fleet/pose"
TASK_REQUESTS = "coalition/task_requests"
TASK_EVENTS = "coalition/task_events"
ASSIGNMENTS = "coalition/assignments"
ROBOT_STATES = "coalition/robot_states"
FLEET_STATUS = "coalition/fleet_status"
ROBOT_STATES_SNAPSHOT = "coalition/robot_states_snapshot"
LEADER = "coalition/leader"
JOURNAL = "coalition/journal"

# The node's default name.
NODE_NAME = "coalition_node"


def normalize_namespace(namespace: str = "/") -> str:
    """Return `namespace` as an absolute namespace without a trailing slash
    ("/" for the root)."""
    ns = "/" + namespace.strip("/")
    return ns


def topic(namespace: str, relative: str) -> str:
    """Absolute topic name of `relative` under `namespace` ("/" = root)."""
    ns = normalize_namespace(namespace)
    rel = relative.strip("/")
    return f"/{rel}" if ns == "/" else f"{ns}/{rel}"


def fully_qualified_node_name(namespace: str = "/", name: str = NODE_NAME) -> str:
    """`/ns/name` of a node, as used for its parameter services."""
    return topic(namespace, name)


def qos(depth: int, reliable: bool = True, transient_local: bool = False) -> QoSProfile:
    """A keep-last QoS profile."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


# QoS of the harness's endpoints, matching the node's (see the spec's table).
QOS_TASK_REQUESTS = qos(100)
QOS_TASK_EVENTS = qos(100)
QOS_ASSIGNMENTS = qos(100, transient_local=True)
QOS_ROBOT_STATES = qos(10000)
QOS_FLEET_STATUS = qos(1, transient_local=True)


def qos_capabilities(robots: int) -> QoSProfile:
    """Capabilities are published once per robot and kept for late joiners."""
    return qos(max(1, robots), transient_local=True)


# Expected QoS of the node's own endpoints: topic -> (direction, reliability,
# durability). "in" topics are the node's subscriptions, "out" its publishers.
EXPECTED_ENDPOINTS = {
    CAPABILITIES: ("in", "RobotCapabilities", ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    BATTERY: ("in", "RobotBattery", ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
    POSE: ("in", "RobotPose", ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
    TASK_REQUESTS: ("in", "TaskRequest", ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    TASK_EVENTS: ("in", "TaskEvent", ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    ASSIGNMENTS: ("out", "CoalitionAssignment", ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    ROBOT_STATES: ("out", "RobotStateTransition", ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
    FLEET_STATUS: ("out", "FleetStatus", ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
    ROBOT_STATES_SNAPSHOT: ("out", "RobotStateSnapshot", ReliabilityPolicy.RELIABLE,
                            DurabilityPolicy.TRANSIENT_LOCAL),
}
