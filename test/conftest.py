import os
import time

import pytest
import warp as wp

wp.config.quiet = True  # kernel-compile chatter is noise in test logs

# Every ROS test in this session talks over localhost only, on a domain of its own.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))


# `--device cuda:0` (or IMPETUS_TEST_DEVICE=cuda:0) runs the physics tests on a GPU: they build
# their Worlds through `make_world`, which puts each one on this device whatever its scene says.
def pytest_addoption(parser):
    parser.addoption("--device", default=os.environ.get("IMPETUS_TEST_DEVICE") or "cpu",
                     help="Warp device the physics tests run on: cpu (default), cuda or cuda:N")


def pytest_configure(config):
    name = config.getoption("--device")
    if name == "cpu":  # the default run never starts Warp here
        config.test_device = name
        return
    try:  # a device that is not there fails the run once, not every test
        config.test_device = wp.get_device(name).alias
    except (RuntimeError, ValueError) as e:
        raise pytest.UsageError(f"--device {name}: {e}") from None


@pytest.fixture(scope="session")
def device(pytestconfig) -> str:
    """The Warp device the physics tests run on (--device)."""
    return pytestconfig.test_device


@pytest.fixture
def make_world(device):
    """make_world(scene, **kw) -> World.from_scene(scene, device=<the test device>, **kw)."""
    from impetus_ros.physics import World

    def make(scene, **kw):
        kw.setdefault("device", device)
        return World.from_scene(scene, **kw)
    return make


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


# sim_node in-process over real DDS (rclpy is imported only by the tests that use these)
@pytest.fixture
def ros_node():
    """start(**overrides) -> (node, peer, spin_until): sim_node on the small scene (100 Hz, 4 steps a
    tick unless overridden) and a peer node, spun by one executor; torn down after the test."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from impetus_ros.ros.sim_node import SimNode
    from node_helpers import SCENE

    made = []

    def start(scene=None, **overrides):
        rclpy.init()
        params = {"scene": scene or SCENE, "rate_hz": 100.0, "steps_per_tick": 4}
        params.update(overrides)
        node = SimNode(parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        peer = rclpy.create_node("test_peer")
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        ex.add_node(peer)
        made.append((ex, node, peer))

        def spin_until(cond, timeout=10.0):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.02)
                if cond():
                    return True
            return False

        return node, peer, spin_until

    yield start
    for ex, node, peer in made:
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()
    rclpy.try_shutdown()


@pytest.fixture
def ros(ros_node):
    return ros_node()


