"""Live view in Foxglove without ROS: the simulation served as ROS 2 CDR channels (ros2msg
schemas) on a local Foxglove WebSocket (foxglove-sdk, an optional dependency)."""
