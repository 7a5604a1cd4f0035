"""The bodies: list of a scene file: validated into Bodies, with errors naming the key path."""
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from impetus_ros.physics import SceneError, limits, load_scene

DATA = Path(__file__).parent / "data"
BOX_MESH = DATA / "box_100x60x40mm_at_30_-10_20mm.stl"
BOX = {"size": [0.10, 0.06, 0.04], "sphere_radius": 0.01}


def scene(*bodies, **top):
    return {"world": {"device": "cpu"}, "bodies": list(bodies), **top}


def body(**keys):
    item = {"box": dict(BOX), "position": [0.0, 0.0, 0.2]}
    item.update(keys)
    return item


def box_inertia(m, a, b, c):
    return m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def test_the_documented_box_body_loads_with_the_solid_box_mass():
    s = load_scene(scene(body(orientation=[0.0, 0.0, 0.0, 1.0], velocity=[0.0, 0.0, 0.0],
                              angular_velocity=[0.0, 0.0, 0.0], density=500.0)))
    assert s.count == 0 and s.bodies.count == 1 and s.bodies.sphere_count == 30
    shape = s.bodies.shapes[0]
    assert shape.kind == "box" and shape.mass == pytest.approx(500.0 * 0.1 * 0.06 * 0.04, rel=1e-12)
    assert np.allclose(shape.inertia, box_inertia(shape.mass, 0.1, 0.06, 0.04), rtol=1e-12, atol=0)
    assert np.allclose(shape.shape_origin, 0.0) and np.allclose(shape.sphere_offsets.mean(axis=0), 0.0)
    assert shape.sphere_offsets.shape == (30, 3) and shape.sphere_radii.shape == (30,)
    assert np.array_equal(shape.params["size"], [0.1, 0.06, 0.04]) and shape.params["sphere_radius"] == 0.01
    b = s.bodies
    assert b.position.shape == (1, 3) and np.allclose(b.position, [[0, 0, 0.2]])
    assert b.orientation.shape == (1, 4) and b.velocity.shape == b.angular_velocity.shape == (1, 3)
    assert b.material.shape == (1,) and b.material[0] == 0  # the default material


def test_density_defaults_to_the_material_and_mass_scales_the_inertia():
    by_material = load_scene(scene(body(), material={"density": 800.0})).bodies.shapes[0]
    assert by_material.mass == pytest.approx(800.0 * 2.4e-4, rel=1e-12)
    by_mass = load_scene(scene(body(mass=0.12))).bodies.shapes[0]
    assert by_mass.mass == 0.12
    assert np.allclose(by_mass.inertia, box_inertia(0.12, 0.1, 0.06, 0.04), rtol=1e-12, atol=0)


def test_explicit_inertia_overrides_the_computed_one():
    diag = load_scene(scene(body(mass=2.0, inertia=[0.01, 0.02, 0.025]))).bodies.shapes[0]
    assert diag.mass == 2.0 and np.array_equal(diag.inertia, np.diag([0.01, 0.02, 0.025]))
    full = [[0.02, 0.001, 0.0], [0.001, 0.02, 0.0], [0.0, 0.0, 0.03]]
    shape = load_scene(scene(body(inertia=full))).bodies.shapes[0]
    assert np.array_equal(shape.inertia, full)
    assert shape.mass == pytest.approx(1000.0 * 2.4e-4)


