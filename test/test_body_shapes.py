"""Rigid-body generators: their spheres fill the solid, their mass properties are the solid's.

References are analytic (textbook box, cylinder and sphere moments, the parallel-axis theorem,
the lens volume of two overlapping spheres) or trimesh's exact closed-mesh integrals of an
independent mesh. The meshes under test/data were written with trimesh: a 100 x 60 x 40 mm box
centred at (30, -10, 20) mm, a torus (R 50 mm, tube 20 mm, 24 x 12 sections) and the box with
two triangles removed (open).
"""
import math
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

from impetus_ros.physics.scene import body_shapes as bs

DATA = Path(__file__).parent / "data"
BOX_MESH = DATA / "box_100x60x40mm_at_30_-10_20mm.stl"
BOX_MESH_SIZE, BOX_MESH_CENTRE = np.array([0.1, 0.06, 0.04]), np.array([0.03, -0.01, 0.02])
TORUS_MESH, TORUS_R, TORUS_TUBE = DATA / "torus_R50_r20mm.obj", 0.05, 0.02
OPEN_MESH = DATA / "open_box.stl"


def box_inertia(m, a, b, c):
    return m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


@pytest.mark.parametrize("size,r,counts", [
    ((0.1, 0.06, 0.04), 0.01, (5, 3, 2)),
    ((0.02, 0.02, 0.02), 0.01, (1, 1, 1)),  # one sphere exactly fills each edge
    ((0.07, 0.033, 0.5), 0.005, (7, 3, 50)),  # 3.3 spheres' worth rounds to 3
])
def test_box_spheres_fill_the_box_and_touch_its_faces(size, r, counts):
    g = bs.box(size, r)
    assert len(g.radii) == math.prod(counts) and np.all(g.radii == r)
    half = np.array(size) / 2
    for k in range(3):
        assert len(np.unique(np.round(g.centers[:, k], 12))) == counts[k]
    # every sphere inside the box, the outermost ones tangent to the faces
    reach = np.abs(g.centers).max(axis=0) + r
    assert np.all(np.abs(g.centers) + r <= half + 1e-12)
    for k in range(3):
        if counts[k] > 1 or math.isclose(size[k], 2 * r):
            assert reach[k] == pytest.approx(half[k], rel=1e-12)


def test_box_mass_properties_are_the_solid_box():
    a, b, c = 0.1, 0.06, 0.04
    g = bs.box((a, b, c), 0.01)
    assert g.volume == pytest.approx(a * b * c, rel=1e-12)
    assert np.allclose(g.center_of_mass, 0.0)
    assert np.allclose(g.inertia_per_density, box_inertia(a * b * c, a, b, c), rtol=1e-12, atol=0)
    # the same from trimesh's integrals over a box mesh: an independent reference
    ref = trimesh.triangles.mass_properties(trimesh.creation.box([a, b, c]).triangles, density=1.0)
    assert np.allclose(g.inertia_per_density, ref.inertia, rtol=1e-9, atol=1e-20)


@pytest.mark.parametrize("size", [(0.1, 0.019, 0.04), (0.0, 0.1, 0.1)])
def test_box_refuses_a_sphere_larger_than_the_shape(size):
    with pytest.raises(bs.ShapeError) as err:
        bs.box(size, 0.01)
    assert err.value.key == "sphere_radius" and "larger than the shape" in err.value.reason


def test_box_past_the_sphere_budget_is_refused_before_allocating():
    t = time.perf_counter()
    with pytest.raises(bs.ShapeError, match=r"1e\+15 spheres, more than the 1,000"):
        bs.box((100.0, 100.0, 100.0), 0.0005, max_spheres=1000)
    assert time.perf_counter() - t < 0.5


