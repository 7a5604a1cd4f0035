"""Static friction and rolling resistance from the contacts' history (kernels/history.py): what
must hold still holds still, at any time step, and what must move moves as the mechanics says.

Without a tangential spring a tetrahedron of spheres creeps apart at a rate set by dt, and a
sphere can never rest on a slope; these are the cases that showed it.
"""
import math

import numpy as np
import pytest

R = 0.01
G = 9.81


def tetrahedron(dt, mu, rolling=0.0):
    """Three spheres touching on the floor, a fourth in their pocket, just touching."""
    base = [[2 * R * math.cos(a) / math.sqrt(3), 2 * R * math.sin(a) / math.sqrt(3), R]
            for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]
    top = [0.0, 0.0, R + 2 * R * math.sqrt(2.0 / 3.0)]
    return {"world": {"dt": dt, "gravity": [0, 0, -G]},
            "material": {"friction": mu, "restitution": 0.5, "stiffness": 1.0e5, "density": 2500.0,
                         "rolling_friction": rolling},
            "planes": [{"normal": [0, 0, 1], "offset": 0}],
            "particles": [{"position": p, "radius": R} for p in base + [top]]}


def run_for(world, seconds):
    world.step(int(round(seconds / world.dt)))


@pytest.mark.parametrize("dt", [1.0e-4, 2.5e-5])
def test_tetrahedron_holds_without_creep(make_world, dt):
    # mu 0.6 holds it (the pocket needs ~0.34 between the top and the base, the floor less)
    w = make_world(tetrahedron(dt, 0.6))
    run_for(w, 0.5)
    x0 = w.positions().copy()
    run_for(w, 1.0)
    moved = np.linalg.norm(w.positions() - x0, axis=1)
    assert moved.max() < 1.0e-6, moved  # < 1 um/s, at either dt
    assert w.positions()[3, 2] > R + 2 * R * math.sqrt(2.0 / 3.0) - 1.0e-5  # the top did not sink


def test_tetrahedron_collapses_without_friction(make_world):
    # the same pile frictionless: the base slides apart and the top falls (the test can fail)
    w = make_world(tetrahedron(1.0e-4, 0.0))
    run_for(w, 0.5)
    assert w.positions()[3, 2] < R + 0.5 * R


def slope(angle_deg, mu, rolling, dt=1.0e-4):
    """A sphere resting on a plane through the origin tilted by ``angle_deg`` about y."""
    a = math.radians(angle_deg)
    n = [math.sin(a), 0.0, math.cos(a)]
    return {"world": {"dt": dt, "gravity": [0, 0, -G]},
            "material": {"friction": mu, "restitution": 0.5, "stiffness": 1.0e5, "density": 2500.0,
                         "rolling_friction": rolling},
            "planes": [{"normal": n, "offset": 0}],
            "particles": [{"position": [R * c for c in n], "radius": R}]}


@pytest.mark.parametrize("dt", [1.0e-4, 2.5e-5])
def test_sphere_rests_on_a_slope_below_its_rolling_angle(make_world, dt):
    # tan(4 deg) = 0.07 < mu_r = 0.1: the rolling spring holds it
    w = make_world(slope(4.0, 0.5, 0.1, dt))
    run_for(w, 0.3)
    x0 = w.positions()[0].copy()
    run_for(w, 1.0)
    assert np.linalg.norm(w.positions()[0] - x0) < 1.0e-6


@pytest.mark.parametrize("angle,mu_r", [(8.0, 0.1), (4.0, 0.0), (15.0, 0.05)])
def test_sphere_rolls_above_its_rolling_angle(make_world, angle, mu_r):
    # against a constant moment mu_r r F_n: (I + m r^2) alpha = m g r (sin - mu_r cos)
    a = math.radians(angle)
    w = make_world(slope(angle, 0.5, mu_r))
    run_for(w, 0.1)
    v0 = w.velocities()[0].copy()
    run_for(w, 0.4)
    accel = np.linalg.norm(w.velocities()[0] - v0) / 0.4
    expected = 5.0 / 7.0 * G * (math.sin(a) - mu_r * math.cos(a))
    assert accel == pytest.approx(expected, rel=0.02)
    # rolling, not sliding: the contact point is at rest (mu 0.5 holds tan 15 deg * 2/7)
    s = w.state()
    n = np.array([math.sin(a), 0.0, math.cos(a)])
    contact_v = s["velocity"][0] + np.cross(s["angular_velocity"][0], -R * n)
    assert np.linalg.norm(contact_v) < 1.0e-3 * np.linalg.norm(s["velocity"][0])