def test_cylinder_sphere_cluster_and_mesh_bodies():
    cyl = load_scene(scene({"cylinder": {"radius": 0.05, "length": 0.1, "sphere_radius": 0.01},
                            "position": [0, 0, 1]})).bodies.shapes[0]
    V = math.pi * 0.05 ** 2 * 0.1
    assert cyl.kind == "cylinder" and cyl.mass == pytest.approx(1000 * V, rel=1e-12)
    assert cyl.params == {"radius": 0.05, "length": 0.1, "sphere_radius": 0.01}
    # a cluster: its modelling origin moves to the centre of mass (offsets are relative to it)
    cluster = load_scene(scene({"spheres": {"centers": [[0, 0, 0], [0.05, 0, 0]], "radii": [0.01, 0.02]},
                                "position": [0, 0, 1]})).bodies.shapes[0]
    com = 0.05 * 8 / 9  # volumes 1 : 8
    assert cluster.shape_origin == pytest.approx([-com, 0, 0], rel=0.01, abs=1e-9)
    assert np.allclose(cluster.sphere_offsets, np.array([[0, 0, 0], [0.05, 0, 0]]) + cluster.shape_origin)
    assert np.array_equal(cluster.sphere_radii, [0.01, 0.02])
    assert cluster.params["centers"].shape == (2, 3) and cluster.params["radii"].shape == (2,)
    one_radius = load_scene(scene({"spheres": {"centers": [[0, 0, 0], [0.05, 0, 0]], "radii": 0.01},
                                   "position": [0, 0, 1]})).bodies.shapes[0]
    assert np.array_equal(one_radius.sphere_radii, [0.01, 0.01])
    mesh = load_scene(scene({"mesh": {"file": str(BOX_MESH), "sphere_radius": 0.01}, "position": [0, 0, 1],
                             "density": 500.0})).bodies.shapes[0]
    assert mesh.kind == "mesh" and mesh.mass == pytest.approx(0.12, rel=1e-6)
    assert np.allclose(mesh.inertia, box_inertia(0.12, 0.1, 0.06, 0.04), rtol=1e-5, atol=1e-12)
    assert mesh.shape_origin == pytest.approx([-0.03, 0.01, -0.02], abs=1e-8)
    assert np.allclose(np.abs(mesh.sphere_offsets).max(axis=0) + 0.01, [0.05, 0.03, 0.02], atol=1e-8)
    assert mesh.params == {"file": str(BOX_MESH), "scale": 1.0, "sphere_radius": 0.01}


def test_mesh_files_are_found_beside_the_scene_file(tmp_path, monkeypatch):
    (tmp_path / "meshes").mkdir()
    shutil.copy(BOX_MESH, tmp_path / "meshes" / "part.stl")
    f = tmp_path / "scene.yaml"
    f.write_text("bodies:\n  - mesh: {file: meshes/part.stl, sphere_radius: 0.01, scale: 0.5}\n"
                 "    position: [0, 0, 1]\n")
    monkeypatch.chdir(DATA)  # not the scene's directory
    shape = load_scene(f).bodies.shapes[0]
    assert shape.params["file"] == str(tmp_path / "meshes" / "part.stl") and shape.params["scale"] == 0.5
    assert shape.mass == pytest.approx(1000 * 2.4e-4 / 8, rel=1e-6)
    # a dict scene: relative to the current directory
    s = scene({"mesh": {"file": BOX_MESH.name, "sphere_radius": 0.01}, "position": [0, 0, 1]})
    assert load_scene(s).bodies.shapes[0].params["file"] == str(BOX_MESH)


def test_grid_copies_fill_the_box_in_order_and_share_one_shape():
    lower, upper = [-1.0, 0.0, 0.5], [1.0, 1.0, 0.5]
    b = load_scene(scene({"box": dict(BOX), "count": 6, "grid": {"lower": lower, "upper": upper}})).bodies
    assert b.count == 6 and b.sphere_count == 180
    assert all(s is b.shapes[0] for s in b.shapes)
    # 6 copies in a 2 x 1 box (flat in z): 3 x 2, corners included, the last axis fastest
    assert np.allclose(b.position, [[-1, 0, 0.5], [-1, 1, 0.5], [0, 0, 0.5], [0, 1, 0.5], [1, 0, 0.5], [1, 1, 0.5]])
    assert np.allclose(b.orientation, [0, 0, 0, 1])


def test_grid_with_a_count_that_fills_no_lattice_exactly():
    b = load_scene(scene({"box": dict(BOX), "count": 10, "grid": {"lower": [0, 0, 0], "upper": [1, 1, 1]}})).bodies
    assert b.count == 10 and len(np.unique(b.position, axis=0)) == 10
    assert np.all(b.position >= 0) and np.all(b.position <= 1)


