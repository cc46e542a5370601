"""Test harness for the coalition node's ROS 2 interface (rclpy side).

- `session.RosSession`: an rclpy context in a DDS domain of its own, a node and
  a background executor; `wait_until` polls conditions (no fixed sleeps).
- `fleet`: robots, the problem.md generator, scenario files and the
  `FleetSimulator` that publishes capabilities, battery and pose.
- `tasks`: TaskRequest / TaskEvent builders and the `TaskClient` publisher.
- `outputs.NodeOutputs`: collectors of assignments, robot state transitions
  and fleet status, with waits.
- `node_proc.NodeProcess`: the real `coalition_node` binary as a subprocess.
- `params.ParamClient`: the node's parameter services.
- `rig.Rig`: all of the above in one namespace, for a scenario test.
Every helper takes a namespace (default the root) and builds absolute names.
"""

from . import names
from .fleet import FleetSimulator, Robot, coalition_supply, f32, generate_robots, load_scenario, write_scenario
from .node_proc import NodeProcess, node_binary
from .outputs import (ALLOCATED, BUSY, IDLE, OFFLINE, NodeOutputs, assignment_key, describe_assignment,
                      describe_transition)
from .params import ParamClient
from .rig import Rig
from .session import Collector, RosSession, WaitTimeout
from .tasks import DIFFERENT, SAME, TaskClient, make_event, make_request, request_from_scenario, requirement

__all__ = [
    "names", "FleetSimulator", "Robot", "coalition_supply", "f32", "generate_robots", "load_scenario",
    "write_scenario", "NodeProcess", "node_binary", "ALLOCATED", "BUSY", "IDLE", "OFFLINE", "NodeOutputs",
    "assignment_key", "describe_assignment", "describe_transition", "ParamClient", "Rig", "Collector", "RosSession",
    "WaitTimeout", "DIFFERENT", "SAME", "TaskClient", "make_event", "make_request",
    "request_from_scenario", "requirement",
]
