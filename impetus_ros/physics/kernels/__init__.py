"""Warp kernels and functions of the step, grouped by what they compute."""
