"""The colliders: list of a scene file: validated into ColliderSpec, with errors naming the key path."""
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from impetus_ros.physics import SceneError, limits, load_scene

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
CUBE = DATA / "cube_mesh.stl"  # 10 cm, centred on the origin
OPEN_BOX = DATA / "open_box.stl"


def scene(*colliders, **top):
    return {"world": {"device": "cpu"}, "particles": [], "colliders": list(colliders), **top}


def collider(**keys):
    item = {"name": "c", "shape": {"sphere": {"radius": 0.05}}, "position": [0.0, 0.0, 0.3]}
    item.update(keys)
    return item


def signed_volume(vertices, triangles):
    """Divergence theorem: positive when the triangles are wound outward."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_the_documented_collider_parses_into_a_spec():
    s = load_scene(scene({"name": "scoop", "shape": {"box": {"size": [0.10, 0.10, 0.02]}},
                          "position": [0.0, 0.0, 0.3], "orientation": [0.0, 0.0, 0.0, 1.0],
                          "mode": "kinematic", "material": {"restitution": 0.5, "friction": 0.3}}))
    (c,) = s.colliders
    assert (c.name, c.kind, c.mode) == ("scoop", "box", "kinematic")
    assert set(c.params) == {"size"} and np.array_equal(c.params["size"], [0.10, 0.10, 0.02])
    assert c.position.shape == (3,) and np.array_equal(c.position, [0.0, 0.0, 0.3])
    assert c.orientation.shape == (4,) and np.array_equal(c.orientation, [0.0, 0.0, 0.0, 1.0])
    assert (c.restitution, c.friction) == (0.5, 0.3)
    assert c.vertices is None and c.triangles is None and c.closed is True
    assert not c.position.flags.writeable  # shared with whoever reads the scene


def test_each_analytic_shape_keeps_its_parameters_and_defaults_apply():
    s = load_scene(scene(
        collider(name="ball", shape={"sphere": {"radius": 0.04}}),
        collider(name="pin", shape={"capsule": {"radius": 0.01, "length": 0.2}}, mode="static"),
        collider(name="auger_1", shape={"cylinder": {"radius": 0.03, "length": 0.5}},
                 orientation=[0.0, 0.0, 3.0, 4.0], material={"friction": 0.8})))
    ball, pin, auger = s.colliders
    assert ball.kind == "sphere" and ball.params == {"radius": 0.04}
    assert pin.kind == "capsule" and pin.params == {"radius": 0.01, "length": 0.2}
    assert auger.kind == "cylinder" and auger.params == {"radius": 0.03, "length": 0.5}
    assert ball.mode == "static"  # the default: a fixed obstacle
    assert math.isnan(ball.restitution) and math.isnan(ball.friction)  # the scene's material
    assert math.isnan(auger.restitution) and auger.friction == 0.8
    assert math.isnan(ball.rolling_friction) and math.isnan(auger.rolling_friction)
    np.testing.assert_allclose(auger.orientation, [0.0, 0.0, 0.6, 0.8], rtol=0, atol=1e-15)  # normalised
    np.testing.assert_array_equal(ball.orientation, [0.0, 0.0, 0.0, 1.0])


def test_a_scene_without_colliders_has_none():
    assert load_scene({"particles": []}).colliders == ()
    assert load_scene(scene()).colliders == ()
    assert load_scene({"particles": [], "colliders": None}).colliders == ()


def test_a_closed_mesh_is_read_scaled_with_its_path_relative_to_the_scene_file(tmp_path):
    (tmp_path / "meshes").mkdir()
    shutil.copy(CUBE, tmp_path / "meshes" / "cube.stl")
    (tmp_path / "s.yaml").write_text(
        "particles: []\n"
        "colliders:\n"
        "  - {name: cube, shape: {mesh: {file: meshes/cube.stl, scale: 2.0}}, position: [0, 0, 1], mode: kinematic}\n")
    (c,) = load_scene(tmp_path / "s.yaml").colliders
    assert c.kind == "mesh" and c.params == {"file": str(tmp_path / "meshes" / "cube.stl"), "scale": 2.0}
    assert c.closed is True
    assert c.vertices.dtype == np.float64 and c.vertices.shape == (8, 3)  # STL's soup merged
    assert c.triangles.dtype == np.int32 and c.triangles.shape == (12, 3)
    np.testing.assert_allclose(np.abs(c.vertices), 0.1, rtol=1e-6)  # 10 cm cube, twice as big
    assert signed_volume(c.vertices, c.triangles) == pytest.approx(0.2 ** 3, rel=1e-5)


def test_an_open_mesh_is_allowed_and_marked_open():
    (c,) = load_scene(scene(collider(shape={"mesh": {"file": str(OPEN_BOX)}}))).colliders
    assert c.closed is False and c.params["scale"] == 1.0 and len(c.triangles) > 0


def test_a_closed_mesh_wound_inward_is_turned_outward(tmp_path):
    cube = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    cube.invert()
    assert cube.volume < 0
    cube.export(tmp_path / "inward.stl")
    (c,) = load_scene(scene(collider(shape={"mesh": {"file": str(tmp_path / "inward.stl")}}))).colliders
    assert c.closed is True and signed_volume(c.vertices, c.triangles) == pytest.approx(1e-3, rel=1e-5)


def test_the_shipped_meshes_and_the_scoop_scene():
    s = load_scene(REPO / "config" / "scoop.yaml")
    assert 2000 <= s.count <= 5000  # small enough for a CPU
    names = [c.name for c in s.colliders]
    assert names == ["wall_x_min", "wall_x_max", "wall_y_min", "wall_y_max", "scoop"]
    scoop = s.colliders[-1]
    assert scoop.kind == "mesh" and scoop.mode == "kinematic" and scoop.closed
    assert all(c.mode == "static" and c.kind == "box" for c in s.colliders[:4])
    np.testing.assert_allclose(scoop.vertices.min(axis=0), [-0.06, -0.05, 0.0], atol=1e-7)
    np.testing.assert_allclose(scoop.vertices.max(axis=0), [0.06, 0.05, 0.05], atol=1e-7)
    # the grains start inside the walls' inner faces (x = +-0.18, y = +-0.12)
    assert (np.abs(s.position[:, 0]) + s.radius < 0.18).all() and (np.abs(s.position[:, 1]) + s.radius < 0.12).all()
    (bowl,) = load_scene(scene(collider(shape={"mesh": {"file": str(REPO / "config/meshes/bowl.stl")}}))).colliders
    assert bowl.closed and signed_volume(bowl.vertices, bowl.triangles) > 0
    np.testing.assert_allclose(bowl.vertices.max(axis=0), [0.068, 0.068, 0.048], atol=1e-6)
    inner_floor = bowl.vertices[np.hypot(bowl.vertices[:, 0], bowl.vertices[:, 1]) < 1e-9, 2]
    np.testing.assert_allclose(sorted(inner_floor), [0.0, 0.008], atol=1e-7)  # outer and inner bottoms: 4 cm deep
    for f in ("scoop.stl", "bowl.stl"):
        assert (REPO / "config" / "meshes" / f).stat().st_size < 200_000


@pytest.mark.parametrize("item, path, words", [
    ({"shape": {"sphere": {"radius": 0.1}}, "position": [0, 0, 0]}, "colliders[0].name", "required key is missing"),
    (collider(name=""), "colliders[0].name", "must be a name of letters"),
    (collider(name="2nd"), "colliders[0].name", "not starting with a digit"),
    (collider(name="a/b"), "colliders[0].name", "must be a name of letters"),
    (collider(name="a" * 65), "colliders[0].name", "at most 64 characters"),
    (collider(name=7), "colliders[0].name", "got 7"),
    (collider(colour="red"), "colliders[0].colour", "unknown key"),
    (collider(shape={"cone": {}}), "colliders[0].shape.cone", "unknown key"),
    (collider(shape={}), "colliders[0].shape", "needs exactly one shape"),
    (collider(shape={"sphere": {"radius": 0.1}, "box": {"size": [1, 1, 1]}}), "colliders[0].shape",
     "needs exactly one shape (sphere, box, capsule, cylinder, mesh), got sphere, box"),
    (collider(shape="sphere"), "colliders[0].shape", "must be a mapping"),
    (collider(shape={"sphere": {"radius": -0.1}}), "colliders[0].shape.sphere.radius", "must be >= 1e-05 m"),
    (collider(shape={"sphere": {}}), "colliders[0].shape.sphere.radius", "required key is missing"),
    (collider(shape={"box": {"size": [0.1, 0.0, 0.1]}}), "colliders[0].shape.box.size[1]", "must be > 0 m"),
    (collider(shape={"box": {"size": [0.1, 0.1]}}), "colliders[0].shape.box.size", "list of 3 numbers"),
    (collider(shape={"capsule": {"radius": 0.1}}), "colliders[0].shape.capsule.length", "required key is missing"),
    (collider(shape={"capsule": {"radius": 0.1, "length": "long"}}), "colliders[0].shape.capsule.length",
     "must be a number"),
    (collider(shape={"cylinder": {"radius": 2e3, "length": 1}}), "colliders[0].shape.cylinder.radius", "<= 1000 m"),
    (collider(shape={"cylinder": {"radius": 0.1, "length": 0.1, "height": 1}}),
     "colliders[0].shape.cylinder.height", "unknown key"),
    (collider(shape={"mesh": {"scale": 1.0}}), "colliders[0].shape.mesh.file", "required key is missing"),
    (collider(shape={"mesh": {"file": ""}}), "colliders[0].shape.mesh.file", "must be a file name"),
    (collider(shape={"mesh": {"file": str(CUBE), "scale": 0}}), "colliders[0].shape.mesh.scale", "must be > 0"),
    (collider(shape={"mesh": {"file": str(CUBE), "scale": 1e6}}), "colliders[0].shape.mesh.scale",
     "farther than 10000 m"),
    (collider(shape={"mesh": {"file": "no_such.stl"}}), "colliders[0].shape.mesh.file", "no such file"),
    (collider(position=[0, 0]), "colliders[0].position", "list of 3 numbers"),
    (collider(position=[0, 0, 2e4]), "colliders[0].position[2]", "<= 10000 m"),
    ({"name": "c", "shape": {"sphere": {"radius": 0.1}}}, "colliders[0].position", "required key is missing"),
    (collider(orientation=[0, 0, 0, 0]), "colliders[0].orientation", "non-zero quaternion"),
    (collider(orientation=[0, 0, 1]), "colliders[0].orientation", "list of 4 numbers"),
    (collider(mode="dynamic"), "colliders[0].mode", "must be one of static, kinematic"),
    (collider(material={"restitution": 1.5}), "colliders[0].material.restitution", "<= 1"),
    (collider(material={"friction": -1}), "colliders[0].material.friction", ">= 0"),
    (collider(material={"rolling_friction": 1.5}), "colliders[0].material.rolling_friction", "<= 1"),
    (collider(material={"stiffness": 1e4}), "colliders[0].material.stiffness", "unknown key"),
    (collider(material=0.3), "colliders[0].material", "must be a material's name or a mapping of restitution"),
    ("sphere", "colliders[0]", "must be a mapping"),
])
def test_bad_input_names_its_key_path(item, path, words):
    with pytest.raises(SceneError) as err:
        load_scene(scene(item))
    assert str(err.value).startswith(f"{path}: ") and words in str(err.value), str(err.value)


@pytest.mark.parametrize("text, words", [
    ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "vertex 2 is not finite"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "holds no triangles"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "bad.obj: face 1 (line 4) refers to vertex 9; the file has 3 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "cannot read"),
])
def test_a_bad_mesh_file_is_refused_with_its_key(tmp_path, text, words):
    (tmp_path / "bad.obj").write_text(text)
    with pytest.raises(SceneError) as err:
        load_scene(scene(collider(), collider(name="m", shape={"mesh": {"file": str(tmp_path / "bad.obj")}})))
    assert str(err.value).startswith("colliders[1].shape.mesh.file: ") and words in str(err.value), str(err.value)


def test_too_many_triangles_are_refused(monkeypatch):
    monkeypatch.setattr(limits, "MAX_MESH_TRIANGLES", 11)  # the cube has 12
    with pytest.raises(SceneError, match=r"^colliders\[0\]\.shape\.mesh\.file: .*12 triangles, more than 11"):
        load_scene(scene(collider(shape={"mesh": {"file": str(CUBE)}})))


def test_a_scene_file_error_names_the_file_and_the_mesh_path(tmp_path):
    (tmp_path / "s.yaml").write_text("particles: []\ncolliders:\n"
                                     "  - {name: m, shape: {mesh: {file: gone.stl}}, position: [0, 0, 0]}\n")
    with pytest.raises(SceneError) as err:
        load_scene(tmp_path / "s.yaml")
    assert str(err.value).startswith(f"{tmp_path / 's.yaml'}: colliders[0].shape.mesh.file: no such file: "
                                     f"{tmp_path / 'gone.stl'}")


def test_names_are_unique():
    with pytest.raises(SceneError, match=r"^colliders\[2\]\.name: duplicate name 'a': colliders\[0\] has it"):
        load_scene(scene(collider(name="a"), collider(name="b"), collider(name="a")))


def test_a_collider_cannot_take_the_control_spheres_name_when_the_scene_has_one():
    ball = {"position": [0.0, 0.0, 0.5], "radius": 0.06}
    with pytest.raises(SceneError, match=r"^colliders\[0\]\.name: duplicate name 'control_sphere': "
                                         r"the scene's control_sphere: has it"):
        load_scene(scene(collider(name="control_sphere"), control_sphere=ball))
    # without a control_sphere: key the name is free
    (c,) = load_scene(scene(collider(name="control_sphere"))).colliders
    assert c.name == "control_sphere"
    names = [c.name for c in load_scene(scene(collider(name="ball"), control_sphere=ball)).colliders]
    assert names == ["control_sphere", "ball"]  # the control sphere is a collider too, first


def test_the_collider_count_is_bounded():
    items = [collider(name=f"c{i}") for i in range(limits.MAX_COLLIDERS + 1)]
    with pytest.raises(SceneError, match=rf"^colliders: {limits.MAX_COLLIDERS + 1} colliders, more than "):
        load_scene(scene(*items))
    assert len(load_scene(scene(*items[:limits.MAX_COLLIDERS])).colliders) == limits.MAX_COLLIDERS


def test_colliders_must_be_a_list():
    with pytest.raises(SceneError, match=r"^colliders: must be a list, got dict"):
        load_scene({"particles": [], "colliders": {"name": "a"}})


# ---- meshes that look closed but have no inside -------------------------------------------------

def mesh_collider(file):
    (c,) = load_scene(scene(collider(shape={"mesh": {"file": str(file)}}))).colliders
    return c


def outward(c, centre):
    """Per face: its normal points away from ``centre`` (the centre of the face's part)."""
    a, b, d = (c.vertices[c.triangles[:, k]] for k in range(3))
    normal = np.cross(b - a, d - a)
    return np.einsum("ij,ij->i", normal, (a + b + d) / 3.0 - centre) > 0


def test_a_closed_mesh_of_no_volume_is_an_open_surface_and_warns_nothing(tmp_path, recwarn):
    (tmp_path / "flat2.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n")
    c = mesh_collider(tmp_path / "flat2.obj")
    assert c.closed is False and len(c.triangles) == 2
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in recwarn]


