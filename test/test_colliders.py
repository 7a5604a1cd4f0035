"""Colliders tested against mechanics: a mesh cube against the analytic box (rebound and contact
set on faces, edges and corners), a concave bowl that holds grains, a particle pushed out of a
closed mesh, a spinning paddle's surface speed, the weight of a pile on its support, drag, and a
100 m/s sweep that lets nothing through."""
import math
from pathlib import Path

import numpy as np
import pytest

from impetus_ros.physics import World

REPO = Path(__file__).resolve().parents[1]
CUBE_MESH = str(REPO / "test" / "data" / "cube_mesh.stl")  # a 10 cm cube about its centre
H = 0.05  # its half edge
R = 0.01


@pytest.fixture
def world(make_world):
    """world(world={...}, **scene parts) -> a World on the test device, dt 1e-4 unless given."""
    def build(**parts) -> World:
        w = parts.pop("world", {})
        return make_world({"world": {"dt": 1e-4, **w}, **parts})
    return build


def cube(shape: str, **extra) -> dict:
    s = {"mesh": {"file": CUBE_MESH}} if shape == "mesh" else {"box": {"size": [2 * H] * 3}}
    return {"name": "cube", "shape": s, "position": [0, 0, 0], "mode": "static", **extra}


DIRECTIONS = {"face": [0, 0, 1], "edge": [1, 0, 1], "corner": [1, 1, 1]}


@pytest.mark.parametrize("where", list(DIRECTIONS))
def test_a_mesh_cube_rebounds_like_the_analytic_box(world, where):
    """Face, edge and corner impacts at 1 m/s, no gravity or friction: the rebound along the
    contact normal is the material's restitution for both shapes, and the two agree."""
    n = np.array(DIRECTIONS[where], dtype=float)
    n /= np.linalg.norm(n)
    corner = np.array(DIRECTIONS[where], dtype=float) * H  # the face centre, edge middle, corner
    start = corner + n * (R + 0.005)
    rebounds = {}
    for shape in ("box", "mesh"):
        w = world(world={"gravity": [0, 0, 0], "dt": 1e-5},  # 200 steps a contact: dt's error < 0.5%
                  material={"restitution": 0.5, "friction": 0.0, "stiffness": 1e4},
                  particles=[{"position": start.tolist(), "velocity": (-n).tolist(), "radius": R}],
                  colliders=[cube(shape)])
        w.step(4000)
        v = w.state()["velocity"][0].astype(float)
        rebounds[shape] = v
        assert float(v @ n) == pytest.approx(0.5, rel=0.01), (shape, v)
    np.testing.assert_allclose(rebounds["mesh"], rebounds["box"], atol=2e-3)


