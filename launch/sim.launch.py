"""Launch sim_node with its scene and parameters as launch arguments.

    ros2 launch impetus_ros sim.launch.py scene:=/path/scene.yaml rate_hz:=100 rviz:=true
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGS = {  # name: (default, description)
    "scene": (os.path.join(get_package_share_directory("impetus_ros"), "config", "default.yaml"),
              "scene YAML file"),
    "device": ("auto", "auto | cpu | cuda | cuda:N"),
    "rate_hz": ("50.0", "physics timer rate"),
    "steps_per_tick": ("0", "physics steps per tick; 0 = real time"),
    "publish_rate_hz": ("30.0", "poses/markers publish rate"),
    "frame_id": ("world", "frame of the published messages"),
    "publish_clock": ("true", "publish /clock"),
    "use_sim_time": ("false", "use /clock for this node's own time"),
    "rviz": ("false", "also start RViz with config/impetus.rviz"),
}


def generate_launch_description():
    args = [DeclareLaunchArgument(k, default_value=v, description=d) for k, (v, d) in ARGS.items()]
    params = {k: LaunchConfiguration(k) for k in ARGS if k != "rviz"}
    rviz_config = os.path.join(get_package_share_directory("impetus_ros"), "config", "impetus.rviz")
    return LaunchDescription(args + [
        Node(package="impetus_ros", executable="sim_node", name="sim_node", output="screen",
             parameters=[params]),
        Node(package="rviz2", executable="rviz2", arguments=["-d", rviz_config],
             condition=IfCondition(LaunchConfiguration("rviz"))),
    ])
