"""particles/markers over real DDS for a scene whose bodies are drawn as many spheres: max_markers
bounds every sphere drawn (the particles' and the bodies' SPHERE_LISTs together), one stride for
all, each body keeping its first sphere; and the "markers off by default" rule counts them all."""
import math

import numpy as np
import yaml
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

def cluster(nx: int, ny: int, nz: int, spacing: float) -> dict:
    """A body of nx * ny * nz touching spheres on a grid."""
    centers = [[i * spacing, j * spacing, k * spacing]
               for k in range(nz) for j in range(ny) for i in range(nx)]
    return {"spheres": {"centers": centers, "radii": [spacing / 2] * len(centers)}}


def write_scene(path, loose: dict, bodies: list) -> str:
    path.write_text(yaml.safe_dump({
        "world": {"dt": 1.0e-3, "device": "cpu"}, "particles": [loose], "bodies": bodies,
        "collisions": {"particles": False}}))
    return str(path)


def sphere_lists(raw: bytes) -> dict[tuple[str, int], Marker]:
    return {(m.ns, m.id): m for m in deserialize_message(raw, MarkerArray).markers
            if m.type == Marker.SPHERE_LIST}


def test_max_markers_bounds_the_particles_and_the_bodies_spheres_together(ros_node, tmp_path):
    scene = write_scene(tmp_path / "bodies.yaml",
                        {"block": {"lower": [0, 0, 0], "upper": [0.1, 0.1, 0.02], "radius": 0.01,
                                   "spacing": 0.025}},
                        [{**cluster(10, 10, 3, 0.012), "position": [0.5, 0.0, 0.3]},
                         {"spheres": {"centers": [[0, 0, 0], [0.02, 0, 0]], "radii": [0.01, 0.01]},
                          "position": [-0.5, 0.0, 0.3]},
                         {"box": {"size": [0.1, 0.1, 0.1], "sphere_radius": 0.005},  # a CUBE: no spheres
                          "position": [0.0, 0.5, 0.3]}])
    node, peer, spin_until = ros_node(scene=scene, paused=True, max_markers=40)
    world = node.world
    assert world.count == 16 and world.body_count == 3
    got = []
    peer.create_subscription(MarkerArray, "/particles/markers", got.append, 10, raw=True)
    assert spin_until(lambda: len(got) >= 1)
    lists = sphere_lists(got[-1])
    assert set(lists) == {("particles", 0), ("bodies", 0), ("bodies", 1)}
    # the smallest stride k with ceil(16/k) + ceil(300/k) + ceil(2/k) <= 40 is 9 (8 gives 41)
    assert node.outputs.marker_stride == 9
    assert [len(lists[key].points) for key in sorted(lists)] == [34, 1, 2]  # bodies 0, 1; particles
    assert sum(len(m.points) for m in lists.values()) <= 40
    spheres = world.body_spheres()
    for b in (0, 1):  # every 9th of the body's own spheres, its first included
        drawn = np.array([[p.x, p.y, p.z] for p in lists[("bodies", b)].points])
        np.testing.assert_allclose(drawn, spheres["position"][spheres["body"] == b][::9], atol=1e-6)


def test_markers_are_off_by_default_when_the_spheres_drawn_pass_the_bound(ros_node, tmp_path):
    """19,990 loose particles and a body of 20 spheres: 20,010 spheres to draw, markers off."""
    scene = write_scene(tmp_path / "big.yaml",
                        {"random": {"count": 19_990, "lower": [0, 0, 0], "upper": [10, 10, 10],
                                    "radius": 0.01}},
                        [{**cluster(5, 4, 1, 0.02), "position": [5.0, 5.0, 12.0]}])
    node, peer, spin_until = ros_node(scene=scene, paused=True)
    assert node.get_parameter("publish_markers").value is False
    logs = []  # /rosout keeps its last messages for late subscribers (transient local)
    peer.create_subscription(Log, "/rosout", logs.append,
                             QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(lambda: any("particles/markers off: 20010 spheres" in m.msg for m in logs),
                      timeout=5), [m.msg for m in logs]


def test_the_stride_is_the_smallest_that_fits_and_never_hides_a_body():
    from impetus_ros.runtime.marker_budget import drawn_count, marker_stride
    assert marker_stride([16, 300, 2], 40) == 9
    assert marker_stride([100], 10) == 10 == math.ceil(100 / 10)
    assert marker_stride([5, 5], 100) == 1  # within the bound: everything
    assert marker_stride([50, 1, 1, 1], 2) == 50  # one each is already more than 2: one each
    assert drawn_count([16, 300, 2], 9) == 37 and drawn_count([0, 7], 3) == 3