def test_a_one_sided_closed_mesh_is_an_open_surface(tmp_path):
    from test_body_shapes import projective_plane
    c = mesh_collider(projective_plane(tmp_path / "rp2.obj"))
    assert c.closed is False and len(c.triangles) == 10


def test_a_face_wound_against_the_rest_is_turned_outward(tmp_path):
    cube = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    faces = cube.faces.copy()
    faces[5] = faces[5][::-1]
    for name, f in (("flip.stl", faces), ("flip_inward.stl", faces[:, ::-1])):  # 11 of 12 faces in
        trimesh.Trimesh(cube.vertices, f, process=False).export(tmp_path / name)
        c = mesh_collider(tmp_path / name)
        assert c.closed is True and outward(c, np.zeros(3)).all(), name
        assert signed_volume(c.vertices, c.triangles) == pytest.approx(8e-3, rel=1e-5)


def test_each_part_of_a_closed_mesh_is_turned_outward(tmp_path):
    a, b = trimesh.creation.box(extents=(0.1, 0.1, 0.1)), trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    b.invert()
    b.apply_translation([0.5, 0.0, 0.0])
    trimesh.util.concatenate([a, b]).export(tmp_path / "two.stl")
    c = mesh_collider(tmp_path / "two.stl")
    centre = np.where(c.vertices[c.triangles[:, 0], 0:1] > 0.25, [0.5, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert c.closed is True and len(c.triangles) == 24 and outward(c, centre).all()
    assert signed_volume(c.vertices, c.triangles) == pytest.approx(2e-3, rel=1e-5)


def test_grains_far_from_a_closed_mesh_of_no_volume_stay_where_they_are(tmp_path):
    from impetus_ros.physics import World
    (tmp_path / "flat2.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n")
    grains = [[0.2, 0.2, 0.5], [0.2, 0.2, -0.5], [0.2, 0.2, 0.05], [5.0, 5.0, 5.0]]
    w = World.from_scene({"world": {"device": "cpu", "dt": 5e-4, "gravity": [0, 0, 0]},
                          "particles": [{"position": p, "radius": 0.01} for p in grains],
                          "colliders": [collider(shape={"mesh": {"file": str(tmp_path / "flat2.obj")}},
                                                 position=[0, 0, 0])]}, device="cpu")
    w.step(20)
    np.testing.assert_array_equal(w.positions(), np.array(grains, dtype=w.positions().dtype))


def test_a_colliders_own_rolling_friction_is_its_contacts_and_puts_the_scene_on_a_table():
    from impetus_ros.physics.material_table import contact_materials, needs_table, rolling_resistance
    plain = load_scene(scene(collider()))
    assert not needs_table(plain)
    own = load_scene(scene(collider(material={"rolling_friction": 0.2}), collider(name="d")))
    assert own.colliders[0].rolling_friction == 0.2 and needs_table(own) and rolling_resistance(own)
    table = contact_materials(own, own.colliders, own.restitution, own.friction)
    *_, wall, first, second = table  # the planes' column, then each collider's
    assert (first.mu_roll, second.mu_roll) == (0.2, own.rolling_friction) and first.mu == second.mu
    free = load_scene(dict(scene(collider(material={"rolling_friction": 0.0})), material={"rolling_friction": 0.1}))
    assert needs_table(free)
    same = load_scene(dict(scene(collider(material={"rolling_friction": 0.1})), material={"rolling_friction": 0.1}))
    assert not needs_table(same)  # the grains' own value: the one-material step gives it already
    impulse = load_scene(dict(scene(collider(material={"rolling_friction": 0.2})), world={"device": "cpu",
                                                                                          "solver": "impulse"}))
    assert not needs_table(impulse)  # no rolling law to look up
    assert contact_materials(free, free.colliders, free.restitution, free.friction)[-1].mu_roll == 0.0
