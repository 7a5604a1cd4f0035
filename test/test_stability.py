"""Extreme inputs stay finite or stop with a clear diagnostic."""
import numpy as np
import pytest

from impetus_ros.physics import SceneError


def two(p0, p1, *, solver="dem", r=0.05, v0=(0, 0, 0), v1=(0, 0, 0)):
    return {"world": {"device": "cpu", "solver": solver, "gravity": [0, 0, 0], "dt": 1e-4},
            "particles": [{"position": p0, "velocity": list(v0), "radius": r, "mass": 0.1},
                          {"position": p1, "velocity": list(v1), "radius": r, "mass": 0.1}]}


@pytest.mark.parametrize("solver", ["dem", "impulse"])
def test_coincident_centres_get_a_finite_momentum_conserving_push(make_world, solver):
    world = make_world(two([0.1, 0.2, 0.3], [0.1, 0.2, 0.3], solver=solver))
    world.step(200)
    s = world.state()
    assert np.isfinite(s["position"]).all() and np.isfinite(s["velocity"]).all()
    assert np.linalg.norm(s["position"][0] - s["position"][1]) >= 0.1 - 1e-4  # separated
    np.testing.assert_allclose(s["velocity"].sum(axis=0), 0, atol=1e-5)
    # deep overlap is released at no more than the separation-speed cap (10 m/s by default)
    assert np.linalg.norm(s["velocity"][0] - s["velocity"][1]) <= 10.0 * 1.01


def test_step_past_stable_limit_is_refused_with_the_limit(make_world):
    scene = two([0, 0, 0], [1, 0, 0])
    scene["world"].update(dt=0.01, substeps=1)
    scene["material"] = {"stiffness": 1e5}
    with pytest.raises(SceneError, match=r"world\.dt: .* exceeds the stable limit .* substeps >= \d+"):
        make_world(scene)


def test_auto_substeps_keep_large_steps_stable(make_world, caplog):
    scene = two([-0.0501, 0, 0], [0.0501, 0, 0], v0=(1, 0, 0), v1=(-1, 0, 0))
    scene["world"]["dt"] = 0.01
    scene["material"] = {"stiffness": 1e5, "restitution": 0.5}
    with caplog.at_level("INFO", logger="impetus_ros.physics"):
        world = make_world(scene)
    assert world.substeps > 1 and "substeps" in caplog.text
    assert world.dt_sub <= 0.5 * world.stable_dt()
    world.step(5)
    v = world.state()["velocity"]
    assert np.isfinite(v).all() and v[1, 0] - v[0, 0] > 0  # bounced apart, did not blow up


@pytest.mark.parametrize("count", [0, 1])
def test_empty_and_single_particle_worlds(make_world, count):
    scene = {"world": {"device": "cpu"}, "planes": [{"normal": [0, 0, 1]}],
             "control_sphere": {"position": [0, 0, 0.3], "radius": 0.1},
             "particles": [{"position": [0, 0, 0.2], "radius": 0.05}] * count}
    world = make_world(scene)
    world.step(10)
    assert world.time == pytest.approx(10 * world.dt)
    assert world.stats()["particles"] == count
    assert world.state()["position"].shape == (count, 3)


def test_plane_is_solid_below_no_tunnelling_at_1000_m_per_s(make_world, sphere_on_plane):
    world = make_world(sphere_on_plane([0, 0, 0.06], [0, 0, -1000.0], dt=1e-4))
    world.step(2000)
    s = world.state()
    assert np.isfinite(s["position"]).all()
    assert s["position"][0, 2] > 0.0  # pushed back out, above the plane
