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


# IMPETUS_TEST_DEVICE=cuda:0 runs the physics tests on a GPU: every World whose caller does not
# name a device gets this one (the scenes' own "device: cpu" is overridden).
_test_device = os.environ.get("IMPETUS_TEST_DEVICE")
if _test_device:
    from impetus_ros.physics import World

    _init = World.__init__

    def _init_on_test_device(self, scene, device=None):
        _init(self, scene, device=device or _test_device)

    World.__init__ = _init_on_test_device
