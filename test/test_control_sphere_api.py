"""The control ball is the scene's control_sphere: key: a collider the colliders: list happens to
name control_sphere does not make one."""
import pytest


def scene(**extra):
    return {"world": {"gravity": [0, 0, 0]}, "particles": [{"position": [0, 0, 0.5], "radius": 0.02}],
            **extra}


def test_a_collider_named_control_sphere_is_not_the_control_ball(make_world):
    world = make_world(scene(colliders=[{"name": "control_sphere", "shape": {"box": {"size": [0.1, 0.1, 0.1]}},
                                         "position": [0, 0, 1], "mode": "kinematic"}]))
    assert not world.has_control_sphere
    assert world.control_sphere_radius is None and world.ball_position is None
    with pytest.raises(RuntimeError, match="this scene has no control_sphere"):
        world.set_control_sphere([0, 0, 0.9])
    world.set_collider_pose("control_sphere", [0, 0, 0.9])  # it is an ordinary collider


def test_the_control_sphere_key_makes_the_ball(make_world):
    world = make_world(scene(control_sphere={"position": [0, 0, 1], "radius": 0.07}))
    assert world.has_control_sphere and world.control_sphere_radius == 0.07
    world.set_control_sphere([0, 0, 0.9], [0, 0, 0])
    assert list(world.ball_position) == [0, 0, 0.9]
