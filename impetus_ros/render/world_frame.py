"""A SceneFrame of a live World: its grains coloured by speed, its bodies' spheres in their body
colours, the control ball and the planes. What a test or a script renders without a bag."""
from __future__ import annotations

import numpy as np

from . import colors
from .scene import Ball, Plane, SceneFrame

BALL_COLOR = (0.86, 0.86, 0.88)  # as impetus-bag render draws the control ball
PLANE_HALF_SIZE = (1.0, 1.0)     # walls are clipped by the other planes: the size only bounds them


def frame_of_world(world, vmax: float = 1.0) -> SceneFrame:
    state = world.state()
    speed = np.linalg.norm(state["velocity"], axis=1)
    positions, radii = state["position"], state["radius"]
    rgb = colors.by_speed(speed, vmax)
    spheres = world.body_spheres()
    if len(spheres["position"]):
        positions = np.concatenate([positions, spheres["position"]])
        radii = np.concatenate([radii, spheres["radius"]])
        rgb = np.concatenate([rgb, colors.by_body(spheres["body"])])
    ball = None
    if world.has_control_sphere:
        ball = Ball(world.ball_position, world.control_sphere_radius, BALL_COLOR)
    planes = [Plane.from_normal(row[:3], row[3], PLANE_HALF_SIZE) for row in world.planes]
    return SceneFrame(world.time, positions, radii, rgb, ball, planes)
