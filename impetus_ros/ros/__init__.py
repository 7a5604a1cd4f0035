"""ROS 2 adapters: the sim node, the wire encoders and the ball driver."""