def test_sphere_slides_above_its_friction_angle(make_world):
    # tan(30 deg) = 0.577 > 3.5 mu = 0.35: it slides, a = g (sin - mu cos)
    a = math.radians(30.0)
    w = make_world(slope(30.0, 0.1, 0.0))
    run_for(w, 0.1)
    v0 = w.velocities()[0].copy()
    run_for(w, 0.3)
    accel = np.linalg.norm(w.velocities()[0] - v0) / 0.3
    assert accel == pytest.approx(G * (math.sin(a) - 0.1 * math.cos(a)), rel=0.01)


def test_pair_springs_are_opposite_and_follow_the_particles(make_world):
    """Both sides of a contact hold opposite springs; the history names particles, whatever the
    storage order, and forgets a contact once it opens."""
    rng = np.random.default_rng(3)
    pts = [[x * 2.05 * R, y * 2.05 * R, R + z * 2.0 * R] for x in range(5) for y in range(5) for z in range(3)]
    order = rng.permutation(len(pts))
    scene = {"world": {"dt": 1.0e-4}, "material": {"friction": 0.5, "stiffness": 1.0e5, "density": 2500.0},
             "planes": [{"normal": [0, 0, 1], "offset": 0}],
             "particles": [{"position": pts[k], "radius": R} for k in order]}
    w = make_world(scene)
    run_for(w, 0.2)
    contacts = w.open_contacts()
    pairs = {(i, j): s for (i, j), (s, _) in contacts.items() if isinstance(j, int)}
    assert len(pairs) > 20
    for (i, j), s in pairs.items():
        assert (j, i) in pairs, (i, j)
        np.testing.assert_allclose(pairs[(j, i)], -s, atol=1e-12)
    touching = {tuple(p) for p in w.contact_pairs()}
    assert {(i, j) for (i, j) in pairs if i < j} == touching
    floor = [k for k in contacts if k[1] == ("plane", 0)]
    assert len(floor) == 25  # the bottom layer, by particle index
    # a forced re-sort of the storage keeps every contact and spring, by particle
    w.stepper.reorder_due = True
    w.step(0)
    after = w.open_contacts()
    assert after.keys() == contacts.keys()
    for k, (s, _) in contacts.items():
        np.testing.assert_array_equal(after[k][0], s)


def test_a_contact_is_forgotten_when_it_opens(make_world):
    scene = slope(0.0, 0.5, 0.1)
    scene["material"]["restitution"] = 0.9
    scene["particles"][0].update(position=[0, 0, 2 * R], velocity=[0.3, 0, -0.5])
    w = make_world(scene)
    hits = 0
    for _ in range(400):
        w.step(1)
        hits += bool(w.open_contacts())
        if hits and not w.open_contacts():
            break
    assert hits and not w.open_contacts()  # it bounced: the floor contact came and went
    assert w.positions()[0, 2] > R


def test_a_particle_with_more_contacts_than_its_history_is_counted(make_world):
    # a sphere inside a 3 x 3 x 3 cube of overlapping spheres touches 26: the history holds 12
    pts = [[1.1 * R * x, 1.1 * R * y, 1.1 * R * z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)]
    w = make_world({"world": {"dt": 1.0e-4, "gravity": [0, 0, 0]}, "material": {"friction": 0.5},
                    "particles": [{"position": p, "radius": R} for p in pts]})
    w.step(1)
    assert w.stats()["history_overflow"] >= 26 - 12
    calm = make_world(tetrahedron(1.0e-4, 0.6))
    calm.step(100)
    assert calm.stats()["history_overflow"] == 0


