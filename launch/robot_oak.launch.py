"""ROS 2 launch of a real rig: the OAK cameras with their trigger board, and the perception node.

    ros2 launch slotlifter_node robot_oak.launch.py [rig_launch:=my_rig.yaml] [params_file:=...]

The cameras and the trigger are described once, in the ROS-free launch file (`rig_launch`,
default the package's launch/robot_oak.yaml, `oak:` section); this file starts its `oak_rig`
role as a process that publishes `{camera}/image_raw` over ROS 2, and includes
slotlifter.launch.py for the node with the rig file that launch file names.
"""

from __future__ import annotations

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.substitutions import FindPackageShare

PACKAGE = "slotlifter_node"


def generate_launch_description() -> LaunchDescription:
    share = FindPackageShare(PACKAGE)
    rig_launch = LaunchConfiguration("rig_launch")
    return LaunchDescription([
        DeclareLaunchArgument("rig_launch", default_value=PathJoinSubstitution([share, "launch", "robot_oak.yaml"]),
                              description="ROS-free launch file whose `oak:` section lists cameras and trigger"),
        DeclareLaunchArgument("params_file", default_value=PathJoinSubstitution([share, "launch", "params", "slotlifter.yaml"]),
                              description="ROS 2 params file for the node (set its rig_file to the calibrated rig)"),
        ExecuteProcess(cmd=["slotlifter", "launch", rig_launch, "--role", "oak_rig", "--transport", "ros2"], output="screen"),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(PathJoinSubstitution([share, "launch", "slotlifter.launch.py"])),
                                 launch_arguments={"params_file": LaunchConfiguration("params_file")}.items()),
    ])
