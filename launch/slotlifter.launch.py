"""ROS 2 launch of the slotlifter perception node (a managed node, configured and activated at start).

    ros2 launch slotlifter_node slotlifter.launch.py [params_file:=my.yaml] [namespace:=robot1] \
        [objects_topic:=/perception/objects] [cloud_topic:=...] ...

Parameters come from `params_file` (default: the package's launch/params/slotlifter.yaml, the
rendering of NodeParams). No default is repeated here: every `<topic field>:=NAME` argument
remaps the node's topic of that NodeParams field to NAME, and an empty argument (the default)
leaves it alone.
"""

from __future__ import annotations

import dataclasses

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode
from launch_ros.substitutions import FindPackageShare

from slotlifter_node.node.params import NodeParams

PACKAGE = "slotlifter_node"
REMAPPABLE = tuple(spec.name for spec in dataclasses.fields(NodeParams)
                   if spec.name.endswith("_topic") and "{camera}" not in str(spec.default))


def _node(context):
    remappings = [(getattr(NodeParams(), name), LaunchConfiguration(name).perform(context))
                  for name in REMAPPABLE if LaunchConfiguration(name).perform(context)]
    return [LifecycleNode(
        package=PACKAGE, executable="slotlifter_ros2_node", name=PACKAGE, namespace=LaunchConfiguration("namespace"),
        parameters=[LaunchConfiguration("params_file")], remappings=remappings, arguments=["--autostart"], output="screen",
    )]


def generate_launch_description() -> LaunchDescription:
    arguments = [
        DeclareLaunchArgument("params_file", default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), "launch", "params", "slotlifter.yaml"]),
                              description="ROS 2 params file for the node"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the node and its relative topics"),
    ]
    arguments += [DeclareLaunchArgument(name, default_value="", description=f"remap the {name} (empty: keep it)") for name in REMAPPABLE]
    return LaunchDescription([*arguments, OpaqueFunction(function=_node)])
