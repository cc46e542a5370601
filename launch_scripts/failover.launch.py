"""Starts a pair of coalition_node instances under one namespace: the hot
standby pair of docs/failover.md.

    ros2 launch coalition failover.launch.py [namespace:=NS] [state_root:=DIR]
        [failover_lease_s:=S] [standby_delay_s:=S] [params_file:=FILE] [log_level:=LEVEL]

`coalition_node_a` (instance_rank 0, state_dir DIR/a) starts first and
`coalition_node_b` (instance_rank 1, state_dir DIR/b) `standby_delay_s` later
(default 2 s): a becomes active, b finds it, follows its journal and takes
over when it falls silent for a lease. The delay keeps the two from starting
within one DDS discovery of each other (both would then be active until they
hear each other, docs/failover.md), and Fast DDS peers started beside them
were seen to miss endpoints of two RustDDS participants that start in the
same instant, never of staggered ones. On
two machines, start one instance on each with the node launch file
(`coalition.launch.py node_name:=coalition_node_b instance_rank:=1 ...`).
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, TimerAction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SHARE = Path(get_package_share_directory("coalition"))
DEFAULT_PARAMS = SHARE / "params" / "coalition_node.yaml"
INSTANCES = (("coalition_node_a", 0, "a"), ("coalition_node_b", 1, "b"))


def start_pair(context, *args, **kwargs):
    root = Path(LaunchConfiguration("state_root").perform(context)).expanduser()
    lease = float(LaunchConfiguration("failover_lease_s").perform(context))
    delay = float(LaunchConfiguration("standby_delay_s").perform(context))
    nodes = []
    for name, rank, sub in INSTANCES:
        node = Node(
            package="coalition",
            executable="coalition_node",
            name=name,
            namespace=LaunchConfiguration("namespace"),
            parameters=[LaunchConfiguration("params_file"),
                        {"instance_rank": rank, "failover_lease_s": lease, "state_dir": str(root / sub)}],
            arguments=["--ros-args", "--log-level", LaunchConfiguration("log_level")],
            output="screen",
            emulate_tty=True,
        )
        nodes.append(TimerAction(period=delay, actions=[node]) if rank > 0 and delay > 0 else node)
    return nodes


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="", description="namespace of both instances"),
        DeclareLaunchArgument("state_root", default_value="~/.coalition",
                              description="each instance's state_dir is STATE_ROOT/a or STATE_ROOT/b"),
        DeclareLaunchArgument("failover_lease_s", default_value="0.5",
                              description="silence of the active before the standby takes over (s)"),
        DeclareLaunchArgument("standby_delay_s", default_value="2.0",
                              description="seconds between the start of a and the start of b"),
        DeclareLaunchArgument("params_file", default_value=str(DEFAULT_PARAMS),
                              description="ROS 2 parameter file of both instances"),
        DeclareLaunchArgument("log_level", default_value="info", description="debug, info, warn or error"),
        OpaqueFunction(function=start_pair),
    ])
