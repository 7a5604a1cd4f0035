"""Wire encoders without ROS: CDR bytes of the node's messages, built with numpy on the host or
with Warp kernels on the simulation's device (a GPU, or the CPU)."""
