"""impetus_ros: a GPU particle world (NVIDIA Warp) on a ROS 2 graph."""