@pytest.mark.parametrize("R,L,r", [(0.05, 0.1, 0.01), (0.03, 0.02, 0.01), (0.1, 0.02, 0.007)])
def test_cylinder_spheres_fill_the_cylinder_and_touch_its_walls(R, L, r):
    g = bs.cylinder(R, L, r)
    rho, z = np.hypot(g.centers[:, 0], g.centers[:, 1]), g.centers[:, 2]
    assert np.all(rho + r <= R + 1e-12) and np.all(np.abs(z) + r <= L / 2 + 1e-12)
    assert rho.max() + r == pytest.approx(R, rel=1e-12)  # the outer ring touches the curved wall
    layers = round(L / (2 * r))
    assert len(np.unique(np.round(z, 12))) == layers
    if layers > 1:
        assert np.abs(z).max() + r == pytest.approx(L / 2, rel=1e-12)  # end layers touch the ends
    # one layer: a centre sphere and rings ~2r apart, neighbours ~2r apart along a ring
    layer = g.centers[np.isclose(z, z.min())][:, :2]
    assert np.any(np.all(np.isclose(layer, 0.0), axis=1))
    d = np.linalg.norm(layer[:, None] - layer[None], axis=2)
    np.fill_diagonal(d, np.inf)
    nearest = d.min(axis=1)
    assert np.all(nearest > 1.8 * r) and np.all(nearest < 2.2 * r)
    assert len(g.radii) == layers * len(layer)


def test_cylinder_mass_properties_are_the_solid_cylinder():
    R, L = 0.05, 0.1
    g = bs.cylinder(R, L, 0.01)
    V = math.pi * R * R * L
    assert g.volume == pytest.approx(V, rel=1e-12)
    expected = np.diag([V * (3 * R * R + L * L) / 12, V * (3 * R * R + L * L) / 12, V * R * R / 2])
    assert np.allclose(g.inertia_per_density, expected, rtol=1e-12, atol=0)
    # a 512-sided prism is within 1e-4 of the cylinder
    ref = trimesh.triangles.mass_properties(trimesh.creation.cylinder(R, L, sections=512).triangles, density=1.0)
    assert np.allclose(g.inertia_per_density, ref.inertia, rtol=1e-4, atol=1e-14)


def test_cylinder_refuses_a_sphere_larger_than_the_shape():
    for R, L in [(0.009, 0.1), (0.05, 0.019)]:
        with pytest.raises(bs.ShapeError) as err:
            bs.cylinder(R, L, 0.01)
        assert err.value.key == "sphere_radius"


# ---- sphere clusters: the union ------------------------------------------------------------------

def test_one_sphere_has_the_solid_sphere_moments():
    r, c = 0.01, np.array([0.3, -0.2, 0.1])
    g = bs.spheres([c], [r])
    V = 4 / 3 * math.pi * r ** 3
    assert g.volume == pytest.approx(V, rel=0.01)
    assert np.allclose(g.center_of_mass, c, rtol=0, atol=1e-6 * r)
    assert np.allclose(g.inertia_per_density, np.eye(3) * 0.4 * V * r * r, rtol=0.01, atol=1e-6 * V * r * r)
    assert np.allclose(g.centers, [c]) and np.all(g.radii == r)


def test_two_disjoint_spheres_follow_the_parallel_axis_theorem():
    r1, r2, d = 0.01, 0.02, 0.05
    g = bs.spheres([[0, 0, 0], [d, 0, 0]], [r1, r2])
    V1, V2 = 4 / 3 * math.pi * r1 ** 3, 4 / 3 * math.pi * r2 ** 3
    com = V2 * d / (V1 + V2)
    assert g.volume == pytest.approx(V1 + V2, rel=0.01)
    assert g.center_of_mass[0] == pytest.approx(com, rel=0.01)
    assert np.allclose(g.center_of_mass[1:], 0.0, atol=1e-9)
    own = 0.4 * (V1 * r1 ** 2 + V2 * r2 ** 2)
    shift = V1 * com ** 2 + V2 * (d - com) ** 2
    assert np.allclose(g.inertia_per_density, np.diag([own, own + shift, own + shift]), rtol=0.01,
                       atol=1e-3 * own)


def test_two_overlapping_spheres_count_their_lens_once():
    R, r, d = 0.02, 0.015, 0.025
    lens = math.pi * (R + r - d) ** 2 * (d * d + 2 * d * r - 3 * r * r + 2 * d * R + 6 * r * R - 3 * R * R) / (12 * d)
    union = 4 / 3 * math.pi * (R ** 3 + r ** 3) - lens
    g = bs.spheres([[0, 0, 0], [0, 0, d]], [R, r])
    assert g.volume < 4 / 3 * math.pi * (R ** 3 + r ** 3) * 0.95
    assert g.volume == pytest.approx(union, rel=0.01)


