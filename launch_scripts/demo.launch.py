"""The demo: coalition_node (coalition.launch.py with its arguments) beside a
simulated fleet and a stream of task requests, the answers printed as they
arrive, the markers on coalition/markers for RViz, and a map of the fleet and
the teams written at the end.

    ros2 launch coalition demo.launch.py [robots:=1000] [requests:=12] [seed:=1]
        [interval:=1.5] [map:=coalition_map.svg] [rviz:=false] [namespace:=NS] ...

Keep DDS on this machine: run it inside launch_scripts/netns_run.sh (or with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). rviz:=true also starts rviz2 with
the package's RViz configuration (needs a ROS 2 installation with RViz).
"""

import sys
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, ExecuteProcess, IncludeLaunchDescription, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SHARE = Path(get_package_share_directory("coalition"))


def generate_launch_description():
    demo_args = [
        ("robots", "1000", "fleet size"),
        ("requests", "12", "task requests"),
        ("seed", "1", "fleet and task seed"),
        ("interval", "1.5", "seconds between requests"),
        ("map", "coalition_map.svg", "SVG map of the fleet, targets and teams written at the end ('' for none)"),
        ("rviz", "false", "also start rviz2 with the package's configuration"),
    ]
    declared = [DeclareLaunchArgument(n, default_value=d, description=t) for n, d, t in demo_args]
    node = IncludeLaunchDescription(PythonLaunchDescriptionSource(str(SHARE / "launch" / "coalition.launch.py")))
    demo = ExecuteProcess(
        cmd=[sys.executable, str(SHARE / "demo" / "demo.py"), "--external-node",
             "--namespace", LaunchConfiguration("namespace", default=""),
             "--robots", LaunchConfiguration("robots"), "--requests", LaunchConfiguration("requests"),
             "--seed", LaunchConfiguration("seed"), "--interval", LaunchConfiguration("interval"),
             "--map", LaunchConfiguration("map")],
        name="demo_fleet",
        output="screen",
    )
    rviz = Node(package="rviz2", executable="rviz2", arguments=["-d", str(SHARE / "rviz" / "coalition.rviz")],
                condition=IfCondition(LaunchConfiguration("rviz")))
    # The demo ends by itself; then the whole launch ends.
    stop = RegisterEventHandler(OnProcessExit(target_action=demo, on_exit=[EmitEvent(event=Shutdown())]))
    return LaunchDescription(declared + [node, demo, rviz, stop])
