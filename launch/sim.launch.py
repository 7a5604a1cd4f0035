"""Launch sim_node with its scene and parameters as launch arguments.

    ros2 launch impetus_ros sim.launch.py scene:=/path/scene.yaml rate_hz:=100 rviz:=true

sim_node publishes /clock, so it runs on wall time and is never given use_sim_time (it would wait
for its own clock); RViz may follow that clock (rviz_use_sim_time:=true). Both run with the
package's Fast DDS profile for big messages (fastdds_profile:='' leaves Fast DDS's defaults).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODE_ARGS = {  # sim_node parameters offered as launch arguments: name: (default, description)
    "scene": (os.path.join(get_package_share_directory("impetus_ros"), "config", "default.yaml"),
              "scene YAML file"),
    "device": ("auto", "auto | cpu | cuda | cuda:N"),
    "rate_hz": ("50.0", "physics timer rate"),
    "steps_per_tick": ("0", "physics steps per tick; 0 = real time"),
    "publish_rate_hz": ("30.0", "poses/markers publish rate"),
    "frame_id": ("world", "frame of the published messages"),
    "publish_clock": ("true", "publish /clock"),
    "qos_reliability": ("reliable", "reliable | best_effort for poses, cloud, markers"),
}
TRANSPORT_ARGS = {
    "fastdds_profile": (os.path.join(get_package_share_directory("impetus_ros"), "config",
                                     "fastdds_large_data.xml"),
                        "Fast DDS XML profile (FASTRTPS_DEFAULT_PROFILES_FILE) for sim_node and RViz"),
}
VIEWER_ARGS = {
    "rviz": ("false", "also start RViz with config/impetus.rviz"),
    "rviz_use_sim_time": ("false", "RViz on sim_node's /clock (needs publish_clock:=true)"),
}


def generate_launch_description():
    args = [DeclareLaunchArgument(k, default_value=v, description=d)
            for k, (v, d) in {**NODE_ARGS, **TRANSPORT_ARGS, **VIEWER_ARGS}.items()]
    transport = {"FASTRTPS_DEFAULT_PROFILES_FILE": LaunchConfiguration("fastdds_profile")}
    rviz_config = os.path.join(get_package_share_directory("impetus_ros"), "config", "impetus.rviz")
    return LaunchDescription(args + [
        Node(package="impetus_ros", executable="sim_node", name="sim_node", output="screen",
             parameters=[{k: LaunchConfiguration(k) for k in NODE_ARGS}], additional_env=transport),
        Node(package="rviz2", executable="rviz2", arguments=["-d", rviz_config],
             parameters=[{"use_sim_time": LaunchConfiguration("rviz_use_sim_time")}],
             additional_env=transport,
             condition=IfCondition(LaunchConfiguration("rviz"))),
    ])
