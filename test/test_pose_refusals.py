"""The runtime's refusals of a collider pose (shared by sim_node and the Foxglove live view), with
no ROS: an empty frame_id, the words that name the collider, a pose for a static collider."""
from pathlib import Path

import numpy as np
import pytest

from impetus_ros.runtime.inputs import KinematicInputs
from impetus_ros.runtime.pose_gate import PoseRefused

SCENE = str(Path(__file__).parent / "scenes" / "colliders_small.yaml")
IDENTITY = (0.0, 0.0, 0.0, 1.0)


@pytest.fixture(scope="module")
def world():
    from impetus_ros.physics import World
    return World.from_scene(SCENE, device="cpu")


def refusal(inputs, name, position, frame="world", stamp=0.0):
    with pytest.raises(PoseRefused) as info:
        inputs.offer(name, position, IDENTITY, stamp, frame, "world", 0.0)
    return info.value


@pytest.mark.parametrize("name", ["paddle", "control_sphere"])
@pytest.mark.parametrize("frame", ["", "/", "map"])
def test_a_pose_without_the_expected_frame_is_refused(world, name, frame):
    inputs = KinematicInputs(world, 0.0)
    here = world.collider_pose(name)[0].copy()
    exc = refusal(inputs, name, here, frame=frame)  # no jump: only the frame is wrong
    assert exc.kind == "frame"
    assert f"frame_id {frame!r}" in str(exc) and "expected 'world'" in str(exc)
    np.testing.assert_array_equal(world.collider_pose(name)[0], here)


def test_a_pose_in_the_expected_frame_with_a_leading_slash_is_followed(world):
    inputs = KinematicInputs(world, 0.0)
    here = world.collider_pose("paddle")[0].copy()
    inputs.offer("paddle", here, IDENTITY, 0.0, "/world", "world", 0.0)


def test_a_refused_collider_pose_names_that_collider(world):
    inputs = KinematicInputs(world, 0.0)
    far = world.collider_pose("paddle")[0] + [5.0, 0.0, 0.0]
    jump = refusal(inputs, "paddle", far)
    assert jump.kind == "speed" and "paddle cannot jump" in str(jump)
    here = world.collider_pose("paddle")[0].copy()
    inputs.offer("paddle", here, IDENTITY, 1.0, "world", "world", 0.0)
    fast = refusal(inputs, "paddle", here + [50.0, 0.0, 0.0], stamp=1.001)
    assert fast.kind == "speed" and "paddle's implied speed must be <=" in str(fast)
    assert "ball" not in str(jump) + str(fast)


def test_a_pose_for_a_static_collider_is_refused_with_the_reason(world):
    inputs = KinematicInputs(world, 0.0)
    here = world.collider_pose("plate")[0].copy()
    exc = refusal(inputs, "plate", here)
    assert exc.kind == "static"
    assert str(exc) == ("collider 'plate' is static: it takes no pose (mode: kinematic in the "
                        "scene makes it movable)")
    np.testing.assert_array_equal(world.collider_pose("plate")[0], here)
