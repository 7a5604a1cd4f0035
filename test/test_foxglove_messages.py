"""The live view's words, without a WebSocket client: a pose for a static collider or with an empty
frame_id is refused and counted, an empty --frame-id ends impetus-foxglove with one line and exit
code 2, /diagnostics carries the fastest speed."""
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import serialize_message

pytest.importorskip("foxglove")

from impetus_ros.foxglove.client_poses import ClientPoses
from impetus_ros.runtime.inputs import KinematicInputs
from node_helpers import REPO

COLLIDERS = str(REPO / "test" / "scenes" / "colliders_small.yaml")


def client_pose(poses: ClientPoses, topic: str, position, frame="world"):
    """One PoseStamped from a client on ``topic``, then the stepping thread's apply."""
    poses.advertised(1, SimpleNamespace(id=7, topic=topic, encoding="cdr",
                                        schema_name="geometry_msgs/msg/PoseStamped"))
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(c) for c in position)
    msg.pose.orientation.w = 1.0
    poses.message(1, 7, bytes(serialize_message(msg)))
    poses.apply(0.0)


@pytest.fixture
def colliders():
    from impetus_ros.physics import World
    world = World.from_scene(COLLIDERS, device="cpu")
    counts = {"poses_accepted": 0, "poses_rejected": 0}
    return world, ClientPoses(KinematicInputs(world, 0.0), "world", counts), counts


def test_a_client_pose_for_a_static_collider_is_refused_and_counted(colliders):
    world, poses, counts = colliders
    here = world.collider_pose("plate")[0].copy()
    client_pose(poses, "/colliders/plate/pose", here + [0.0, 0.0, 0.01])
    assert counts == {"poses_accepted": 0, "poses_rejected": 1}
    assert poses.last_rejection == ("/colliders/plate/pose rejected: collider 'plate' is static: it "
                                    "takes no pose (mode: kinematic in the scene makes it movable)")
    np.testing.assert_array_equal(world.collider_pose("plate")[0], here)


def test_a_client_pose_with_an_empty_frame_id_is_refused_and_counted(colliders):
    world, poses, counts = colliders
    here = world.collider_pose("paddle")[0].copy()
    client_pose(poses, "/colliders/paddle/pose", here, frame="")
    assert counts == {"poses_accepted": 0, "poses_rejected": 1}
    assert poses.last_rejection == "/colliders/paddle/pose rejected: frame_id '', expected 'world'"
    client_pose(poses, "/colliders/paddle/pose", here)  # the same pose in the frame: followed
    assert counts == {"poses_accepted": 1, "poses_rejected": 1}


@pytest.mark.parametrize("frame_id", ["", "  ", "/"])
def test_impetus_foxglove_refuses_a_frame_id_that_names_no_frame(frame_id):
    """Before any World is built: the refusal comes at once (a server would otherwise start)."""
    done = subprocess.run([sys.executable, "-m", "impetus_ros.foxglove.cli", "--frame-id", frame_id,
                           "--scene", COLLIDERS, "--port", "0"], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert done.returncode == 2 and done.stdout == "", done
    assert len(done.stderr.splitlines()) == 1, done.stderr
    assert done.stderr.startswith(f"impetus-foxglove: --frame-id {frame_id!r}: frame_id ")
    assert "must not be empty" in done.stderr or "names no frame" in done.stderr


def test_a_live_view_refuses_an_empty_frame_id():
    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    world = World.from_scene(COLLIDERS, device="cpu")
    with pytest.raises(ValueError, match="^frame_id must not be empty$"):
        LiveView(world, port=0, frame_id="")


def test_the_live_view_diagnostics_carry_the_fastest_speed(sphere_on_plane):
    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    world = World.from_scene(sphere_on_plane((0.0, 0.0, 0.5), (0.3, 0.0, -0.4)), device="cpu")
    values = LiveView(world, port=0).status().values
    assert values["max_speed"] == f"{world.stats()['max_speed']:.6g}" == "0.5"
