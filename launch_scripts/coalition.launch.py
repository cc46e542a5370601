"""Starts coalition_node.

    ros2 launch coalition coalition.launch.py [params_file:=FILE] [namespace:=NS]
        [node_name:=NAME] [log_level:=LEVEL] [use_sim_time:=true|false] [PARAMETER:=VALUE ...]

Every node parameter is also a launch argument (default: empty, i.e. the value
of params_file); a value given here overrides the file. Values are read as
YAML, so `population:=50` is an integer and `algorithm:=nsga2` a string.
`ros2 launch coalition coalition.launch.py --show-args` lists them all.
"""

from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SHARE = Path(get_package_share_directory("coalition"))
DEFAULT_PARAMS = SHARE / "params" / "coalition_node.yaml"


def node_parameters():
    """Name and default of every parameter in the installed parameter file."""
    with open(DEFAULT_PARAMS) as f:
        doc = yaml.safe_load(f)
    return doc["coalition_node"]["ros__parameters"]


def start_node(context, *args, **kwargs):
    overrides = {}
    for name in node_parameters():
        text = LaunchConfiguration(name).perform(context)
        if text != "":
            overrides[name] = yaml.safe_load(text)
    use_sim_time = yaml.safe_load(LaunchConfiguration("use_sim_time").perform(context))
    if not isinstance(use_sim_time, bool):
        raise ValueError(f"use_sim_time must be true or false, got {use_sim_time!r}")
    overrides["use_sim_time"] = use_sim_time
    node = Node(
        package="coalition",
        executable="coalition_node",
        name=LaunchConfiguration("node_name"),
        namespace=LaunchConfiguration("namespace"),
        parameters=[LaunchConfiguration("params_file"), overrides],
        arguments=["--ros-args", "--log-level", LaunchConfiguration("log_level")],
        output="screen",
        emulate_tty=True,
    )
    return [node]


def generate_launch_description():
    args = [
        DeclareLaunchArgument("params_file", default_value=str(DEFAULT_PARAMS),
                              description="ROS 2 parameter file of the node"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the node and its (relative) topics"),
        DeclareLaunchArgument("node_name", default_value="coalition_node", description="node name"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="debug, info, warn or error (the node's own lines)"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="ROS parameter use_sim_time (accepted; the node times "
                                          "staleness and status on its steady clock)"),
    ]
    for name, default in node_parameters().items():
        args.append(DeclareLaunchArgument(
            name, default_value="",
            description=f"override of the node parameter {name} (file default: {default!r})"))
    return LaunchDescription(args + [OpaqueFunction(function=start_node)])
