"""control_sphere: is read once, by the scene parser, into an ordinary collider: a kinematic sphere
named control_sphere, first among the colliders, moving at the key's velocity."""
import math

import numpy as np
import pytest

from impetus_ros.physics import limits, load_scene

BALL = {"position": [0.1, -0.2, 0.5], "radius": 0.06, "velocity": [1.5, 0.0, -0.25]}


def scene(colliders=(), **top):
    return {"world": {"device": "cpu"}, "particles": [], "colliders": list(colliders)} | top


def pin(name="pin"):
    return {"name": name, "shape": {"capsule": {"radius": 0.01, "length": 0.05}}, "position": [0, 0, 0.2],
            "mode": "kinematic"}


def test_the_control_sphere_is_a_kinematic_sphere_collider_in_the_scenes_material():
    s = load_scene(scene(control_sphere=BALL))
    (ball,) = s.colliders
    assert (ball.name, ball.kind, ball.mode, ball.params) == ("control_sphere", "sphere", "kinematic",
                                                              {"radius": 0.06})
    np.testing.assert_array_equal(ball.position, BALL["position"])
    np.testing.assert_array_equal(ball.orientation, [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(ball.velocity, BALL["velocity"])
    assert math.isnan(ball.restitution) and math.isnan(ball.friction)  # NaN: the scene's material
    assert ball.closed and ball.vertices is None and ball.triangles is None
    # the key as it was read stays on the scene for its readers
    assert s.control_sphere["radius"] == 0.06
    np.testing.assert_array_equal(s.control_sphere["velocity"], BALL["velocity"])


def test_a_control_sphere_at_rest_and_a_listed_collider_start_with_no_velocity():
    s = load_scene(scene([pin()], control_sphere={"position": [0, 0, 1], "radius": 0.1}))
    assert [c.name for c in s.colliders] == ["control_sphere", "pin"]
    for c in s.colliders:
        np.testing.assert_array_equal(c.velocity, np.zeros(3))
        assert not c.velocity.flags.writeable  # specs are shared by whoever reads the scene


def test_without_the_key_there_is_no_control_sphere_collider():
    s = load_scene(scene([pin()]))
    assert s.control_sphere is None and [c.name for c in s.colliders] == ["pin"]


def test_the_control_sphere_does_not_count_against_the_listed_colliders():
    items = [pin(f"c{i}") for i in range(limits.MAX_COLLIDERS)]
    assert len(load_scene(scene(items, control_sphere=BALL)).colliders) == limits.MAX_COLLIDERS + 1


@pytest.mark.parametrize("key", ["position", "radius", "velocity"])
def test_the_control_sphere_keys_are_checked_under_their_own_path(key):
    bad = {**BALL, key: "fast"}
    with pytest.raises(ValueError, match=rf"^control_sphere\.{key}: must be"):
        load_scene(scene(control_sphere=bad))


def test_the_world_takes_the_control_sphere_from_the_colliders_once_first_and_moving(make_world):
    grain = {"position": [0.0, 0.0, 2.0], "radius": 0.01}  # far from both colliders
    world = make_world(scene([pin()], control_sphere=BALL, particles=[grain]), precision="float64")
    assert world.collider_names == ["control_sphere", "pin"]
    assert world.has_control_sphere and world.control_sphere_radius == 0.06
    np.testing.assert_array_equal(world.ball_velocity, BALL["velocity"])
    np.testing.assert_array_equal(world.collider_velocity("pin")[0], np.zeros(3))
    world.step(10)  # between poses the ball moves on at its velocity
    expected = np.add(BALL["position"], np.multiply(BALL["velocity"], world.time))
    np.testing.assert_allclose(world.ball_position, expected, rtol=0, atol=1e-12)
