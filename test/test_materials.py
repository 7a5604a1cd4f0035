"""Named materials and material pairs: what the scene file accepts and refuses, and what contacts
between two materials do (Hertz with the series moduli, a pair's own restitution and friction,
one material through the table stepping as without it). CPU, float64."""
import dataclasses
import math

import numpy as np
import pytest

from impetus_ros.bench.validation import chung_ooi as co
from impetus_ros.bench.validation.impacts import build, hertz, normal_history, record, sphere, step_plan
from impetus_ros.physics.material_table import combine
from impetus_ros.physics.scene import SceneError, load_scene


def hertz_scene(default: co.Material, other: co.Material, particles: list, dt: float, substeps: int,
                restitution: float = 1.0, pairs=None) -> dict:
    def mat(m):
        return {"model": "hertz_mindlin", "youngs_modulus": m.E, "poisson_ratio": m.nu,
                "restitution": restitution, "friction": 0.0, "density": m.rho}
    return {"world": {"dt": dt, "gravity": [0.0, 0.0, 0.0], "substeps": substeps,
                      "precision": "float64", "device": "cpu"},
            "material": mat(default), "materials": {"other": mat(other)},
            "material_pairs": pairs or [], "particles": particles}


def series_e_star(a: co.Material, b: co.Material) -> float:
    return 1.0 / ((1.0 - a.nu ** 2) / a.E + (1.0 - b.nu ** 2) / b.E)


def test_a_glass_sphere_meets_a_steel_one_as_hertz_says_with_the_series_moduli():
    """Glass (the default material) and steel (named) spheres, 5 mm, head on at 2 x 5 m/s:
    duration, deepest overlap and peak force within 2% of Hertz with 1/E* = sum (1 - nu^2)/E and
    m* of the two masses (glass's own E* would make it last 22% longer)."""
    glass, steel, radius, speed = co.GLASS, co.STEEL, 0.005, 5.0
    m1, m2 = glass.mass(radius), steel.mass(radius)
    m_eff = m1 * m2 / (m1 + m2)
    th = hertz(m_eff, radius / 2, series_e_star(glass, steel), 2 * speed)
    dt, sub = step_plan(th["t_c"] / 200)
    gap = 4.0 * speed * dt
    parts = [sphere((-radius - gap / 2, 0, 0), (speed, 0, 0), radius),
             dict(sphere((radius + gap / 2, 0, 0), (-speed, 0, 0), radius), material="other")]
    w = build(hertz_scene(glass, steel, parts, dt, sub))
    assert w.model.mass[1] == pytest.approx(m2, rel=1e-12)  # the named material's density
    run = record(w, math.ceil(1.3 * th["t_c"] / w.dt) + 4, 0.0)
    x, v = run.history["position"], run.history["velocity"]
    delta = 2 * radius - (x[:, 1, 0] - x[:, 0, 0])
    force = np.append(-m1 * np.diff(v[:, 0, 0]) / w.dt, 0.0)
    got = normal_history(delta, force, run.history["t"])
    for key in ("t_c", "delta_max", "f_max"):
        assert got[key] == pytest.approx(th[key], rel=0.02), key
    own = hertz(m_eff, radius / 2, glass.e_star(wall=False), 2 * speed)
    assert own["t_c"] > 1.2 * got["t_c"]


def pair_bounce(make_world, e_default: float, e_other: float, pairs=None, set_default=None) -> float:
    """Restitution measured between a default-material and an 'other' sphere (linear law)."""
    mat = {"stiffness": 1.0e5, "friction": 0.0, "density": 1000.0}
    parts = [{"position": [-0.0101, 0, 0], "velocity": [0.5, 0, 0], "radius": 0.01},
             {"position": [0.0101, 0, 0], "velocity": [-0.5, 0, 0], "radius": 0.01, "material": "other"}]
    w = make_world({"world": {"dt": 2e-6, "gravity": [0, 0, 0], "precision": "float64", "device": "cpu"},
                          "material": dict(mat, restitution=e_default),
                          "materials": {"other": dict(mat, restitution=e_other)},
                          "material_pairs": pairs or [], "particles": parts})
    if set_default is not None:
        w.set_material(restitution=set_default)
    w.step(1500)
    v = w.velocities()
    return float((v[1, 0] - v[0, 0]) / 1.0)


