"""The collider shapes' signed distances (kernels/shapes.py) against closed-form geometry, in
both precisions, and a scene holding every kind at once compiles in both."""
import numpy as np
import pytest
import warp as wp

from impetus_ros.physics.kernels.shapes import COLLIDER_KINDS, make_collider_distance

wp.config.quiet = True
KINDS = ("sphere", "box", "capsule", "cylinder")


def distances(precision, kind, size, points, device):
    scalar = wp.float64 if precision == "float64" else wp.float32
    vec3 = wp.types.vector(3, scalar)
    dist = make_collider_distance(precision, KINDS)

    @wp.kernel(module="unique")
    def probe(kind: int, size: vec3, p: wp.array(dtype=vec3), d: wp.array(dtype=scalar),
              n: wp.array(dtype=vec3)):
        i = wp.tid()
        di, ni = dist(kind, p[i], size, wp.uint64(0), 0, scalar(1.0), scalar(1.0e-6))
        d[i] = di
        n[i] = ni

    np_t = np.float64 if precision == "float64" else np.float32
    p = wp.array(points.astype(np_t), dtype=vec3, device=device)
    d = wp.zeros(len(points), dtype=scalar, device=device)
    n = wp.zeros(len(points), dtype=vec3, device=device)
    wp.launch(probe, dim=len(points), inputs=[COLLIDER_KINDS.index(kind), vec3(*size), p, d, n],
              device=device)
    return d.numpy().astype(np.float64), n.numpy().astype(np.float64)


def reference(kind, size, p):
    """Closed-form signed distance and outward normal (numerical gradient of the distance)."""
    def sdf(q):
        if kind == "sphere":
            return np.linalg.norm(q) - size[0]
        if kind == "capsule":
            c = np.array([0.0, 0.0, np.clip(q[2], -size[1], size[1])])
            return np.linalg.norm(q - c) - size[0]
        if kind == "box":
            e = np.abs(q) - size
            return np.linalg.norm(np.maximum(e, 0.0)) + min(e.max(), 0.0)
        rho = np.hypot(q[0], q[1])  # cylinder
        e = np.array([rho - size[0], abs(q[2]) - size[1]])
        return np.linalg.norm(np.maximum(e, 0.0)) + min(e.max(), 0.0)
    h = 1e-6
    g = np.array([(sdf(p + h * a) - sdf(p - h * a)) / (2 * h) for a in np.eye(3)])
    return sdf(p), g / np.linalg.norm(g)


SIZES = {"sphere": (0.2, 0.0, 0.0), "box": (0.3, 0.2, 0.1), "capsule": (0.1, 0.25, 0.0),
         "cylinder": (0.15, 0.2, 0.0)}


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("kind", KINDS)
def test_signed_distance_and_normal_match_the_closed_form(kind, precision, device):
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.6, 0.6, (300, 3))
    size = np.array(SIZES[kind])
    d, n = distances(precision, kind, size, points, device)
    tol = 1e-12 if precision == "float64" else 2e-6
    for p, di, ni in zip(points, d, n):
        ref_d, ref_n = reference(kind, size, p)
        assert di == pytest.approx(ref_d, abs=tol), (kind, p)
        if abs(ref_d) > 1e-3:  # away from edges and the medial planes the normal is unique
            np.testing.assert_allclose(ni, ref_n, atol=1e-3 if precision == "float32" else 1e-5)


MESH = {"name": "scoop", "shape": {"mesh": {"file": "config/meshes/scoop.stl"}}, "position": [0.5, 0, 0.4],
        "mode": "kinematic"}


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("other", [{"sphere": {"radius": 0.05}}, {"capsule": {"radius": 0.05, "length": 0.1}}])
def test_a_mesh_collider_beside_a_sphere_or_a_capsule_steps_in_both_precisions(precision, other, make_world):
    # each shape's distance is a function of its own: their locals cannot clash (in float64 the
    # mesh's float32 vectors once shared a name with the capsule's float64 ones)
    scene = {"world": {"precision": precision, "gravity": [0, 0, -9.81]},
             "particles": [{"position": [0, 0, 0.06], "radius": 0.02}],
             "colliders": [{"name": "other", "shape": other, "position": [0, 0, 0], "mode": "static"}, MESH]}
    world = make_world(scene)
    assert set(world.variant().colliders) == {next(iter(other)), "mesh"}
    world.step(20)
    assert np.isfinite(world.state()["position"]).all()
    assert world.state()["position"][0, 2] > 0.05  # resting on the shape, not through it


def extents(precision, kind, size, bound, quats, device):
    from impetus_ros.physics.kernels.shapes import world_extent
    scalar = wp.float64 if precision == "float64" else wp.float32
    vec3 = wp.types.vector(3, scalar)
    quat = wp.types.quaternion(scalar)

    @wp.kernel(module="unique")
    def probe(kind: int, size: vec3, bound: scalar, q: wp.array(dtype=quat), e: wp.array(dtype=vec3)):
        i = wp.tid()
        e[i] = world_extent(kind, size, bound, q[i])

    np_t = np.float64 if precision == "float64" else np.float32
    q = wp.array(quats.astype(np_t), dtype=quat, device=device)
    e = wp.zeros(len(quats), dtype=vec3, device=device)
    wp.launch(probe, dim=len(quats), inputs=[COLLIDER_KINDS.index(kind), vec3(*size), scalar(bound), q, e],
              device=device)
    return e.numpy().astype(np.float64)


def inside(kind, size, p):
    """Which points (N, 3) of the collider's frame lie in the shape (closed form)."""
    if kind == "sphere":
        return np.linalg.norm(p, axis=1) <= size[0]
    if kind == "capsule":
        c = np.zeros_like(p)
        c[:, 2] = np.clip(p[:, 2], -size[1], size[1])
        return np.linalg.norm(p - c, axis=1) <= size[0]
    if kind == "box":
        return (np.abs(p) <= size).all(axis=1)
    return (np.hypot(p[:, 0], p[:, 1]) <= size[0]) & (np.abs(p[:, 2]) <= size[1])


def rotate(q, p):
    """Points p (N, 3) turned by unit quaternion q (x y z w)."""
    u, w = q[:3], q[3]
    return p + 2.0 * np.cross(u, np.cross(u, p) + w * p)


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("kind", KINDS)
def test_the_world_box_holds_the_posed_shape_and_no_more(kind, precision, device):
    # the step's first test keeps a particle only inside this box (grown by its radius): a box
    # too small loses contacts, one as loose as the bounding sphere saves nothing
    rng = np.random.default_rng(7)
    size = np.array(SIZES[kind])
    bound = {"sphere": size[0], "box": np.linalg.norm(size), "capsule": size[0] + size[1],
             "cylinder": np.hypot(size[0], size[1])}[kind]
    quats = rng.normal(size=(12, 4))
    quats[0] = [0.0, 0.0, 0.0, 1.0]
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    e = extents(precision, kind, size, bound, quats, device)
    cloud = rng.uniform(-bound, bound, (60000, 3))
    cloud = cloud[inside(kind, size, cloud)]
    tol = 1e-12 if precision == "float64" else 1e-6
    for q, ek in zip(quats, e):
        reach = np.abs(rotate(q, cloud)).max(axis=0)
        assert (reach <= ek + tol).all(), (kind, q, reach, ek)
        assert (ek <= bound * (1 + 2e-5)).all()
        assert (ek <= reach + 0.05 * bound).all(), (kind, q, reach, ek)  # tight, not the sphere's
    if kind == "box":
        np.testing.assert_allclose(e[0], size, rtol=0, atol=2e-5 * bound)  # unturned: the half edges
