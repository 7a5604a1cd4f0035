"""Rebound ratio equals the material's restitution, independent of impact speed.

dem: explicit stepping enters and leaves a contact at an arbitrary phase within a step, so the
rebound error is first order in dt/T_contact (measured: up to 7% at dt=1e-4, i.e. 33 steps per
contact for k=1e5, m=0.1, e=0.3; up to 0.73% at dt=1e-5). The tests run at dt=1e-5 and allow 1.5%;
the accuracy benchmark charts the error for larger steps. The impulse solver applies restitution
exactly in one step: float64 round-off only.
"""
import numpy as np
import pytest

SPEEDS = [0.3, 2.0, 8.0]
TOL = {"dem": 0.015, "impulse": 1e-9}
DT = {"dem": 1e-5, "impulse": 1e-4}


def run_until_separated(world, steps):
    world.step(steps)
    return world.state()


@pytest.mark.parametrize("solver", ["dem", "impulse"])
@pytest.mark.parametrize("e", [0.3, 0.8])
@pytest.mark.parametrize("v0", SPEEDS)
def test_plane_rebound(make_world, sphere_on_plane, solver, e, v0):
    # Start just above the plane so the contact begins on the first steps, whatever the speed.
    world = make_world(sphere_on_plane([0, 0, 0.0501], [0, 0, -v0], restitution=e,
                                       solver=solver, dt=DT[solver]))
    s = run_until_separated(world, int(0.02 / DT[solver]))
    assert s["position"][0, 2] > 0.05, "sphere must have left the plane"
    assert s["velocity"][0, 2] / v0 == pytest.approx(e, rel=TOL[solver])


def pair_scene(v0, m1, m2, e, solver, r1=0.05, r2=0.05):
    return {
        "world": {"dt": DT[solver], "solver": solver, "gravity": [0, 0, 0], "device": "cpu",
                  "precision": "float64"},
        "material": {"restitution": e, "friction": 0.0, "stiffness": 1e5},
        "particles": [
            {"position": [-(r1 + 1e-4), 0, 0], "velocity": [v0, 0, 0], "radius": r1, "mass": m1},
            {"position": [r2 + 1e-4, 0, 0], "velocity": [0, 0, 0], "radius": r2, "mass": m2},
        ],
    }


@pytest.mark.parametrize("solver", ["dem", "impulse"])
@pytest.mark.parametrize("v0", SPEEDS)
@pytest.mark.parametrize("m1,m2", [(0.1, 0.1), (0.1, 0.5)])
def test_pair_rebound_and_momentum(make_world, solver, v0, m1, m2):
    e = 0.6
    world = make_world(pair_scene(v0, m1, m2, e, solver))
    assert world.stages == ["neighbour_list", f"{solver}_step[particles]"]
    world.step(int(0.03 / DT[solver]))
    v = world.state()["velocity"]
    separation = v[1, 0] - v[0, 0]
    assert separation / v0 == pytest.approx(e, rel=TOL[solver])
    # Pair forces are equal and opposite within one step: momentum is conserved to round-off.
    p = m1 * v[0] + m2 * v[1]
    np.testing.assert_allclose(p, [m1 * v0, 0, 0], atol=1e-12 * m1 * v0 + 1e-15)