def test_a_pair_bounces_with_the_mean_restitution_or_its_own(make_world):
    assert pair_bounce(make_world, 0.9, 0.5) == pytest.approx(0.7, abs=2e-3)
    pairs = [{"materials": ["default", "other"], "restitution": 0.3}]
    assert pair_bounce(make_world, 0.9, 0.5, pairs) == pytest.approx(0.3, abs=2e-3)
    # the node's restitution acts on the default material: the mean follows, the pair's own stays
    assert pair_bounce(make_world, 0.9, 0.5, set_default=0.1) == pytest.approx(0.3, abs=2e-3)
    assert pair_bounce(make_world, 0.9, 0.5, pairs, set_default=0.1) == pytest.approx(0.3, abs=2e-3)


def slide(make_world, pairs, collider_material="ice") -> float:
    """A 'rubber' sphere launched sliding (no spin) at 1 m/s along a box of 'ice': its speed
    after 0.2 s (a sliding sphere slows at mu g until it rolls at 5/7 of its speed)."""
    mat = {"stiffness": 1.0e5, "restitution": 0.3, "density": 1000.0}
    s = {"world": {"dt": 1e-4, "precision": "float64", "device": "cpu"},
         "material": dict(mat, friction=0.5),
         "materials": {"rubber": dict(mat, friction=0.2), "ice": dict(mat, friction=0.02)},
         "material_pairs": pairs,
         "colliders": [{"name": "floor", "shape": {"box": {"size": [4, 4, 0.2]}}, "position": [0, 0, -0.1],
                        "material": collider_material}],
         "particles": [{"position": [0, 0, 0.00999], "velocity": [1.0, 0, 0], "radius": 0.01,
                        "material": "rubber"}]}
    w = make_world(s)
    w.step(2000)
    return float(w.velocities()[0, 0])


def test_a_sphere_slides_with_its_pair_friction(make_world):
    g = 9.81
    pairs = [{"materials": ["rubber", "ice"], "friction": 0.05}]
    assert slide(make_world, pairs) == pytest.approx(1 - 0.05 * g * 0.2, rel=0.01)
    assert slide(make_world, []) == pytest.approx(1 - 0.11 * g * 0.2, rel=0.01)  # the mean of 0.2 and 0.02
    # a collider without a material is rigid and takes the sphere's: at rubber's 0.2 it rolls by 0.15 s
    assert slide(make_world, [], collider_material=None) == pytest.approx(5 / 7, rel=0.01)


def pile(make_world, materials: bool, hertz_law: bool) -> np.ndarray:
    law = ({"model": "hertz_mindlin", "youngs_modulus": 1e6, "poisson_ratio": 0.3} if hertz_law
           else {"stiffness": 2e3, "tangential_stiffness_ratio": 0.5})
    mat = dict(law, restitution=0.4, friction=0.5, rolling_friction=0.1, density=1000.0)
    block = {"lower": [-0.03, -0.03, 0.0], "upper": [0.03, 0.03, 0.05], "radius": 0.005, "jitter": 0.3}
    s = {"world": {"dt": 2e-4, "precision": "float64", "device": "cpu", "seed": 3,
                   "max_separation_speed": 1.0},
         "material": mat, "planes": [{"normal": [0, 0, 1]}],
         "particles": [{"block": block}]}
    scene = load_scene(s)
    if materials:  # every other particle of a named copy of the material
        scene = load_scene(dict(s, materials={"same": dict(mat)}))
        scene = dataclasses.replace(scene, particle_material=(np.arange(scene.count) % 2).astype(np.int32))
    w = make_world(scene)
    w.step(300)
    return w.positions()


@pytest.mark.parametrize("hertz_law", [False, True], ids=["linear", "hertz_mindlin"])
def test_one_material_through_the_table_steps_as_without_it(make_world, hertz_law):
    """Every other grain of a pile in a named copy of the default material: the table's laws are the scene's
    (friction, rolling, the pair and wall moduli), so the pile falls and settles the same."""
    a, b = pile(make_world, False, hertz_law), pile(make_world, True, hertz_law)
    assert len(a) == len(b) and np.ptp(a[:, 2]) > 0.02
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)