def test_random_copies_lie_in_the_box_with_random_orientations_and_the_seed_repeats_them():
    item = {"box": dict(BOX), "count": 50, "random": {"lower": [-1, -2, 0], "upper": [1, 2, 3]},
            "orientation": "random", "velocity": [1, 0, 0], "material": {"friction": 0.7}}
    s = load_scene(scene(item))
    b = s.bodies
    assert b.count == 50
    assert np.all(b.position >= [-1, -2, 0]) and np.all(b.position <= [1, 2, 3])
    assert np.allclose(np.linalg.norm(b.orientation, axis=1), 1.0, rtol=1e-12)
    assert len(np.unique(np.round(b.orientation, 9), axis=0)) == 50
    assert np.all(b.velocity == [1, 0, 0]) and np.all(b.material == 1)
    assert s.material(1).friction == 0.7 and s.material(1).restitution == s.restitution  # one copy for all
    again = load_scene(scene(item)).bodies
    assert np.array_equal(again.position, b.position) and np.array_equal(again.orientation, b.orientation)
    other = load_scene(scene(item, world={"device": "cpu", "seed": 7})).bodies
    assert not np.array_equal(other.position, b.position)


def test_bodies_leave_the_particles_of_a_seed_unchanged():
    particles = [{"random": {"count": 20, "lower": [0, 0, 0], "upper": [1, 1, 1], "radius": 0.01}}]
    alone = load_scene({"particles": particles})
    with_bodies = load_scene({"particles": particles, "bodies": [
        {"box": dict(BOX), "count": 3, "random": {"lower": [0, 0, 2], "upper": [1, 1, 3]}}]})
    assert np.array_equal(alone.position, with_bodies.position)
    assert alone.bodies is None and with_bodies.bodies.count == 3


def test_one_copy_may_be_placed_in_a_box_of_no_extent():
    for mode in ("random", "grid"):
        s = load_scene(scene({"box": BOX, mode: {"lower": [0.1, 0.2, 0.3], "upper": [0.1, 0.2, 0.3]}}))
        np.testing.assert_array_equal(s.bodies.position, [[0.1, 0.2, 0.3]])


def test_quaternions_are_normalised():
    q = load_scene(scene(body(orientation=[0, 0, 2, 2]))).bodies.orientation[0]
    assert np.allclose(q, [0, 0, math.sqrt(0.5), math.sqrt(0.5)], rtol=1e-12)


def test_a_scene_of_only_bodies_and_an_empty_list():
    s = load_scene({"bodies": [body()]})
    assert s.count == 0 and s.position.shape == (0, 3) and s.bodies.count == 1
    assert load_scene({"bodies": []}).bodies is None
    assert load_scene({"particles": [{"position": [0, 0, 1], "radius": 0.05}]}).bodies is None


def mesh_body(file, **g):
    return {"mesh": {"file": str(file), "sphere_radius": 0.01, **g}, "position": [0, 0, 1]}


