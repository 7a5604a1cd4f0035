"""What both front ends (sim_node and the Foxglove live view) run, without ROS: pacing of the
steps against wall time, the pose gates and hold of the kinematic colliders, the scene's markers
from a World, and the health figures for /diagnostics."""
