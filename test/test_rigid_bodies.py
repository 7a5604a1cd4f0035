"""Rigid bodies built from spheres, tested against mechanics: Euler's free rigid body, friction on
an incline, a one-sphere body against a loose particle, resting and stacking, momentum, and the
contact set against brute force."""
import math
from pathlib import Path

import numpy as np
import pytest

from impetus_ros.physics import SceneError, World
from impetus_ros.physics import quaternions as Q

REPO = Path(__file__).resolve().parents[1]
BOX = {"size": [0.10, 0.06, 0.04], "sphere_radius": 0.01}  # three distinct principal moments


@pytest.fixture
def world(make_world):
    """world(world={...}, **scene parts) -> a World on the test device, dt 1e-3 unless given."""
    def build(**parts) -> World:
        w = parts.pop("world", {})
        return make_world({"world": {"dt": 1e-3, **w}, **parts})
    return build


def body_frame_omega(w: World) -> np.ndarray:
    b = w.body_state()
    return Q.rotate(Q.conjugate(b["orientation"].astype(np.float64)), b["angular_velocity"].astype(np.float64))


# ---- free tumbling: Euler's equations ------------------------------------------------------------
@pytest.mark.parametrize("axis,flips", [(0, False), (1, True), (2, False)])
def test_free_tumbling_keeps_momentum_and_energy_and_flips_only_about_the_middle_axis(world, axis, flips):
    """No gravity, no contacts: L (world) and the kinetic energy stay; spun near the intermediate
    axis (y: moments x < y < z for this box) it flips over and back (Dzhanibekov); near the
    smallest or largest axis it only wobbles."""
    omega = np.full(3, 0.05)
    omega[axis] = 5.0
    w = world(world={"gravity": [0, 0, 0]}, material={"stiffness": 1e3},
              collisions={"particles": False},
              bodies=[{"box": BOX, "position": [0, 0, 0], "density": 500, "angular_velocity": omega.tolist()}])
    moments = np.linalg.eigvalsh(w.body_state()["inertia"][0])
    assert moments[0] < moments[1] < moments[2]
    L0 = w.body_angular_momentum()[0]
    E0 = w.stats()["body_kinetic_energy"]
    signs = []
    for _ in range(100):  # 10 s
        w.step(100)
        signs.append(np.sign(body_frame_omega(w)[0][axis]))
    L = w.body_angular_momentum()[0]
    E = w.stats()["body_kinetic_energy"]
    assert np.linalg.norm(L - L0) <= 1e-4 * np.linalg.norm(L0)
    assert abs(E - E0) <= 1e-3 * E0
    assert (min(signs) < 0) == flips, signs


def test_the_tumbling_body_rotates_its_spheres_with_it(world):
    """The spheres sit where the body's pose puts its offsets (placed from the body state)."""
    w = world(world={"gravity": [0, 0, 0]}, material={"stiffness": 1e3}, collisions={"particles": False},
              bodies=[{"box": BOX, "position": [0.1, 0.2, 0.3], "density": 500,
                       "angular_velocity": [1.0, 2.0, 3.0], "velocity": [0.1, 0, 0]}])
    offsets = w.scene.bodies.shapes[0].sphere_offsets
    w.step(250)
    b = w.body_state()
    expected = b["position"][0] + Q.rotate(b["orientation"][0], offsets)
    np.testing.assert_allclose(w.body_spheres()["position"], expected, atol=1e-5)


# ---- friction on an incline ----------------------------------------------------------------------
def incline(world, theta_deg: float, mu: float = 0.3, own_mu: float | None = None):
    th = math.radians(theta_deg)
    n = np.array([math.sin(th), 0.0, math.cos(th)])  # the plane's normal
    down = np.array([math.cos(th), 0.0, -math.sin(th)])  # downhill, along the plane
    w = world(world={"dt": 5e-4}, material={"stiffness": 1e4, "friction": mu, "restitution": 0.3},
              collisions={"particles": False}, planes=[{"normal": n.tolist()}],
              bodies=[{"box": BOX, "position": (n * 0.0199).tolist(), "density": 500,
                       "orientation": [0.0, math.sin(th / 2), 0.0, math.cos(th / 2)],
                       **({"material": {"friction": own_mu}} if own_mu is not None else {})}])
    w.step(400)  # settle onto the plane (0.2 s)
    t0, s0 = w.time, w.body_state()["position"][0] @ down
    ts, ss = [], []
    for _ in range(10):
        w.step(200)
        ts.append(w.time - t0)
        ss.append(w.body_state()["position"][0] @ down - s0)
    return np.array(ts), np.array(ss)


