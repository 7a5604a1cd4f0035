"""Mesh files read the same way for a collider and a body: an inward-wound closed mesh is turned
outward for both, and a bad file is refused saying what is wrong with it, under its key path."""
import os

import numpy as np
import pytest
import trimesh

from impetus_ros.physics import SceneError, load_scene

TETRAHEDRON = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n"


def collider_scene(file):
    return {"world": {"device": "cpu"}, "particles": [],
            "colliders": [{"name": "m", "shape": {"mesh": {"file": str(file)}}, "position": [0, 0, 0]}]}


def body_scene(file, sphere_radius=0.01):
    return {"world": {"device": "cpu"},
            "bodies": [{"mesh": {"file": str(file), "sphere_radius": sphere_radius}, "position": [0, 0, 1]}]}


KEYS = {"collider": (collider_scene, "colliders[0].shape.mesh.file: "),
        "body": (body_scene, "bodies[0].mesh.file: ")}


def refusal(where, file) -> str:
    """The refusal of ``file`` as a collider's or a body's mesh, its key path checked and cut off."""
    make, prefix = KEYS[where]
    with pytest.raises(SceneError) as err:
        load_scene(make(file))
    message = str(err.value)
    assert message.startswith(prefix) and "\n" not in message, message
    return message[len(prefix):]


# ---- winding: the same rule for a body as for a collider -----------------------------------------

def box_mesh(path, invert_parts=()):
    """A 10 x 6 x 4 cm box off the origin and a cube beside it, the parts in ``invert_parts``
    wound inward."""
    parts = [trimesh.creation.box([0.1, 0.06, 0.04]), trimesh.creation.box([0.05, 0.05, 0.05])]
    parts[0].apply_translation([0.03, -0.01, 0.02])
    parts[1].apply_translation([0.3, 0.0, 0.0])
    for k in invert_parts:
        parts[k].invert()
    trimesh.util.concatenate(parts).export(path)
    return path


@pytest.mark.parametrize("inward", [(0,), (1,), (0, 1)])
def test_a_body_from_an_inward_wound_closed_mesh_is_the_body_from_the_outward_one(tmp_path, inward):
    outward = load_scene(body_scene(box_mesh(tmp_path / "out.stl"))).bodies.shapes[0]
    turned = load_scene(body_scene(box_mesh(tmp_path / "in.stl", inward))).bodies.shapes[0]
    assert turned.mass == pytest.approx(outward.mass, rel=1e-9) and turned.mass > 0
    np.testing.assert_allclose(turned.inertia, outward.inertia, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(turned.shape_origin, outward.shape_origin, atol=1e-12)
    np.testing.assert_allclose(turned.sphere_offsets, outward.sphere_offsets, atol=1e-12)
    np.testing.assert_array_equal(turned.sphere_radii, outward.sphere_radii)


# ---- the path is not a file ----------------------------------------------------------------------

def symlink_loop(d):
    os.symlink(d / "loop_b.stl", d / "loop_a.stl")
    os.symlink(d / "loop_a.stl", d / "loop_b.stl")
    return d / "loop_a.stl"


def directory(d):
    (d / "parts.stl").mkdir()
    return d / "parts.stl"


@pytest.mark.parametrize("where", KEYS)
@pytest.mark.parametrize("make, words", [
    (directory, "parts.stl is a directory, not a mesh file"),
    (lambda d: "/dev/null", "/dev/null is not a regular file (a device, pipe or socket), not a mesh file"),
    (symlink_loop, "loop_a.stl is a symlink loop (it never reaches a file)"),
])
def test_a_path_that_is_not_a_file_says_what_it_is(tmp_path, where, make, words):
    reason = refusal(where, make(tmp_path))
    assert reason.endswith(words) and "no such file" not in reason, reason


@pytest.mark.parametrize("where", KEYS)
def test_a_missing_file_is_still_no_such_file(tmp_path, where):
    assert refusal(where, tmp_path / "gone.stl") == f"no such file: {tmp_path / 'gone.stl'}"


# ---- STL files that are not valid STL ------------------------------------------------------------

def cube_stl(path):
    trimesh.creation.box([0.1, 0.1, 0.1]).export(path)  # binary: 84 + 12 x 50 bytes
    return path


@pytest.mark.parametrize("where", KEYS)
def test_a_truncated_binary_stl_says_how_short_it_is(tmp_path, where):
    data = cube_stl(tmp_path / "cube.stl").read_bytes()
    assert len(data) == 684
    (tmp_path / "cut.stl").write_bytes(data[:654])
    reason = refusal(where, tmp_path / "cut.stl")
    assert reason == (f"{tmp_path / 'cut.stl'} is not a valid STL: a truncated binary STL, 654 bytes where "
                      f"the 12 triangles its header counts need 684"), reason


@pytest.mark.parametrize("where", KEYS)
@pytest.mark.parametrize("data, words", [
    (bytes(range(256)) * 2, "is not an STL: neither ASCII ('solid ...') nor binary (its header counts "
                            "1,397,903,696 triangles: 69,895,184,884 bytes, not 512)"),
    (b"hello, this is a text file and not a mesh at all\n" * 3,
     "is not an STL: text that does not start with 'solid' as ASCII STL does"),
    (b"\x00\x01\x02", "is not an STL: neither ASCII ('solid ...') nor binary (3 bytes, shorter than its "
                      "84-byte header)"),
    (b"solid cube\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n",
     "is not a valid STL: ASCII STL with no 'endsolid' (truncated?)"),
])
def test_a_garbage_stl_says_it_is_not_an_stl(tmp_path, where, data, words):
    (tmp_path / "junk.stl").write_bytes(data)
    reason = refusal(where, tmp_path / "junk.stl")
    assert reason == f"{tmp_path / 'junk.stl'} {words}", reason


@pytest.mark.parametrize("where", KEYS)
def test_a_valid_stl_of_no_triangles_still_holds_no_triangles(tmp_path, where):
    (tmp_path / "empty.stl").write_bytes(bytes(80) + (0).to_bytes(4, "little"))
    assert refusal(where, tmp_path / "empty.stl") == f"{tmp_path / 'empty.stl'} holds no triangles"


# ---- OBJ faces that refer to vertices the file does not have -------------------------------------

@pytest.mark.parametrize("where", KEYS)
@pytest.mark.parametrize("text, words", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "face 1 (line 4) refers to vertex 9; the file has 3 vertices"),
    (TETRAHEDRON.replace("f 3 1 4", "f 3 1 7"), "face 4 (line 8) refers to vertex 7; the file has 4 vertices"),
    (TETRAHEDRON.replace("f 2 3 4", "f 2/1 3/1 5/1"), "face 3 (line 7) refers to vertex 5; the file has 4 vertices"),
    (TETRAHEDRON.replace("f 1 2 4", "f -1 -2 -6"),
     "face 2 (line 6) refers to vertex -6 (6 back), and only 4 vertices come before it; the file has 4 vertices"),
])
def test_a_dangling_obj_index_names_the_face_and_the_vertex(tmp_path, where, text, words):
    (tmp_path / "bad.obj").write_text(text)
    reason = refusal(where, tmp_path / "bad.obj")
    assert reason == f"{tmp_path / 'bad.obj'}: {words}", reason
    assert "out of bounds" not in reason