def test_grains_keep_their_material_when_the_cell_order_moves_them(make_world):
    """Grains listed in random order (the first step sorts their slots) dropped 4 cm onto a
    floor, every other one 'bouncy' (e 0.9) or of the default (e 0.1): each leaves the floor as
    in a scene all of its own material."""
    rng = np.random.default_rng(5)
    n = 64
    x = np.c_[rng.permutation(np.indices((8, 8)).reshape(2, -1).T) * 0.05, np.full(n, 0.05)]
    mat = {"stiffness": 1e4, "friction": 0.0, "density": 1000.0}
    base = load_scene({"world": {"dt": 1e-4, "precision": "float64"}, "material": dict(mat, restitution=0.1),
                       "materials": {"bouncy": dict(mat, restitution=0.9)},
                       "planes": [{"normal": [0, 0, 1]}], "particles": []}).with_particles(x, 0.01)
    bouncy = np.arange(n) % 2 == 1
    w = make_world(dataclasses.replace(base, particle_material=bouncy.astype(np.int32)))
    w.step(1000)  # falls 0.09 s, bounces within 3 ms, rises
    assert not np.array_equal(w.storage_order, np.arange(n))
    vz = w.velocities()[:, 2]
    for e, group in ((0.1, ~bouncy), (0.9, bouncy)):
        alone = make_world(dataclasses.replace(base, restitution=e))
        alone.step(1000)
        np.testing.assert_allclose(vz[group], alone.velocities()[group, 2], rtol=0, atol=1e-9)
    assert vz[bouncy].min() > 0.5 > 0.1 > vz[~bouncy].max()


def test_combining_a_material_with_itself_gives_it_back():
    m = load_scene({"material": {"model": "hertz_mindlin", "youngs_modulus": 3e7, "poisson_ratio": 0.25,
                                 "restitution": 0.6, "friction": 0.4, "rolling_friction": 0.05},
                    "particles": []}).material(0)
    same, wall = combine(m, m), combine(m, None)
    assert same.e_star == pytest.approx(3e7 / (2 * (1 - 0.25 ** 2)), rel=1e-14)
    assert same.g_star == pytest.approx(3e7 / (2 * 1.25) / (2 * 1.75), rel=1e-14)
    assert wall.e_star == pytest.approx(2 * same.e_star, rel=1e-14) and wall.g_star == pytest.approx(2 * same.g_star)
    assert (same.e, same.mu, same.mu_roll, same.k) == (0.6, 0.4, 0.05, m.stiffness)
    assert same.kt_ratio == pytest.approx(m.tangential_stiffness_ratio, rel=1e-14)


def test_named_materials_inherit_what_they_leave_out_and_items_pick_them():
    s = load_scene({
        "material": {"restitution": 0.4, "friction": 0.6, "stiffness": 3e4, "density": 2000.0},
        "materials": {"steel": {"friction": 0.2, "density": 7800.0}},
        "material_pairs": [{"materials": ["steel", "default"], "friction": 0.1}],
        "particles": [{"position": [0, 0, 0], "radius": 0.01},
                      {"block": {"lower": [0, 0, 0.1], "upper": [0.04, 0.02, 0.12], "radius": 0.01,
                                 "material": "steel"}}],
        "bodies": [{"box": {"size": [0.04, 0.04, 0.04], "sphere_radius": 0.01}, "position": [0, 0, 1],
                    "material": "steel"}],
        "colliders": [{"name": "plate", "shape": {"box": {"size": [1, 1, 0.1]}}, "position": [0, 0, -1],
                       "material": "steel"},
                      {"name": "wall", "shape": {"sphere": {"radius": 0.1}}, "position": [2, 0, 0],
                       "material": {"friction": 0.3}}]})
    steel = s.material(1)
    assert (steel.name, steel.restitution, steel.friction, steel.stiffness) == ("steel", 0.4, 0.2, 3e4)
    assert s.particle_material.tolist() == [0, 1, 1] and s.bodies.material.tolist() == [1]
    assert s.mass[1] == pytest.approx(7800.0 * 4 / 3 * math.pi * 1e-6)
    assert s.bodies.shapes[0].mass == pytest.approx(7800.0 * 0.04 ** 3)
    assert [c.material for c in s.colliders] == [1, -1] and s.colliders[1].friction == 0.3
    rule = s.material_pairs[0]
    assert (rule.a, rule.b, rule.friction) == (0, 1, 0.1) and math.isnan(rule.restitution)


BASE = {"particles": [{"position": [0, 0, 0], "radius": 0.01}]}


