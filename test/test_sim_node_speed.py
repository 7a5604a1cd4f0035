"""/diagnostics of sim_node over real DDS carries the world's fastest speed (World.stats()), and
frame_id refuses a value that names no frame, as impetus-foxglove's --frame-id does."""
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter

from node_helpers import collect


def test_diagnostics_carry_the_fastest_speed(ros_node, sphere_on_plane, tmp_path):
    scene = tmp_path / "moving.yaml"
    scene.write_text(yaml.safe_dump(sphere_on_plane((0.0, 0.0, 0.5), (0.3, 0.0, -0.4))))
    node, peer, spin_until = ros_node(scene=str(scene), paused=True)  # a still world: stats() stays
    got = collect(peer, DiagnosticArray, "/diagnostics")
    assert spin_until(lambda: len(got) >= 1)
    values = {kv.key: kv.value for kv in got[-1].status[0].values}
    assert values["max_speed"] == f"{node.world.stats()['max_speed']:.6g}" == "0.5"


def test_frame_id_refuses_a_value_that_names_no_frame(ros):
    node, peer, spin_until = ros
    for value, why in (("", "frame_id must not be empty"),
                       ("/", "frame_id '/' names no frame (a leading '/' is dropped, as tf2 does)")):
        result = node.set_parameters([Parameter("frame_id", value=value)])[0]
        assert not result.successful and result.reason == why
    assert node.get_parameter("frame_id").value == "world"