def test_the_mesh_and_the_box_touch_the_same_particles(world):
    """A shell of particles around the cube, some overlapping its faces, edges and corners and
    some just clear of them: after one step exactly the same particles were pushed."""
    rng = np.random.default_rng(5)
    dirs = rng.normal(size=(400, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    # points on the cube's surface (the ray from the centre), then out by a distance around R
    on_surface = dirs * (H / np.abs(dirs).max(axis=1))[:, None]
    normal_ish = on_surface / np.linalg.norm(on_surface, axis=1)[:, None]
    points = on_surface + normal_ish * rng.uniform(0.5 * R, 1.5 * R, (400, 1))
    moved = {}
    for shape in ("box", "mesh"):
        w = world(world={"gravity": [0, 0, 0]}, material={"friction": 0.0, "stiffness": 1e4},
                  collisions={"particles": False},
                  particles=[{"position": p.tolist(), "radius": R} for p in points], colliders=[cube(shape)])
        w.step(1)
        moved[shape] = np.linalg.norm(w.state()["velocity"], axis=1) > 0
    assert 50 < moved["box"].sum() < 350  # both kinds of particle are in the test
    np.testing.assert_array_equal(moved["mesh"], moved["box"])


def test_a_particle_inside_a_closed_mesh_is_pushed_out_through_the_nearest_face(world):
    w = world(world={"gravity": [0, 0, 0]}, material={"friction": 0.0, "stiffness": 1e4},
              particles=[{"position": [H - 0.3 * R, 0.01, -0.005], "radius": R}], colliders=[cube("mesh")])
    w.step(2000)
    x, v = w.state()["position"][0], w.state()["velocity"][0]
    assert x[0] > H + R * 0.99  # out through +x, the nearest face
    assert abs(v[1]) < 1e-3 * abs(v[0]) and abs(v[2]) < 1e-3 * abs(v[0])  # along its normal


def test_a_bowl_holds_the_grains_poured_into_it(world):
    """config/meshes/bowl.stl, static, no floor under it: grains dropped in stay in it."""
    grains = {"block": {"lower": [-0.03, -0.03, 0.06], "upper": [0.03, 0.03, 0.12], "radius": 0.006,
                        "spacing": 0.0125}}
    w = world(world={"dt": 5e-4}, material={"stiffness": 2e3, "friction": 0.4, "restitution": 0.3},
              particles=[grains],
              colliders=[{"name": "bowl", "shape": {"mesh": {"file": str(REPO / "config" / "meshes" / "bowl.stl")}},
                          "position": [0, 0, 0], "mode": "static"}])
    n = w.count
    w.step(2000)  # 1 s: poured, settled
    x = w.positions()
    inside = (np.hypot(x[:, 0], x[:, 1]) < 0.06) & (x[:, 2] > -0.01) & (x[:, 2] < 0.06)
    assert inside.sum() == n, (n, inside.sum(), x[~inside][:5])
    assert w.stats()["kinetic_energy"] < 1e-3


def test_a_spinning_paddle_moves_a_grain_with_its_surface(world):
    """A kinematic paddle turning at w about z sweeps a resting grain: while the grain rides on
    it (restitution 0), its speed along the paddle's normal is w r at the contact (within 5%)."""
    omega = 10.0
    w = world(world={"gravity": [0, 0, 0], "dt": 1e-4},
              material={"restitution": 0.0, "friction": 0.0, "stiffness": 1e4},
              particles=[{"position": [0.12, 0.03, 0.0], "radius": R}],
              colliders=[{"name": "paddle", "shape": {"box": {"size": [0.3, 0.01, 0.05]}},
                          "position": [0, 0, 0], "mode": "kinematic"}])
    w.set_collider_pose("paddle", [0, 0, 0], [0, 0, 0, 1], velocity=[0, 0, 0], angular_velocity=[0, 0, omega])
    checked = 0
    for _ in range(60):
        w.step(10)
        _, q = w.collider_pose("paddle")
        angle = 2 * math.atan2(q[2], q[3])
        normal = np.array([-math.sin(angle), math.cos(angle), 0.0])  # the paddle's +y face
        x, v = w.state()["position"][0].astype(float), w.state()["velocity"][0].astype(float)
        r = float(np.hypot(x[0], x[1]))
        gap = float(x @ normal) - 0.005 - R
        if gap < 0.0 and float(v @ normal) > 0.5 * omega * r:  # riding on the face after the hit
            assert float(v @ normal) == pytest.approx(omega * r, rel=0.05)
            checked += 1
    assert checked >= 5


def test_a_pile_on_a_static_box_weighs_on_it(world):
    """No floor: a pile rests on a plate collider inside four frictionless walls (they carry no
    weight), and the plate feels the pile's weight m g (within 1%). The plate's friction may hold
    what the walls push sideways (a frictional pile locks in tangential stress), but the pile is
    at rest: the colliders' forces and torques about its centre of mass balance its weight."""
    grains = {"block": {"lower": [-0.05, -0.05, 0.0], "upper": [0.05, 0.05, 0.08], "radius": R,
                        "spacing": 0.021, "jitter": 0.05}}
    slick = {"friction": 0.0}
    walls = [{"name": f"wall{i}", "shape": {"box": {"size": size}}, "position": pos, "mode": "static",
              "material": slick}
             for i, (size, pos) in enumerate([([0.02, 0.16, 0.12], [0.07, 0, 0.06]),
                                              ([0.02, 0.16, 0.12], [-0.07, 0, 0.06]),
                                              ([0.16, 0.02, 0.12], [0, 0.07, 0.06]),
                                              ([0.16, 0.02, 0.12], [0, -0.07, 0.06])])]
    w = world(world={"dt": 5e-4}, material={"stiffness": 2e4, "friction": 0.6, "restitution": 0.2},
              particles=[grains],
              colliders=[{"name": "plate", "shape": {"box": {"size": [0.3, 0.3, 0.02]}},
                          "position": [0.0, 0.0, -0.01], "mode": "static"}, *walls])
    w.step(3000)  # 1.5 s: settled
    names = ["plate"] + [c["name"] for c in walls]
    for name in names:
        w.collider_wrench(name)  # forget the pouring
    w.step(400)
    force, torque = w.collider_wrench("plate")
    mg = float(w.state()["mass"].sum()) * 9.81
    assert w.count == 48 and w.stats()["kinetic_energy"] < 1e-4 * mg
    assert force[2] == pytest.approx(-mg, rel=0.01)
    centre = w.positions().astype(float).mean(axis=0)  # equal grains: the centre of mass
    total_f, total_t = np.zeros(3), np.zeros(3)
    for name, origin in zip(names, [[0.0, 0.0, -0.01]] + [c["position"] for c in walls]):
        f, t = (force, torque) if name == "plate" else w.collider_wrench(name)  # torque about its origin
        total_f += f
        total_t += t - np.cross(centre - np.array(origin), f)
    np.testing.assert_allclose(total_f, [0.0, 0.0, -mg], atol=0.01 * mg)
    assert np.hypot(total_t[0], total_t[1]) < 0.01 * mg * 0.05  # vs weight x pile half-width


def test_a_sphere_dragged_through_grains_feels_drag(world):
    grains = {"block": {"lower": [-0.1, -0.06, 0.0], "upper": [0.1, 0.06, 0.05], "radius": R, "spacing": 0.021}}
    w = world(world={"dt": 5e-4}, material={"stiffness": 2e3, "friction": 0.4, "restitution": 0.3},
              particles=[grains], planes=[{"normal": [0, 0, 1]}],
              colliders=[{"name": "probe", "shape": {"sphere": {"radius": 0.02}}, "position": [-0.15, 0, 0.025],
                          "mode": "kinematic"}])
    w.step(400)  # settle
    w.set_collider_pose("probe", [-0.15, 0, 0.025], velocity=[0.3, 0, 0])
    w.collider_wrench("probe")
    w.step(1000)  # 0.5 s: 15 cm through the bed
    force, _ = w.collider_wrench("probe")
    assert force[0] < -0.05 * float(w.state()["mass"].sum()) * 9.81 / 10  # opposite its motion
    assert abs(force[1]) < abs(force[0])


def test_a_wall_swept_at_100_m_s_lets_no_grain_through(world):
    grains = {"block": {"lower": [-0.05, -0.05, 0.0], "upper": [0.05, 0.05, 0.04], "radius": R, "spacing": 0.021}}
    w = world(world={"dt": 1e-4, "gravity": [0, 0, 0]}, material={"stiffness": 2e3, "friction": 0.3},
              particles=[grains],
              colliders=[{"name": "wall", "shape": {"box": {"size": [0.01, 0.4, 0.4]}}, "position": [-0.2, 0, 0.02],
                          "mode": "kinematic"}])
    x0 = w.positions()[:, 0].copy()
    w.set_collider_pose("wall", [-0.2, 0, 0.02], velocity=[100.0, 0, 0])
    w.step(40)  # 4 ms: the wall travels 0.4 m, through the whole block
    assert w.substeps > 1  # the sweep's speed set the substeps
    wall_x = w.collider_pose("wall")[0][0]
    x = w.positions()[:, 0]
    assert wall_x > x0.max()
    # every centre ahead of the front face by the hard core (half a radius) at least, to float32
    assert np.all(x > wall_x + 0.005 + R * 0.5 - 1e-5), np.sort(x)[:5]


def test_a_collider_s_own_restitution_and_the_stages(world):
    w = world(world={"gravity": [0, 0, 0]}, material={"restitution": 0.3, "friction": 0.0, "stiffness": 1e4},
              particles=[{"position": [0, 0, H + R + 0.002], "velocity": [0, 0, -1.0], "radius": R}],
              colliders=[cube("box", material={"restitution": 0.9})])
    w.step(300)
    assert w.state()["velocity"][0][2] == pytest.approx(0.9, rel=0.02)
    assert w.stages == ["dem_step[box_colliders]"]
    kinds = world(particles=[{"position": [0, 0, 1], "radius": R}],
                  colliders=[{"name": "a", "shape": {"capsule": {"radius": 0.02, "length": 0.1}},
                              "position": [0, 0, 0]},
                             {"name": "b", "shape": {"cylinder": {"radius": 0.02, "length": 0.1}},
                              "position": [1, 0, 0]}])
    assert kinds.stages == ["dem_step[capsule_colliders+cylinder_colliders+friction]"]


@pytest.mark.parametrize("shape,expected", [
    ({"sphere": {"radius": 0.05}}, 0.05),
    ({"capsule": {"radius": 0.02, "length": 0.1}}, 0.07),   # cap centre 0.05 up, + radius
    ({"cylinder": {"radius": 0.03, "length": 0.1}}, 0.05),
    ({"box": {"size": [0.2, 0.2, 0.1]}}, 0.05),
])
def test_each_shape_s_top_is_where_its_geometry_says(world, shape, expected):
    """A grain resting on top of each shape under gravity: its centre at the surface + r
    (the spring's sag under its weight aside)."""
    w = world(world={"dt": 2e-4}, material={"stiffness": 1e4, "friction": 0.5, "restitution": 0.2},
              particles=[{"position": [0, 0, expected + R + 0.005], "radius": R}],
              colliders=[{"name": "s", "shape": shape, "position": [0, 0, 0]}])
    w.step(3000)
    sag = float(w.state()["mass"][0]) * 9.81 / 1e4
    assert w.state()["position"][0][2] == pytest.approx(expected + R - sag, abs=2e-4)


def test_the_control_sphere_is_the_collider_control_sphere(world):
    w = world(particles=[], control_sphere={"position": [0, 0, 1], "radius": 0.1})
    assert w.collider_names == ["control_sphere"]
    w.set_collider_pose("control_sphere", [0.5, 0, 1], velocity=[1.0, 0, 0])
    np.testing.assert_array_equal(w.ball_position, [0.5, 0, 1])
    w.step(100)
    assert w.ball_position[0] == pytest.approx(0.5 + 100 * w.dt)
    with pytest.raises(KeyError, match="no collider named 'nope'"):
        w.collider_wrench("nope")
    static = world(particles=[], colliders=[cube("box")])
    with pytest.raises(ValueError, match="static"):
        static.set_collider_pose("cube", [0, 0, 0])


def test_a_kinematic_collider_placed_in_a_bed_releases_it_like_a_static_one(world):
    """An overlap at load is released at max_separation_speed (10 m/s) whatever the collider's
    mode: the hard stop never pulls a particle out faster than the collider moves."""
    grains = {"block": {"lower": [-0.05, -0.05, 0.01], "upper": [0.05, 0.05, 0.06], "radius": R, "spacing": 0.021}}
    for mode in ("static", "kinematic"):
        w = world(world={"dt": 5e-4}, material={"stiffness": 2e3}, particles=[grains], planes=[{"normal": [0, 0, 1]}],
                  colliders=[{"name": "c", "shape": {"sphere": {"radius": 0.05}}, "position": [0, 0, 0.04],
                              "mode": mode}])
        top = 0.0
        for _ in range(10):
            w.step(5)
            top = max(top, float(np.linalg.norm(w.velocities(), axis=1).max()))
        assert 5.0 < top <= 1.2 * 10.0, (mode, top)


def test_grains_pinched_between_two_kinematic_plates_stay_bounded(world):
    grains = {"block": {"lower": [-0.03, -0.03, -0.03], "upper": [0.03, 0.03, 0.03], "radius": R, "spacing": 0.021}}
    plate = {"box": {"size": [0.3, 0.3, 0.02]}}
    w = world(world={"dt": 2e-4, "gravity": [0, 0, 0]}, material={"stiffness": 2e3}, particles=[grains],
              colliders=[{"name": "lo", "shape": plate, "position": [0, 0, -0.05], "mode": "kinematic"},
                         {"name": "hi", "shape": plate, "position": [0, 0, 0.05], "mode": "kinematic"}])
    w.set_collider_pose("lo", [0, 0, -0.05], velocity=[0, 0, 1.0])
    w.set_collider_pose("hi", [0, 0, 0.05], velocity=[0, 0, -1.0])
    top = 0.0
    for _ in range(20):  # 40 ms: the plates meet at 40 mm in, and overlap after
        w.step(10)
        top = max(top, float(np.linalg.norm(w.velocities(), axis=1).max()))
    assert np.isfinite(w.positions()).all()
    assert top < 20.0  # squeezed out sideways, not fired: 2 m/s of closing


def test_setters_take_numbers_only_and_scale_quaternions_before_normalising(world):
    w = world(particles=[], colliders=[{"name": "k", "shape": {"sphere": {"radius": 0.05}},
                                        "position": [0, 0, 1], "mode": "kinematic"}],
              bodies=[{"box": {"size": [0.06, 0.06, 0.06], "sphere_radius": 0.01}, "position": [1, 0, 1]}])
    for bad, match in (([True, False, True], r"position\[0\] must be a number"),
                       (["1", "2", "3"], r"position\[0\] must be a number"),
                       ([1.0, 2.0], "must be 3 numbers"), ({"x": 1}, "must be 3 numbers"),
                       ([10**400, 0, 0], "must be finite"), (np.array([10**400, 0, 0], dtype=object),
                                                               "must be finite")):
        with pytest.raises(ValueError, match=match):
            w.set_collider_pose("k", bad)
        with pytest.raises(ValueError, match=match):
            w.set_body_pose(0, bad)
    w.set_collider_pose("k", [0, 0, 1], [0, 0, 1e-300, 1e-300])  # a direction, however small
    np.testing.assert_allclose(w.collider_pose("k")[1], [0, 0, math.sqrt(0.5), math.sqrt(0.5)])
    w.set_body_pose(0, [1, 0, 1], [1e300, 1e300, 0, 0])
    np.testing.assert_allclose(np.abs(w.body_state()["orientation"][0]), [math.sqrt(0.5), math.sqrt(0.5), 0, 0],
                               atol=1e-6)


def test_the_wrench_while_paused_is_the_last_average(world):
    grains = {"block": {"lower": [-0.05, -0.05, 0.0], "upper": [0.05, 0.05, 0.03], "radius": R, "spacing": 0.021}}
    w = world(world={"dt": 5e-4}, material={"stiffness": 2e4}, particles=[grains],
              colliders=[{"name": "plate", "shape": {"box": {"size": [0.3, 0.3, 0.02]}}, "position": [0, 0, -0.01]}])
    w.step(400)
    f1, t1 = w.collider_wrench("plate")
    f2, t2 = w.collider_wrench("plate")  # no time in between
    assert f1[2] < 0
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(t1, t2)


def test_a_wrench_read_after_a_step_copies_nothing_and_adds_every_lane(world, monkeypatch):
    # the step call's one status copy brings the sums back (a sync per wrench read otherwise,
    # per collider, in the node's publish loop); they are the device lanes' sums
    grains = {"block": {"lower": [-0.05, -0.05, 0.0], "upper": [0.05, 0.05, 0.03], "radius": R, "spacing": 0.021}}
    w = world(world={"dt": 5e-4}, material={"stiffness": 2e4}, particles=[grains],
              colliders=[{"name": "plate", "shape": {"box": {"size": [0.3, 0.3, 0.02]}}, "position": [0, 0, -0.01]},
                         {"name": "lid", "shape": {"sphere": {"radius": 0.02}}, "position": [0, 0, 0.5]}])
    w.step(300)
    lanes = [a.numpy()[0] for a in (w.colliders.impulse_d, w.colliders.moment_d)]
    summed = [np.sum(x, axis=0) for x in lanes]
    for a in (w.colliders.impulse_d, w.colliders.moment_d):
        monkeypatch.setattr(a, "numpy", lambda: pytest.fail("a wrench read copied the sums"))
    f, t = w.collider_wrench("plate")
    span = w.time  # since the build
    np.testing.assert_allclose(f, summed[0] / span, rtol=1e-12)
    np.testing.assert_allclose(t, summed[1] / span, rtol=1e-12, atol=1e-15)
    assert f[2] < 0 and not np.any(w.collider_wrench("lid")[0])
    monkeypatch.undo()
    w.step(1)
    assert w.collider_wrench("plate")[0][2] < 0


def test_an_ascii_stl_that_is_not_utf8_loads(world, tmp_path):
    """trimesh decodes text meshes through charset_normalizer (a pinned requirement)."""
    import trimesh
    text = trimesh.creation.box(extents=[0.1, 0.1, 0.1]).export(file_type="stl_ascii")
    (tmp_path / "latin1.stl").write_bytes(text.replace("solid", "solid caf\xe9", 1).encode("latin-1"))
    w = world(particles=[], colliders=[{"name": "m", "shape": {"mesh": {"file": str(tmp_path / "latin1.stl")}},
                                        "position": [0, 0, 0]}])
    assert len(w.collider_specs[0].triangles) == 12 and w.collider_specs[0].closed


def test_the_status_kernels_wrench_sums_are_the_lanes_added_in_order(make_world):
    """The status kernel (a thread per collider) adds each collider's wrench lanes in lane order:
    the same bits as the host adding the lanes it reads back."""
    from test_collider_calls import FLOOR, TOOL, bed
    w = make_world(bed([FLOOR, TOOL, dict(TOOL, name="tool2", position=[0.03, 0.03, 0.03])], planes=False))
    w.set_collider_pose("tool", (0.06, 0.06, 0.04), velocity=(0.3, 0.0, -0.4), angular_velocity=(0.0, 0.0, 20.0))
    w.set_collider_pose("tool2", (0.03, 0.03, 0.03), velocity=(0.0, 0.2, -0.3), angular_velocity=(5.0, 0.0, 0.0))
    w.step(60)
    cols = w.model.colliders
    from_status = cols._sums.copy()
    cols.forget_sums()
    assert np.array_equal(from_status, cols._summed())
    assert np.all(np.abs(from_status[:, 0]).max(axis=1) > 0.0)  # every collider was pushed