@pytest.mark.parametrize("extra,match", [
    ({"materials": {"steel": {"youngs_modulus": 2e11}}},
     r"^materials\.steel\.youngs_modulus: is a hertz_mindlin key, but its model is the default material's, linear"),
    ({"material": {"model": "hertz_mindlin"}, "materials": {"steel": {"model": "linear"}}},
     r"^materials\.steel\.model: is linear, but material\.model is hertz_mindlin: every material"),
    ({"materials": {"steel": {"model": "linear", "poisson_ratio": 0.3}}},
     r"^materials\.steel\.poisson_ratio: is a hertz_mindlin key, but materials\.steel\.model is linear"),
    ({"material": {"model": "hertz_mindlin"}, "materials": {"steel": {"stiffness": 5e4}}},
     r"^materials\.steel\.stiffness: is a linear key, but its model is the default material's, hertz_mindlin"),
    ({"materials": {"default": {}}}, r"^materials\.default: 'default' is the name of material:"),
    ({"materials": {"9lives": {}}}, r"^materials: a material name must be a word"),
    ({"materials": [{"friction": 1}]}, r"^materials: must be a mapping of names to materials, got list"),
    ({"materials": {"steel": {"friction": -1}}}, r"^materials\.steel\.friction: must be >= 0"),
    ({"materials": {"steel": {"colour": "grey"}}}, r"^materials\.steel\.colour: unknown key"),
    ({"particles": [{"position": [0, 0, 0], "radius": 0.01, "material": "steel"}]},
     r"^particles\[0\]\.material: no material named 'steel' \(this scene has: default\)"),
    ({"particles": [{"block": {"lower": [0, 0, 0], "upper": [1, 1, 1], "radius": 0.1, "material": 3}}]},
     r"^particles\[0\]\.block\.material: must be the name of a material, got 3"),
    ({"materials": {"steel": {}}, "material_pairs": [{"materials": ["steel", "gold"], "friction": 0.1}]},
     r"^material_pairs\[0\]\.materials\[1\]: no material named 'gold'"),
    ({"materials": {"steel": {}}, "material_pairs": [{"materials": ["steel"], "friction": 0.1}]},
     r"^material_pairs\[0\]\.materials: must be a list of two material names"),
    ({"materials": {"steel": {}}, "material_pairs": [{"materials": ["steel", "default"]}]},
     r"^material_pairs\[0\]: says nothing about the pair"),
    ({"materials": {"steel": {}}, "material_pairs": [{"materials": ["steel", "default"], "friction": 0.1},
                                                     {"materials": ["default", "steel"], "restitution": 0.2}]},
     r"^material_pairs\[1\]\.materials: the pair default, steel is already given by material_pairs\[0\]"),
    ({"materials": {"steel": {}}, "material_pairs": [{"materials": ["steel", "steel"], "stiffness": 5}]},
     r"^material_pairs\[0\]\.stiffness: unknown key"),
    ({"colliders": [{"name": "c", "shape": {"sphere": {"radius": 0.1}}, "position": [1, 0, 0],
                     "material": "glass"}]}, r"^colliders\[0\]\.material: no material named 'glass'"),
    ({"bodies": [{"box": {"size": [0.04, 0.04, 0.04], "sphere_radius": 0.01}, "position": [0, 0, 1],
                  "material": "glass"}]},
     r"^bodies\[0\]\.material: no material named 'glass'"),
])
def test_bad_materials_name_the_key_and_the_reason(extra, match):
    with pytest.raises(SceneError, match=match):
        load_scene({**BASE, **extra})


def test_a_colliders_own_rolling_friction_stays_through_the_nodes_parameters_and_a_saved_world(tmp_path):
    from impetus_ros.physics import World
    raw = {"world": {"device": "cpu", "dt": 1e-4}, "material": {"rolling_friction": 0.05},
           "particles": [{"position": [0.0, 0.0, 0.0105], "radius": 0.01}],
           "colliders": [{"name": "floor", "shape": {"box": {"size": [0.1, 0.1, 0.02]}}, "position": [0, 0, -0.01],
                          "material": {"rolling_friction": 0.7}}]}
    w = World.from_scene(raw, device="cpu")
    w.set_material(restitution=0.3, friction=0.2)
    floor = w.settings.contact_materials()[-1]
    assert (floor.e, floor.mu, floor.mu_roll) == pytest.approx((0.3, 0.2, 0.7))
    w.step(3)
    saved = World.from_state(w.save_state(tmp_path / "w.npz"), device="cpu")
    assert saved.settings.contact_materials()[-1].mu_roll == pytest.approx(0.7)
    w.step(3)
    saved.step(3)
    np.testing.assert_array_equal(saved.positions(), w.positions())
    np.testing.assert_array_equal(saved.state()["angular_velocity"], w.state()["angular_velocity"])
