"""ros2msg schemas (a message definition followed by its dependencies', as rosbag2 writes them
into MCAP) for the channels the live view serves, from rosbags' Jazzy type store."""
from __future__ import annotations

from functools import lru_cache

from rosbags.typesys import Stores, get_typestore

POSE_ARRAY = "geometry_msgs/msg/PoseArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"


@lru_cache(maxsize=None)
def ros2msg(msgtype: str) -> bytes:
    text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(msgtype, ros_version=2)
    return text.encode("utf-8")