def test_a_cluster_too_wide_for_the_voxel_cap_still_measures_within_a_percent():
    # 125 touching spheres in a 5 x 5 x 5 cube: the cap sets the voxel (r/h ~ 12, not 32)
    r, n = 0.01, 5
    c = np.stack(np.meshgrid(*[np.arange(n) * 2 * r] * 3, indexing="ij"), -1).reshape(-1, 3)
    g = bs.spheres(c, r)
    V1 = 4 / 3 * math.pi * r ** 3
    assert g.volume == pytest.approx(n ** 3 * V1, rel=0.01)
    assert np.allclose(g.center_of_mass, (n - 1) * r, rtol=1e-9)
    own, shift = 0.4 * V1 * r * r, V1 * ((c - (n - 1) * r) ** 2).sum(axis=0)
    ixx = n ** 3 * own + shift[1] + shift[2]
    assert np.allclose(g.inertia_per_density, np.eye(3) * ixx, rtol=0.01, atol=1e-6 * ixx)


# ---- closed meshes ------------------------------------------------------------------------------

def test_a_box_mesh_has_the_analytic_box_mass_properties():
    g = bs.mesh(BOX_MESH, 0.01)
    V = float(np.prod(BOX_MESH_SIZE))
    assert g.volume == pytest.approx(V, rel=1e-6)  # float32 vertices in the STL
    assert np.allclose(g.center_of_mass, BOX_MESH_CENTRE, atol=1e-8)
    assert np.allclose(g.inertia_per_density, box_inertia(V, *BOX_MESH_SIZE), rtol=1e-5, atol=1e-14)
    # a box that is a whole number of diameters: the box generator's lattice, moved with the mesh
    expected = bs.box(BOX_MESH_SIZE, 0.01).centers + BOX_MESH_CENTRE
    assert len(g.centers) == len(expected) == 30
    order = np.lexsort(g.centers.T), np.lexsort(expected.T)
    assert np.allclose(g.centers[order[0]], expected[order[1]], atol=1e-8)


def test_mesh_scale_scales_mass_properties():
    g = bs.mesh(BOX_MESH, 0.02, scale=2.0)
    V = float(np.prod(2 * BOX_MESH_SIZE))
    assert g.volume == pytest.approx(V, rel=1e-6)
    assert np.allclose(g.center_of_mass, 2 * BOX_MESH_CENTRE, atol=1e-7)
    assert np.allclose(g.inertia_per_density, box_inertia(V, *(2 * BOX_MESH_SIZE)), rtol=1e-5, atol=1e-12)


def test_torus_mesh_spheres_lie_inside_the_tube_and_fast():
    t = time.perf_counter()
    g = bs.mesh(TORUS_MESH, 0.005)
    elapsed = time.perf_counter() - t
    assert elapsed < 1.0, elapsed
    assert len(g.centers) > 50
    # distance of each centre from the tube's core circle, plus the sphere radius: inside the tube
    rho = np.hypot(g.centers[:, 0], g.centers[:, 1])
    core = np.hypot(rho - TORUS_R, g.centers[:, 2])
    assert np.all(core + g.radii <= TORUS_TUBE + 1e-9)
    assert not np.any(rho < TORUS_R - TORUS_TUBE)  # nothing in the hole
    ref = trimesh.load(TORUS_MESH, force="mesh")
    assert g.volume == pytest.approx(ref.volume, rel=1e-9)
    # Pappus for the faceted torus: each polygon's area ratio to its circle, 24 x 12 sections
    def facets(n):
        return n * math.sin(2 * math.pi / n) / (2 * math.pi)
    smooth = 2 * math.pi ** 2 * TORUS_R * TORUS_TUBE ** 2
    assert g.volume == pytest.approx(smooth * facets(24) * facets(12), rel=1e-3)


def tilted_plate(path):
    """A 100 x 100 x 15 mm plate turned 45 degrees about x: its bounding box is 100 x 81 x 81 mm,
    so a sphere of up to 40 mm radius fits the box, while the plate is thinner than 20 mm."""
    plate = trimesh.creation.box([0.1, 0.1, 0.015])
    plate.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 4, [1.0, 0.0, 0.0]))
    plate.export(path)
    return plate


