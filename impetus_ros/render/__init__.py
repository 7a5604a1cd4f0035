"""Render particles without OpenGL or a display: Warp ray casting (CPU or CUDA), camera framing,
shading, movie files. No ROS imports."""
