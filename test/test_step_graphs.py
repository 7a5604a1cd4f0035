"""Steps replayed from recorded graphs are the plain launches' steps, bit for bit, whatever
changes between calls: collider poses, body velocities, materials, gravity, the step count."""
from dataclasses import replace

import numpy as np
import pytest

from impetus_ros.physics import World, load_scene
from impetus_ros.physics.world import LaunchSettings, RunawayStateError

R = 0.01


def busy_scene(neighbours: str = "verlet_list") -> dict:
    """Grains falling on a floor beside a box body, a kinematic paddle sweeping through them."""
    return {"world": {"device": "cpu", "dt": 2e-4, "neighbours": neighbours,
                      "slots_grid": {"dims": 16, "slots_per_cell": 64}},
            "material": {"restitution": 0.4, "friction": 0.4, "stiffness": 2e3},
            "particles": [{"block": {"lower": [-0.05, -0.05, 0.012], "upper": [0.05, 0.05, 0.06],
                                     "radius": R, "spacing": 0.021, "jitter": 0.3}}],
            "planes": [{"normal": [0, 0, 1]}],
            "bodies": [{"box": {"size": [0.04, 0.04, 0.02], "sphere_radius": 0.01},
                        "position": [0.0, 0.0, 0.09],
                        "density": 1000.0}],
            "colliders": [{"name": "paddle", "shape": {"box": {"size": [0.01, 0.12, 0.03]}},
                           "position": [-0.08, 0.0, 0.02], "mode": "kinematic"}]}


def drive(world: World) -> list:
    """Step calls of many lengths (graphs of both buffer parities, recorded at a chunk's third
    run) with changes in between; returns what the world reports after each call."""
    out = []
    for k, n in enumerate((1, 3, 2, 5, 3, 7, 3, 3, 5, 3, 5, 5, 3)):
        world.set_collider_pose("paddle", [-0.08 + 0.01 * k, 0.0, 0.02], velocity=[0.5, 0.0, 0.0],
                                angular_velocity=[0.0, 0.0, 1.0])
        if k == 3:
            world.set_body_velocity(0, [0.0, 0.0, -0.5], [0.0, 2.0, 0.0])
        if k == 5:
            world.configure(friction=0.0, gravity=[0.0, 1.0, -9.81])  # another variant and key
        world.step(n)
        force, torque = world.collider_wrench("paddle")
        out.append((world.state(), world.body_state(), force, torque, world.time, world.steps,
                    world.stats()["contacts"]))
    return out


@pytest.mark.parametrize("neighbours", ["verlet_list", "slots"])
def test_graph_replay_is_the_plain_launches_bit_for_bit(neighbours):
    # on the CPU: a GPU's atomics (the bodies' force sums) add in no fixed order, so two plain
    # runs there differ too
    plain = drive(World.from_scene(busy_scene(neighbours), device="cpu", launch=LaunchSettings(graphs=False)))
    graphs = World.from_scene(busy_scene(neighbours), device="cpu", launch=LaunchSettings(graphs=True))
    replayed = drive(graphs)
    assert graphs.recorded_graphs > 0  # the later calls did replay graphs
    moved = np.abs(plain[-1][0]["position"] - plain[0][0]["position"]).max()
    assert moved > 0.5 * R  # the scene did something to compare
    for a, b in zip(plain, replayed):
        for key in a[0]:
            np.testing.assert_array_equal(a[0][key], b[0][key], err_msg=key)
        for key in a[1]:
            np.testing.assert_array_equal(a[1][key], b[1][key], err_msg=f"body {key}")
        np.testing.assert_array_equal(a[2], b[2])
        np.testing.assert_array_equal(a[3], b[3])
        assert a[4:] == b[4:]


def near_runaway() -> World:
    """Particle 1 just under the runaway speed, gaining 10 m/s a step: it passes 1e5 m/s at step
    10. Its speed barely changes, so the speed-based substeps do not (they are part of a graph)."""
    base = load_scene({"world": {"device": "cpu", "dt": 0.01, "gravity": [0, 0, -1000.0]},
                       "particles": [{"position": [0, 0, 0], "radius": 1000.0, "mass": 1.0},
                                     {"position": [5000.0, 0, 0], "radius": 1000.0, "mass": 1.0}],
                       "collisions": {"particles": False}})
    return World(replace(base, velocity=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -99_900.0]])),
                 launch=LaunchSettings(graphs=True))  # (the CPU's default is plain launches)


def test_a_fault_inside_a_replayed_graph_names_its_step():
    world = near_runaway()
    for _ in range(2):  # and the same again after a reset
        world.step(1)
        for _ in range(4):  # steps 1-8; the chunk of 2 steps is recorded at its third run
            world.step(2)
        assert world.recorded_graphs > 0
        with pytest.raises(RunawayStateError, match=r"at step 10 \(particle 1,"):
            world.step(2)  # steps 9-10: a replay
        world.reset()


@pytest.mark.parametrize("substeps", [None, 3])
def test_a_fault_names_its_step_across_many_reorders(substeps):
    # Colliding and falling fast, the pair rebuilds its list every substep, so the state is put
    # in cell order (a buffer swap outside the step kernel) every few steps: the step count must
    # travel with it. Falling at 99,500 m/s under 1000 m/s^2, particle 1 passes the runaway
    # speed (1e5 m/s) during step 50 (t = 0.5 s).
    w = {"device": "cpu", "dt": 0.01, "gravity": [0, 0, -1000.0]}
    if substeps:
        w["substeps"] = substeps
    base = load_scene({"world": w,
                       "particles": [{"position": [0, 0, 0], "radius": 1000.0, "mass": 1.0},
                                     {"position": [5000.0, 0, 0], "radius": 1000.0, "mass": 1.0}]})
    world = World(replace(base, velocity=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -99_500.0]])))
    with pytest.raises(RunawayStateError) as err:
        for _ in range(200):
            world.step(1)
    assert "at step 50 (particle 1," in str(err.value).split(";")[0]
