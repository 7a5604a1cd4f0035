"""Sliding to rolling: a sphere launched with v0 and no spin ends rolling at 5/7 v0 with w r = v,
after t = 2 v0 / (7 mu g) (solid sphere, I = 2/5 m r^2; Coulomb friction on a plane)."""
import numpy as np
import pytest

G, MU, V0, R, M, K = 9.81, 0.3, 2.0, 0.05, 0.1, 1.0e5


@pytest.mark.parametrize("solver", ["dem", "impulse"])
def test_slide_to_roll(make_world, sphere_on_plane, solver):
    z0 = R - M * G / K if solver == "dem" else R  # start at the resting overlap: no bounce
    world = make_world(sphere_on_plane([0, 0, z0], [V0, 0, 0], friction=MU, solver=solver,
                                       gravity=(0, 0, -G), dt=1e-4, restitution=0.3))
    t_roll = 2 * V0 / (7 * MU * G)
    speeds = []
    for _ in range(int(1.5 * t_roll / 1e-3)):
        world.step(10)
        st = world.state()
        speeds.append(st["velocity"][0, 0] - st["angular_velocity"][0, 1] * R)  # slip speed
    s = world.state()
    v, wy = s["velocity"][0, 0], s["angular_velocity"][0, 1]
    # 5/7 v0 to 0.5%: the stick phase ends slip within one step, so only the last step's
    # deceleration (mu g dt = 3e-4 m/s, 0.02%) and the dem spring's vertical jitter remain.
    assert v == pytest.approx(5 / 7 * V0, rel=5e-3)
    assert wy * R == pytest.approx(v, rel=5e-3)  # rolling without slip, about +y for motion +x
    # Time to roll: first sample (every 1 ms) with slip below 0.1% of v0.
    t_hit = (np.argmax(np.abs(np.array(speeds)) < 1e-3 * V0) + 1) * 1e-3
    assert t_hit == pytest.approx(t_roll, abs=0.02 * t_roll + 2e-3)


def test_friction_zero_leaves_spin_untouched(make_world, sphere_on_plane):
    spin = (3.0, -7.0, 11.0)
    world = make_world(sphere_on_plane([0, 0, R - M * G / K], [1.0, 0, 0], friction=0.0,
                                       gravity=(0, 0, -G), angular_velocity=spin))
    assert world.stages == ["dem_step[planes]"]  # no tangential/torque code at all
    world.step(500)
    s = world.state()
    np.testing.assert_array_equal(s["angular_velocity"][0], spin)
    assert s["velocity"][0, 0] == pytest.approx(1.0, abs=1e-12)  # and no drag either


def test_set_material_friction_switches_variant(make_world, sphere_on_plane):
    world = make_world(sphere_on_plane([0, 0, R], [1.0, 0, 0], friction=0.3))
    assert world.stages == ["dem_step[planes+friction]"]
    world.set_material(friction=0.0)
    assert world.stages == ["dem_step[planes]"]
    with pytest.raises(ValueError, match="restitution"):
        world.set_material(restitution=1.5)