def test_front_ends_warn_when_the_history_overflows():
    from impetus_ros.runtime import health
    calm = health.Window(wall=1.0, requested=10, done=10, rtf=1.0)
    assert health.warnings(calm, 0.01, 0, 0) == []
    warned = health.warnings(calm, 0.01, 0, 42)
    assert len(warned) == 1 and "42 contact-steps had no friction spring" in warned[0]
    assert health.verdict(None, False, warned)[0] == health.WARN


def test_a_resting_sphere_stops_spinning_against_full_rolling_resistance(make_world):
    # mu_r 1 on a wall: the rolling spring's mode (k_r on the sphere's own inertia) is 2.4 times
    # the normal one; the substeps must follow it, or the spin rings at the cap forever
    scene = slope(0.0, 1.0, 1.0)
    scene["material"]["density"] = 1000.0  # lighter: dt 1e-4 is then near the old limit
    scene["particles"][0]["angular_velocity"] = [0.5, 0.0, 0.0]
    w = make_world(scene)
    run_for(w, 0.2)
    assert np.linalg.norm(w.state()["angular_velocity"][0]) < 1.0e-3


def test_two_grains_rolling_on_each_other_like_gears_stop_against_rolling_resistance(make_world):
    # Grain A rests on grain B, B on a floor with no friction and no rolling resistance: A spins
    # +w about y, B -w, so their contact points move together (no slip, no friction) and only
    # their relative rolling w_A - w_B = 2w is resisted. EPSD holds the pair at mu_r R* F_n with
    # R* = R / 2 and F_n A's weight: each spin slows at that moment over I = 2/5 m R^2 until
    # both stop, with opposite moments (the pair's spin stays zero). (DEME's rolling term acts on
    # w_A + w_B between grains, so it leaves this pair spinning: bench/peers/deme_terramechanics.)
    k, mu_r, rho, w0 = 1.0e5, 0.1, 2500.0, 1.0
    m = rho * 4.0 / 3.0 * math.pi * R ** 3
    d = m * G / k  # the linear spring's overlap under one grain's weight
    grain = {"friction": 0.5, "restitution": 0.5, "stiffness": k, "density": rho, "rolling_friction": mu_r}
    slick = dict(grain, friction=0.0, rolling_friction=0.0)
    scene = {"world": {"dt": 2.0e-5, "gravity": [0, 0, -G], "precision": "float64"},
             "material": grain, "materials": {"slick": slick},
             "material_pairs": [{"materials": ["default", "slick"], "friction": 0.0, "rolling_friction": 0.0}],
             "colliders": [{"name": "floor", "shape": {"box": {"size": [0.2, 0.2, 0.02]}},
                            "position": [0, 0, -0.01], "material": "slick"}],
             "particles": [{"position": [0, 0, R - 2 * d], "radius": R, "angular_velocity": [0, -w0, 0]},
                           {"position": [0, 0, 3 * R - 3 * d], "radius": R, "angular_velocity": [0, w0, 0]}]}
    w = make_world(scene)
    spin = lambda: w.state()["angular_velocity"][:, 1].copy()  # noqa: E731  (B, A)
    run_for(w, 0.002)  # the rolling spring is at its cap within ~0.5 ms
    s1 = spin()
    run_for(w, 0.004)
    s2 = spin()
    decel = mu_r * 0.5 * R * m * G / (0.4 * m * R ** 2)
    assert (s1[1] - s2[1]) / 0.004 == pytest.approx(decel, rel=0.03)  # A slows at the cap
    assert (s2[0] - s1[0]) / 0.004 == pytest.approx(decel, rel=0.03)  # B as much, the other way
    assert abs(s2[0] + s2[1]) < 1.0e-9 * w0  # equal and opposite moments
    run_for(w, 0.05)
    assert np.abs(spin()).max() < 0.01 * w0  # stopped; the stack stands where it stood
    assert np.abs(w.positions()[:, :2]).max() < 1.0e-9