def test_a_mesh_thinner_than_a_sphere_keeps_the_centres_inside(tmp_path):
    plate = tilted_plate(tmp_path / "plate.stl")
    g = bs.mesh(tmp_path / "plate.stl", 0.01)  # no centre is 1 cm from both faces: the centres inside are kept
    assert len(g.centers) == 15 and plate.contains(g.centers).all()
    normal = np.array([0.0, -math.sin(math.pi / 4), math.cos(math.pi / 4)])  # the plate's, turned
    assert np.all(np.abs(g.centers @ normal) < 0.0075)


@pytest.mark.parametrize("size,r", [((0.1, 0.1, 0.1), 0.2), ((0.1, 0.1, 0.1), 0.0501), ((0.1, 0.1, 0.015), 0.01)])
def test_a_sphere_larger_than_the_mesh_is_refused(tmp_path, size, r):
    trimesh.creation.box(size).export(tmp_path / "box.stl")
    with pytest.raises(bs.ShapeError, match="larger than the shape") as err:
        bs.mesh(tmp_path / "box.stl", r)
    assert err.value.key == "sphere_radius" and f"{min(size):g} m" in err.value.reason


def test_a_sphere_as_wide_as_the_mesh_fits(tmp_path):
    trimesh.creation.box([0.1, 0.1, 0.1]).export(tmp_path / "box.stl")
    g = bs.mesh(tmp_path / "box.stl", 0.05)
    np.testing.assert_allclose(g.centers, [[0.0, 0.0, 0.0]], atol=1e-9)


@pytest.mark.parametrize("file,r,key,match", [
    (OPEN_MESH, 0.01, "file", "not a closed surface"),
    (DATA / "no_such_mesh.stl", 0.01, "file", "no such file"),
    (TORUS_MESH, 0.05, "sphere_radius", "larger than the shape: the mesh's bounds are 0.14 x 0.14 x 0.04 m"),
])
def test_bad_meshes_are_refused_naming_the_key(file, r, key, match):
    with pytest.raises(bs.ShapeError, match=match) as err:
        bs.mesh(file, r)
    assert err.value.key == key


def test_a_sphere_that_fits_the_bounds_but_not_the_mesh_is_refused(tmp_path):
    tilted_plate(tmp_path / "plate.stl")
    with pytest.raises(bs.ShapeError, match="falls inside the mesh") as err:
        bs.mesh(tmp_path / "plate.stl", 0.04)
    assert err.value.key == "sphere_radius"


def test_an_inside_out_mesh_is_turned_outward_and_filled(tmp_path):
    m = trimesh.creation.box([0.1, 0.1, 0.1])
    m.invert()
    f = tmp_path / "inverted.stl"
    m.export(f)
    g = bs.mesh(f, 0.01)
    assert g.volume == pytest.approx(1e-3, rel=1e-6) and len(g.centers) == 125
    np.testing.assert_allclose(g.inertia_per_density, box_inertia(1e-3, 0.1, 0.1, 0.1), rtol=1e-5)


def test_unreadable_file_is_refused(tmp_path):
    f = tmp_path / "junk.stl"
    f.write_bytes(b"\x00\x01 not a mesh" * 7)
    with pytest.raises(bs.ShapeError) as err:
        bs.mesh(f, 0.01)
    assert err.value.key == "file"


def test_a_hostile_cluster_costs_bounded_time():
    # 20,000 large overlapping spheres: the grid coarsens to bound the work (~0.6 s, CPU)
    c = np.random.default_rng(0).random((20000, 3)) * 0.1
    t = time.perf_counter()
    g = bs.spheres(c, 1.0)
    assert time.perf_counter() - t < 5.0
    assert g.volume > 4 / 3 * math.pi  # at least one whole sphere


def test_point_triangle_distance_against_the_edges_and_the_face():
    rng = np.random.default_rng(3)
    a, b, c = rng.normal(size=(3, 200, 3))
    p = 2 * rng.normal(size=(200, 3))
    got = bs._point_triangle_distance(p, a, b, c)

    def segment(p, x, y):
        t = np.clip(np.dot(p - x, y - x) / np.dot(y - x, y - x), 0, 1)
        return np.linalg.norm(p - (x + t * (y - x)))
    for i in range(200):
        n = np.cross(b[i] - a[i], c[i] - a[i])
        n /= np.linalg.norm(n)
        q = p[i] - np.dot(p[i] - a[i], n) * n
        on_face = all(np.dot(np.cross(v - u, q - u), n) >= 0
                      for u, v in ((a[i], b[i]), (b[i], c[i]), (c[i], a[i])))
        ref = min(segment(p[i], a[i], b[i]), segment(p[i], b[i], c[i]), segment(p[i], c[i], a[i]))
        if on_face:
            ref = min(ref, abs(np.dot(p[i] - a[i], n)))
        assert got[i] == pytest.approx(ref, rel=1e-9, abs=1e-12)


