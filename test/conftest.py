import os

import pytest
import warp as wp

wp.config.quiet = True  # kernel-compile chatter is noise in test logs

# Every ROS test in this session talks over localhost only, on a domain of its own.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))


@pytest.fixture
def sphere_on_plane():
    """Scene dict factory: one sphere above the floor z = 0."""
    def make(position, velocity, *, radius=0.05, mass=0.1, restitution=0.5, friction=0.0,
             stiffness=1.0e5, dt=1.0e-4, solver="dem", gravity=(0.0, 0.0, 0.0),
             angular_velocity=(0.0, 0.0, 0.0), precision="float64"):
        return {
            "world": {"dt": dt, "solver": solver, "gravity": list(gravity), "device": "cpu",
                      "precision": precision},
            "material": {"restitution": restitution, "friction": friction, "stiffness": stiffness},
            "particles": [{"position": list(position), "velocity": list(velocity),
                           "angular_velocity": list(angular_velocity), "radius": radius,
                           "mass": mass}],
            "planes": [{"normal": [0, 0, 1], "offset": 0.0}],
            "collisions": {"particles": False},
        }
    return make