@pytest.mark.parametrize("bodies,match", [
    ([body(box={"size": [0.1, 0.0, 0.04], "sphere_radius": 0.01})], r"^bodies\[0\]\.box\.size\[1\]: must be > 0 m"),
    ([body(box={"size": [0.1, 0.06, -0.04], "sphere_radius": 0.01})], r"^bodies\[0\]\.box\.size\[2\]: must be > 0"),
    ([body(box={"size": [0.1, 0.06, 0.015], "sphere_radius": 0.01})],
     r"^bodies\[0\]\.box\.sphere_radius: 0\.01 m is larger than the shape"),
    ([body(box=[0.1, 0.1, 0.1])], r"^bodies\[0\]\.box: must be a mapping"),
    ([{"cylinder": {"radius": 0.005, "length": 0.1, "sphere_radius": 0.01}, "position": [0, 0, 0]}],
     r"^bodies\[0\]\.cylinder\.sphere_radius: 0\.01 m is larger than the shape"),
    ([body(position=[0, math.nan, 0])], r"^bodies\[0\]\.position\[1\]: must be finite"),
    ([body(orientation=[0, 0, 0, 0])], r"^bodies\[0\]\.orientation: must be a non-zero quaternion"),
    ([body(orientation="upright")], r"^bodies\[0\]\.orientation: must be a quaternion \[x, y, z, w\] or 'random'"),
    ([body(mass=1.0, density=500.0)], r"^bodies\[0\]\.mass: not with density"),
    ([body(colour="red")], r"^bodies\[0\]\.colour: unknown key \(allowed: angular_velocity, box"),
    ([body(box={**BOX, "radius": 0.01})], r"^bodies\[0\]\.box\.radius: unknown key"),
    ([body(box={"size": [0.1, 0.1, 0.1]})], r"^bodies\[0\]\.box\.sphere_radius: required key is missing"),
    ([body(material={"restitution": 0.9})], r"^bodies\[0\]\.material\.restitution: not an inline setting of a body: name a material"),
    ([body(material={"friction": -1})], r"^bodies\[0\]\.material\.friction: must be >= 0"),
    ([body(), body(velocity=[1e5, 0, 0])], r"^bodies\[1\]\.velocity: speed must be <= 10000"),
    ([body(angular_velocity=[0, 0, 1e7])], r"^bodies\[0\]\.angular_velocity: angular speed must be"),
    ([{"position": [0, 0, 0]}], r"^bodies\[0\]: needs exactly one shape \(box, cylinder, spheres, mesh\), got none"),
    ([body(cylinder={"radius": 0.05, "length": 0.1, "sphere_radius": 0.01})], r"^bodies\[0\]: needs exactly one shape.*got box, cylinder"),
    ([{"box": BOX}], r"^bodies\[0\]\.position: required key is missing"),
    ([body(count=3)], r"^bodies\[0\]\.count: 3 copies at one position would overlap"),
    ([body(count=0)], r"^bodies\[0\]\.count: must be >= 1"),
    ([body(grid={"lower": [0, 0, 0], "upper": [1, 1, 1]})], r"^bodies\[0\]\.position: not with grid"),
    ([{"box": BOX, "count": 2, "grid": {"lower": [0, 0, 0], "upper": [1, 1, 1]},
       "random": {"lower": [0, 0, 0], "upper": [1, 1, 1]}}], r"^bodies\[0\]\.grid: not with random"),
    ([{"box": BOX, "count": 2, "grid": {"lower": [0, 0, 0], "upper": [0, 0, 0]}}], r"^bodies\[0\]\.grid: lower == upper"),
    ([{"box": BOX, "count": 2, "random": {"lower": [0.1, 0.2, 0.3], "upper": [0.1, 0.2, 0.3]}}],
     r"^bodies\[0\]\.random: lower == upper: a box of no extent cannot hold 2 copies"),
    ([{"box": BOX, "count": 2, "random": {"lower": [0, 0, 0], "upper": [1, -1, 1]}}],
     r"^bodies\[0\]\.random\.upper\[1\]: must be >= lower\[1\]"),
    ([body(inertia=[1.0, 1.0, 3.0])], r"^bodies\[0\]\.inertia: principal moments \[1, 1, 3\] break the triangle inequality"),
    ([body(inertia=[1.0, 0.0, 1.0])], r"^bodies\[0\]\.inertia\[1\]: must be > 0"),
    ([body(inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])], r"^bodies\[0\]\.inertia: must be symmetric"),
    ([body(inertia=[[1, 2, 0], [2, 1, 0], [0, 0, 1]])], r"^bodies\[0\]\.inertia: must be positive definite"),
    ([body(inertia=[1.0, 2.0])], r"^bodies\[0\]\.inertia: must be 3 principal moments"),
    ([body(density=500.0, box={"size": [1e3, 1e3, 1e3], "sphere_radius": 10.0})],
     r"^bodies\[0\]: mass \(from the density and the volume\) must be <= 1e\+09 kg"),
    ([{"spheres": {"centers": [[0, 0, 0], [1, 0, 0]], "radii": [0.1]}, "position": [0, 0, 0]}],
     r"^bodies\[0\]\.spheres\.radii: must be one radius or a list of 2"),
    ([{"spheres": {"centers": [], "radii": 0.1}, "position": [0, 0, 0]}], r"^bodies\[0\]\.spheres\.centers: must be a non-empty list"),
    ([{"spheres": {"centers": [[0, 0, 0]], "radii": [0.0]}, "position": [0, 0, 0]}], r"^bodies\[0\]\.spheres\.radii\[0\]: must be >= 1e-05"),
    ([mesh_body(DATA / "open_box.stl")], r"^bodies\[0\]\.mesh\.file: .*open_box\.stl is not a closed surface"),
    ([mesh_body(DATA / "missing.stl")], r"^bodies\[0\]\.mesh\.file: no such file: .*missing\.stl"),
    ([mesh_body(BOX_MESH, scale=0.0)], r"^bodies\[0\]\.mesh\.scale: must be > 0"),
    ([mesh_body(DATA / "torus_R50_r20mm.obj", sphere_radius=0.05)],
     r"^bodies\[0\]\.mesh\.sphere_radius: 0\.05 m is larger than the shape"),
    ([mesh_body(DATA / "cube_mesh.stl", sphere_radius=0.2)], r"^bodies\[0\]\.mesh\.sphere_radius: 0\.2 m is larger than the shape"),
    ([{"mesh": {"file": 3, "sphere_radius": 0.01}, "position": [0, 0, 0]}], r"^bodies\[0\]\.mesh\.file: must be a file name"),
    ("many", r"^bodies: must be a list"),
])
def test_bad_bodies_name_the_key_and_the_reason(bodies, match):
    with pytest.raises(SceneError, match=match):
        load_scene({"world": {"device": "cpu"}, "bodies": bodies})