# ---- meshes that look closed but have no inside -------------------------------------------------

def doubled_triangle(path):
    """A triangle and its reverse: watertight, and encloses nothing."""
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 2\n")
    return path


def projective_plane(path):
    """The 6-vertex triangulation of the real projective plane: every edge on two faces, and no
    winding makes the faces agree (a one-sided closed surface)."""
    rng = np.random.default_rng(5)
    faces = [(1, 2, 3), (1, 3, 4), (1, 4, 5), (1, 5, 6), (1, 6, 2), (2, 3, 5), (3, 4, 6), (4, 5, 2),
             (5, 6, 3), (6, 2, 4)]
    path.write_text("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in 0.1 * rng.random((6, 3)))
                    + "".join(f"f {a} {b} {c}\n" for a, b, c in faces))
    return path


def cube_with_a_flipped_face(path, size=0.1):
    cube = trimesh.creation.box([size] * 3)
    faces = cube.faces.copy()
    faces[3] = faces[3][::-1]
    trimesh.Trimesh(cube.vertices, faces, process=False).export(path)
    return path


def two_cubes_one_inward(path):
    a = trimesh.creation.box([0.1] * 3)
    b = trimesh.creation.box([0.1] * 3)
    b.invert()
    b.apply_translation([0.5, 0.0, 0.0])
    trimesh.util.concatenate([a, b]).export(path)
    return path


def test_a_closed_mesh_of_no_volume_is_refused_without_a_warning(tmp_path, recwarn):
    f = doubled_triangle(tmp_path / "flat2.obj")
    with pytest.raises(bs.ShapeError, match="encloses no volume") as err:
        bs.mesh(f, 0.01)
    assert err.value.key == "file" and str(f) in err.value.reason
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in recwarn]


def test_a_one_sided_closed_mesh_is_refused(tmp_path):
    with pytest.raises(bs.ShapeError, match="cannot be wound consistently") as err:
        bs.mesh(projective_plane(tmp_path / "rp2.obj"), 0.01)
    assert err.value.key == "file"


def test_a_face_wound_against_the_rest_is_turned_and_the_cube_filled(tmp_path):
    g = bs.mesh(cube_with_a_flipped_face(tmp_path / "flip.stl"), 0.01)
    assert g.volume == pytest.approx(1e-3, rel=1e-6)
    np.testing.assert_allclose(g.inertia_per_density, box_inertia(1e-3, 0.1, 0.1, 0.1), rtol=1e-5)
    # the box generator's 5 x 5 x 5 lattice: the flipped face lets no centre out, none in twice
    assert len(g.centers) == 125 and np.all(np.abs(g.centers) + 0.01 <= 0.05 + 1e-7)


def test_a_part_wound_inward_is_turned_outward_as_for_a_collider(tmp_path):
    g = bs.mesh(two_cubes_one_inward(tmp_path / "two.stl"), 0.01)
    assert g.volume == pytest.approx(2e-3, rel=1e-6) and len(g.centers) == 250
    np.testing.assert_allclose(g.center_of_mass, [0.25, 0.0, 0.0], atol=1e-7)  # float32 STL


@pytest.mark.parametrize("text, words", [
    ("v 0 0 0\nv 0.1 0 0\nv nan 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n", "vertex 2 is not finite"),
    ("v 0 0 0\nv 0.1 0 0\nv 0 inf 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n", "vertex 2 is not finite"),
    ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "vertex 0 is not finite"),
    ("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\n", "holds no triangles"),
])
def test_a_mesh_with_a_vertex_not_finite_says_so(tmp_path, text, words):
    (tmp_path / "bad.obj").write_text(text)
    with pytest.raises(bs.ShapeError, match=words) as err:
        bs.mesh(tmp_path / "bad.obj", 0.01)
    assert err.value.key == "file"
