"""sim_node and saved worlds, in-process over real DDS: ~/save_state writes the whole world to
snapshot_dir and answers with the path, a scene with world.initial_state starts from it (and
~/reset returns to it), and a snapshot_dir that cannot be written is refused when it is set."""
import json

import numpy as np
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool, Trigger

from impetus_ros.physics import World, load_scene
from node_helpers import SCENE, call


def test_save_state_then_start_from_it_and_reset_to_it(ros_node, tmp_path):
    node, peer, spin_until = ros_node(snapshot_dir=str(tmp_path))
    assert spin_until(lambda: node.world.steps > 20)
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=True)).success
    saved_positions = node.world.positions().copy()
    r = call(peer, spin_until, Trigger, "/sim_node/save_state", Trigger.Request())
    assert r.success and r.message.startswith(str(tmp_path)) and r.message.endswith(".npz"), r.message
    again = call(peer, spin_until, Trigger, "/sim_node/save_state", Trigger.Request())
    assert again.success and again.message != r.message  # a second save of the paused state is kept too
    loaded = World.from_state(r.message)
    np.testing.assert_array_equal(loaded.positions(), saved_positions)
    assert loaded.steps == node.world.steps


def test_a_scene_with_an_initial_state_starts_from_it_and_resets_to_it(ros_node, tmp_path):
    w = World.from_scene(SCENE)
    w.step(200)
    bed = w.save_state(tmp_path / "bed.npz")
    raw = dict(load_scene(SCENE).raw)  # the small box's own keys, its particles from the file
    raw.pop("particles")
    raw["world"] = dict(raw.get("world", {}), initial_state=str(bed))
    scene = tmp_path / "from_bed.yaml"
    scene.write_text(json.dumps(raw))
    node, peer, spin_until = ros_node(scene=str(scene))
    assert node.world.started_from == str(bed)
    np.testing.assert_array_equal(node.world.positions(), w.positions())
    assert spin_until(lambda: node.world.steps > 10)
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=True)).success
    before = node.sim_time
    r = call(peer, spin_until, Trigger, "/sim_node/reset", Trigger.Request())
    assert r.success and "the saved world" in r.message
    np.testing.assert_array_equal(node.world.positions(), w.positions())
    # a run from a bed has its own time, from 0; the stamps go on from where they were
    assert node.world.time == 0.0 and node.sim_time == before


def test_a_snapshot_dir_that_cannot_be_written_is_refused(ros_node, tmp_path):
    node, peer, spin_until = ros_node()
    result = node.set_parameters([Parameter("snapshot_dir", value=str(tmp_path / "missing"))])[0]
    assert not result.successful and "no such directory" in result.reason
    assert node.get_parameter("snapshot_dir").value == ""