def test_spheres_and_particles_share_one_budget():
    # one sphere per body (an edge of exactly 2r): the copies alone fill the budget
    one = {"box": {"size": [0.02, 0.02, 0.02], "sphere_radius": 0.01}}
    n = limits.MAX_PARTICLES
    with pytest.raises(SceneError, match=r"^bodies\[0\]\.count: .* more spheres \(with the particles"):
        load_scene({"particles": [{"position": [0, 0, 1], "radius": 0.05}],
                    "bodies": [{**one, "count": n, "random": {"lower": [0, 0, 0], "upper": [1, 1, 1]}}]})
    two = {"box": {"size": [0.04, 0.02, 0.02], "sphere_radius": 0.01}}
    with pytest.raises(SceneError, match=r"^bodies\[0\]\.box\.sphere_radius: a 2 x 1 x 1 lattice: 2 spheres, "
                                         rf"more than the 1 the sphere budget leaves for each of "
                                         f"{n // 2 + 1:,} copies"):
        load_scene({"bodies": [{**two, "count": n // 2 + 1, "random": {"lower": [0, 0, 0], "upper": [1, 1, 1]}}]})
    # a lattice past the budget is refused before it is built
    with pytest.raises(SceneError, match=r"^bodies\[0\]\.box\.sphere_radius: a 50000 x 50000 x 50000 lattice"):
        load_scene({"bodies": [{"box": {"size": [1.0, 1.0, 1.0], "sphere_radius": 1e-5},
                                "position": [0, 0, 0]}]})


def test_file_scene_errors_name_the_file_and_the_key(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("bodies:\n  - {box: {size: [0.1, 0.1, 0.1], sphere_radius: 0.01}, position: [0, 0, .nan]}\n")
    with pytest.raises(SceneError, match=r"s\.yaml: bodies\[0\]\.position\[2\]: must be finite"):
        load_scene(f)


def test_no_particles_and_no_bodies_is_still_refused():
    with pytest.raises(SceneError, match=r"^particles: required key is missing"):
        load_scene({})