def test_a_box_slides_down_an_incline_at_g_sin_minus_mu_cos(world):
    t, s = incline(world, 30.0)
    a = 2.0 * np.polyfit(t, s, 2)[0]
    th = math.radians(30.0)
    expected = 9.81 * (math.sin(th) - 0.3 * math.cos(th))
    assert a == pytest.approx(expected, rel=0.02)


def test_a_box_below_the_friction_angle_stays_put(world):
    _, s = incline(world, 10.0)  # tan 10 deg = 0.18 < 0.3
    assert np.abs(s).max() < 1e-3


def test_a_body_s_own_friction_holds_it_where_the_scene_s_would_let_it_slide(world):
    th = math.radians(20.0)  # tan 20 deg = 0.36: between the two coefficients
    _, held = incline(world, 20.0, mu=0.3, own_mu=0.6)
    assert np.abs(held).max() < 1e-3
    t, s = incline(world, 20.0, mu=0.6, own_mu=0.3)
    assert 2.0 * np.polyfit(t, s, 2)[0] == pytest.approx(9.81 * (math.sin(th) - 0.3 * math.cos(th)), rel=0.02)


# ---- a body of one sphere is a particle ----------------------------------------------------------
def test_a_one_sphere_body_moves_exactly_like_a_loose_particle(world):
    """Bounce, then slide to rolling at 5/7 v0: the same trajectory to round-off."""
    r, m = 0.02, 0.05
    common = dict(world={"dt": 2e-4, "precision": "float64"},
                  material={"stiffness": 2e4, "friction": 0.3, "restitution": 0.5},
                  planes=[{"normal": [0, 0, 1]}])
    start = {"position": [0.0, 0.0, 0.1], "velocity": [1.0, 0.0, 0.0]}
    loose = world(**common, particles=[{**start, "radius": r, "mass": m}])
    body = world(**common, particles=[], bodies=[{
        "spheres": {"centers": [[0, 0, 0]], "radii": [r]}, **start, "mass": m,
        "inertia": [0.4 * m * r * r] * 3}])
    for _ in range(15):  # 0.6 s: the drop, bounces, sliding and rolling
        loose.step(200)
        body.step(200)
        a, b = loose.state(), body.body_state()
        np.testing.assert_allclose(b["position"][0], a["position"][0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(b["velocity"][0], a["velocity"][0], rtol=0, atol=1e-8)
        np.testing.assert_allclose(b["angular_velocity"][0], a["angular_velocity"][0], rtol=0, atol=1e-6)
    vx = body.body_state()["velocity"][0][0]
    assert vx == pytest.approx(5.0 / 7.0, rel=0.01)  # rolling: and so is the particle, above


# ---- resting and stacking ------------------------------------------------------------------------
def floor_world(world, bodies, **extra):
    return world(world={"dt": 5e-4}, material={"stiffness": 1e4, "friction": 0.5, "restitution": 0.3},
                 collisions={"particles": True}, planes=[{"normal": [0, 0, 1]}], particles=[],
                 bodies=bodies, **extra)


def test_a_box_dropped_flat_comes_to_rest_and_stays(world):
    w = floor_world(world, [{"box": BOX, "position": [0, 0, 0.07], "density": 500}])
    w.step(4000)  # 2 s
    b = w.body_state()
    assert np.linalg.norm(b["velocity"][0]) < 1e-3
    assert np.linalg.norm(b["angular_velocity"][0]) < 1e-2
    x0 = b["position"][0].copy()
    for _ in range(6):  # 3 s more: no drift, no spin-up
        w.step(1000)
        b = w.body_state()
        assert np.linalg.norm(b["angular_velocity"][0]) < 1e-2
    assert np.linalg.norm(b["position"][0] - x0) < 2e-4
    assert b["position"][0][2] == pytest.approx(0.02, abs=1e-3)  # on its 4 cm face


def test_a_stack_of_three_boxes_stands(world):
    h = 0.04
    bodies = [{"box": BOX, "position": [0.0, 0.0, h / 2 + k * h], "density": 500} for k in range(3)]
    w = floor_world(world, bodies)
    w.step(200)  # let the springs take the weight (0.1 s)
    top0 = w.body_state()["position"][2].copy()
    w.step(10000)  # 5 s
    top = w.body_state()["position"][2]
    assert np.linalg.norm(top - top0) < 2e-3
    assert top[2] > 2 * h  # still on top of the other two


# ---- momentum ------------------------------------------------------------------------------------
@pytest.mark.parametrize("mu", [0.0, 0.4])
def test_bodies_and_particles_colliding_conserve_momentum(world, mu):
    rng = np.random.default_rng(3)
    lattice = np.stack(np.meshgrid(*[np.linspace(-0.04, 0.04, 4)] * 3), -1).reshape(-1, 3)  # no overlaps
    particles = [{"position": p.tolist(), "radius": 0.01, "velocity": v.tolist()}
                 for p, v in zip(lattice, rng.normal(0, 0.5, (len(lattice), 3)))]
    w = world(world={"gravity": [0, 0, 0], "precision": "float64", "dt": 2e-4},
              material={"stiffness": 1e4, "friction": mu, "restitution": 0.5},
              particles=particles,
              bodies=[{"box": BOX, "position": [-0.15, 0, 0], "velocity": [1.5, 0, 0],
                       "angular_velocity": [0, 0, 4.0], "density": 800},
                      {"cylinder": {"radius": 0.03, "length": 0.05, "sphere_radius": 0.01},
                       "position": [0.15, 0.01, 0], "velocity": [-1.5, 0, 0], "density": 800}])

    def totals():
        s, b = w.state(), w.body_state()
        m, v, x = s["mass"][:, None], s["velocity"], s["position"]
        inertia = 0.4 * s["mass"] * s["radius"] ** 2
        p = (m * v).sum(0) + (b["mass"][:, None] * b["velocity"]).sum(0)
        L = (np.cross(x, m * v).sum(0) + (inertia[:, None] * s["angular_velocity"]).sum(0)
             + np.cross(b["position"], b["mass"][:, None] * b["velocity"]).sum(0)
             + w.body_angular_momentum().sum(0))
        return p, L
    p0, L0 = totals()
    contacts = 0
    for _ in range(20):  # 0.2 s: the bodies run into the cloud and each other
        w.step(50)
        contacts = max(contacts, w.stats()["contacts"])
    p, L = totals()
    assert contacts > 0
    scale = float(np.sum(w.body_state()["mass"])) * 1.5
    assert np.linalg.norm(p - p0) <= 1e-12 * scale
    assert np.linalg.norm(L - L0) <= 1e-5 * np.linalg.norm(L0)


# ---- contact sets --------------------------------------------------------------------------------
def brute_force_pairs(x, r, body):
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    touching = d < r[:, None] + r[None]
    same = (body[:, None] == body[None]) & (body[:, None] >= 0)
    i, j = np.nonzero(np.triu(touching & ~same, 1))
    return set(zip(i.tolist(), j.tolist())), int(np.triu(touching & same, 1).sum())


@pytest.mark.parametrize("neighbours", ["verlet_list", "slots"])
def test_body_spheres_find_exactly_the_brute_force_contacts(world, neighbours):
    rng = np.random.default_rng(11)
    particles = [{"position": p.tolist(), "radius": float(r)}
                 for p, r in zip(rng.uniform(-0.08, 0.08, (120, 3)), rng.uniform(0.006, 0.012, 120))]
    w = world(world={"gravity": [0, 0, 0], "neighbours": neighbours}, material={"stiffness": 1e3},
              particles=particles,
              bodies=[{"box": {"size": [0.1, 0.05, 0.05], "sphere_radius": 0.011}, "count": 4,
                       "orientation": "random", "random": {"lower": [-0.06] * 3, "upper": [0.06] * 3}},
                      {"cylinder": {"radius": 0.03, "length": 0.06, "sphere_radius": 0.01},
                       "position": [0.02, -0.01, 0.0]}])
    for k in range(3):  # at load, and after moving (released from their overlaps, they part)
        s, b = w.state(), w.body_spheres()
        x = np.concatenate([s["position"], b["position"]]).astype(np.float64)
        r = np.concatenate([s["radius"], b["radius"]])
        body = np.concatenate([np.full(w.count, -1), b["body"]])
        expected, same_body = brute_force_pairs(x, r, body)
        assert same_body > 0  # the lattice's own spheres overlap: the exclusion is exercised
        assert any(i >= w.count for i, _ in expected) or k > 0  # body spheres touch others at load
        found = w.contact_pairs()
        if w.stats()["dropped_particles"]:
            assert neighbours == "slots" and k > 0  # a grain flew out of its fixed domain: dropped by design
            break
        assert found == expected
        w.step(20)


# ---- what the World says about bodies ------------------------------------------------------------
def test_stages_show_the_body_passes_only_when_there_are_bodies(world):
    w = floor_world(world, [{"box": BOX, "position": [0, 0, 0.05]}])
    assert w.stages[-2:] == ["integrate_bodies", "place_body_spheres"]
    assert "bodies" in w.stages[-3]  # the step kernel, just before them
    plain = world(particles=[{"position": [0, 0, 0.1], "radius": 0.01}], planes=[{"normal": [0, 0, 1]}])
    assert not any("bod" in s for s in plain.stages)
    assert plain.body_state()["position"].shape == (0, 3)


def test_the_impulse_solver_refuses_bodies_with_the_reason(world):
    with pytest.raises(SceneError, match="bodies: rigid bodies need world.solver: dem"):
        world(world={"solver": "impulse"}, particles=[], bodies=[{"box": BOX, "position": [0, 0, 0.1]}])


def test_teleporting_and_setting_velocities(world):
    w = floor_world(world, [{"box": BOX, "position": [0, 0, 0.05]}, {"box": BOX, "position": [0.3, 0, 0.05]}])
    q = [0.0, 0.0, math.sin(0.3), math.cos(0.3)]
    w.set_body_pose(1, [0.3, 0.1, 0.2], q)
    w.set_body_velocity(1, [0.0, 0.0, 1.0], [0.0, 0.0, 2.0])
    b = w.body_state()
    np.testing.assert_allclose(b["position"][1], [0.3, 0.1, 0.2], atol=1e-6)
    np.testing.assert_allclose(b["orientation"][1], q, atol=1e-6)
    np.testing.assert_allclose(b["angular_velocity"][1], [0, 0, 2.0], atol=1e-6)
    w.step(10)
    assert w.body_state()["velocity"][1][2] == pytest.approx(1.0 - 9.81 * w.time, abs=1e-4)
    for bad, exc in ((2, IndexError), (True, IndexError)):
        with pytest.raises(exc):
            w.set_body_pose(bad, [0, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        w.set_body_velocity(0, [math.nan, 0, 0])
    with pytest.raises(ValueError, match="quaternion"):
        w.set_body_pose(0, [0, 0, 0.1], [0, 0, 0, 0])
    ke = w.stats()
    assert ke["bodies"] == 2 and ke["body_kinetic_energy"] > 0


def test_the_control_ball_pushes_a_body(world):
    w = world(world={"dt": 5e-4}, material={"stiffness": 1e4, "friction": 0.3, "restitution": 0.3},
              planes=[{"normal": [0, 0, 1]}], particles=[],
              bodies=[{"box": BOX, "position": [0.0, 0.0, 0.02], "density": 500}],
              control_sphere={"position": [-0.15, 0.0, 0.03], "radius": 0.03})
    w.set_control_sphere([-0.15, 0.0, 0.03], [0.5, 0.0, 0.0])
    w.step(600)  # 0.3 s: the ball reaches the box at ~0.14 s and pushes it along
    b = w.body_state()
    assert b["position"][0][0] > 0.01
    assert b["velocity"][0][0] > 0.1


def test_the_shipped_bodies_scene_drops_its_bodies_into_the_bed(make_world):
    w = make_world(REPO / "config" / "bodies.yaml")
    assert (w.count, w.body_count) == (2560, 28)
    w.step(600)  # 0.3 s
    b = w.body_state()
    assert np.all(np.isfinite(b["position"]))
    assert np.abs(b["position"][:, :2]).max() < 0.3  # inside the walls
    assert b["position"][:, 2].min() > 0.0
