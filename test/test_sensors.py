"""Depth cameras and height maps against geometry: a plane, a sphere, a box, a mesh, a body and a
bed whose surfaces are known exactly, and the pinhole model's projection of a known point."""
import math
import re
from pathlib import Path

import numpy as np
import pytest

from impetus_ros.physics import SceneError, load_scene, quaternions
from impetus_ros.sensors.poses import BODY_TO_OPTICAL, optical_quaternion

CONFIG = Path(__file__).parents[1] / "config"
FLOOR = [{"normal": [0, 0, 1], "offset": 0.0}]
DOWN = quaternions.from_matrix(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float))  # x forward -> -z
TURN = [0.0, 0.0, 1.0, 0.0]  # 180 deg about z: x forward -> -x


def scene(particles=(), **extra):
    s = {"world": {"gravity": [0, 0, 0]}, "planes": extra.pop("planes", []), "particles": list(particles)}
    s.update(extra)
    return s


def pixel_rays(width, height, fov):
    """Unit rays of every pixel in the optical frame, as the pinhole model with K has them."""
    f = 0.5 * width / math.tan(0.5 * fov)
    u, v = np.meshgrid(np.arange(width), np.arange(height))
    rays = np.stack([(u - 0.5 * (width - 1)) / f, (v - 0.5 * (height - 1)) / f, np.ones(u.shape)], -1)
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def test_a_camera_facing_a_plane_reads_its_distance_at_every_pixel(make_world):
    d = 0.7
    w = make_world(scene([{"position": [5, 5, 5], "radius": 0.01}], planes=FLOOR))
    depth = w.render_depth([0.1, -0.2, d], DOWN, width=33, height=21, horizontal_fov=1.2)
    np.testing.assert_allclose(depth, d, rtol=2e-6)
    # the range along each ray is d / cos of its angle from the axis
    rays = pixel_rays(33, 21, 1.2)
    points = depth[..., None] * rays / rays[..., 2:3]
    np.testing.assert_allclose(np.linalg.norm(points, axis=-1), d / rays[..., 2], rtol=2e-6)


def test_a_tilted_camera_sees_the_plane_where_its_rays_meet_it(make_world):
    """45 deg down from 1 m up: every pixel's point (depth along the axis, unprojected through K)
    lies on the floor, and the pixels whose rays point up see nothing (NaN)."""
    w = make_world(scene([{"position": [5, 5, 5], "radius": 0.01}], planes=FLOOR))
    pitch = quaternions.from_matrix(np.array([[math.cos(-math.pi / 4), 0, math.sin(-math.pi / 4)], [0, 1, 0],
                                              [-math.sin(-math.pi / 4), 0, math.cos(-math.pi / 4)]]).T)
    eye = np.array([0.0, 0.0, 1.0])
    depth = w.render_depth(eye, pitch, width=41, height=31, horizontal_fov=1.9, far=50.0)
    rays = pixel_rays(41, 31, 1.9)
    _, rot = optical_frame_of(eye, pitch)
    world_rays = rays @ rot.T
    hit = np.isfinite(depth)
    points = eye + (depth[..., None] / rays[..., 2:3]) * world_rays
    np.testing.assert_allclose(points[hit][:, 2], 0.0, atol=2e-5)
    reach = -1.0 / np.minimum(world_rays[..., 2], -1e-12) * rays[..., 2]  # depth the floor is at
    assert np.array_equal(hit, (world_rays[..., 2] < 0) & (reach <= 50.0))
    assert hit.any() and (~hit).any()


def optical_frame_of(x, q):
    from impetus_ros.sensors.poses import optical_frame
    return optical_frame(x, q)


def test_a_sphere_reads_its_distance_less_its_radius_at_the_centre_pixel(make_world):
    r, dist = 0.05, 0.8
    w = make_world(scene([{"position": [0.3, 0.2, 0.4], "radius": r}]))
    depth = w.render_depth([0.3 + dist, 0.2, 0.4], TURN, width=31, height=25, horizontal_fov=0.6)
    assert depth[12, 15] == pytest.approx(dist - r, rel=1e-5)
    # and exactly where the ray of each pixel meets it (the sphere's near side)
    rays = pixel_rays(31, 25, 0.6)
    b = dist * rays[..., 2]  # centre on the axis at dist: |t d - c|^2 = r^2
    disc = b ** 2 - (dist ** 2 - r ** 2)
    expected = np.where(disc >= 0, (b - np.sqrt(np.maximum(disc, 0))) * rays[..., 2], np.nan)
    inside = disc > 1e-4  # away from the silhouette, where a pixel may just hit or miss
    np.testing.assert_allclose(depth[inside], expected[inside], rtol=1e-5)
    assert np.isnan(depth[disc < -1e-4]).all()


def test_a_known_point_lands_on_the_pixel_the_pinhole_model_gives(make_world):
    """A small sphere off the axis: K [R^T (p - eye)] is the pixel that sees it."""
    p = np.array([0.13, -0.06, 0.02])
    w = make_world(scene([{"position": list(p), "radius": 0.012}]))
    eye, q = np.array([0.0, 0.0, 0.6]), DOWN
    width, height, fov = 160, 120, 1.0
    depth = w.render_depth(eye, q, width=width, height=height, horizontal_fov=fov)
    from impetus_ros.physics.scene.sensors import depth_camera_spec
    k = depth_camera_spec({"width": width, "height": height, "horizontal_fov": fov}, "camera").intrinsics()
    _, rot = optical_frame_of(eye, q)
    local = rot.T @ (p - eye)
    u, v = (k @ local)[:2] / local[2]
    rows, cols = np.nonzero(np.isfinite(depth))
    assert len(rows) > 4
    assert np.mean(cols) == pytest.approx(u, abs=0.5) and np.mean(rows) == pytest.approx(v, abs=0.5)
    assert local[2] - 0.012 <= np.nanmin(depth) <= local[2]


def test_near_and_far_cut_the_range(make_world):
    w = make_world(scene([{"position": [5, 5, 5], "radius": 0.01}], planes=FLOOR))
    assert np.isnan(w.render_depth([0, 0, 0.5], DOWN, width=4, height=4, near=0.6)).all()
    assert np.isnan(w.render_depth([0, 0, 0.5], DOWN, width=4, height=4, far=0.4)).all()
    np.testing.assert_allclose(w.render_depth([0, 0, 0.5], DOWN, width=4, height=4, near=0.4, far=0.6), 0.5,
                               rtol=1e-6)


def test_colliders_and_bodies_are_seen_where_they_are(make_world):
    """A box collider's top, a mesh collider (the scoop) and a rigid body's spheres in the
    height map; the camera's centre pixel on the box reads the distance to its face."""
    w = make_world(scene(
        [{"position": [0.25, 0.25, 0.01], "radius": 0.01}], planes=FLOOR,
        colliders=[{"name": "block", "shape": {"box": {"size": [0.1, 0.1, 0.04]}}, "position": [-0.2, 0, 0.02]},
                   {"name": "drum", "shape": {"cylinder": {"radius": 0.03, "length": 0.2}},
                    "position": [0.0, 0.2, 0.05], "orientation": [0.7071068, 0, 0, 0.7071068]}],
        bodies=[{"box": {"size": [0.06, 0.06, 0.06], "sphere_radius": 0.01}, "position": [0.2, -0.2, 0.1]}]))
    h = w.height_map([-0.3, -0.3], [0.3, 0.3], 0.01)
    xs = -0.3 + 0.005 + 0.01 * np.arange(60)
    col = lambda x: int(np.argmin(np.abs(xs - x)))  # noqa: E731
    assert h[col(0.0), col(-0.2)] == pytest.approx(0.04, abs=1e-6)         # the box's top
    xc = xs[col(0.0)]  # the drum lies along y, its top line over x = 0
    assert h[col(0.2), col(0.0)] == pytest.approx(0.05 + math.sqrt(0.03 ** 2 - xc ** 2), abs=1e-6)
    spheres = w.body_spheres()
    over = brute_heights(spheres["position"], 0.01, xs[[col(0.2)]], xs[[col(-0.2)]])[0, 0]
    assert h[col(-0.2), col(0.2)] == pytest.approx(over, abs=1e-6)         # the body's spheres
    assert over > spheres["position"][:, 2].max()
    assert h[col(0.1), col(-0.1)] == 0.0                                   # the floor
    depth = w.render_depth([-0.2, 0, 0.5], DOWN, width=5, height=5, horizontal_fov=0.2)
    assert depth[2, 2] == pytest.approx(0.46, rel=1e-5)


def test_a_mesh_collider_is_seen(make_world):
    s = load_scene(scene([{"position": [0.5, 0.5, 0.01], "radius": 0.01}],
                         colliders=[{"name": "scoop", "shape": {"mesh": {"file": "meshes/scoop.stl"}},
                                     "position": [0, 0, 0.1]}]),
                   base_dir=CONFIG)
    w = make_world(s)
    spec = w.collider_specs[0]
    corners = spec.vertices + [0, 0, 0.1]
    h = w.height_map(corners.min(0)[:2] + 0.002, corners.max(0)[:2] - 0.002, 0.004, floor=-1.0)
    assert h.max() == pytest.approx(corners[:, 2].max(), abs=1e-5)  # the rim
    assert (h > -1.0).all()                                          # every column over the scoop meets it


def hex_bed(r, half, layers=2):
    """Close-packed layers (A, B, A, ...) resting on z = 0 over [-half, half]^2."""
    rows = []
    dz = 2.0 * r * math.sqrt(2.0 / 3.0)
    for k in range(layers):
        ox, oy = (r, r / math.sqrt(3.0)) if k % 2 else (0.0, 0.0)
        for j, yy in enumerate(np.arange(-half, half, r * math.sqrt(3.0))):
            for xx in np.arange(-half, half, 2.0 * r):
                rows.append([xx + ox + (r if j % 2 else 0.0), yy + oy, r + k * dz])
    return np.array(rows)


def brute_heights(x, r, xs, ys):
    """The highest sphere surface over each (y, x) cell centre, by every sphere."""
    cx, cy = np.meshgrid(xs, ys)
    d2 = (cx[..., None] - x[:, 0]) ** 2 + (cy[..., None] - x[:, 1]) ** 2
    z = np.where(d2 <= r * r, x[:, 2] + np.sqrt(np.maximum(r * r - d2, 0.0)), -np.inf)
    return z.max(axis=-1)


def test_a_height_map_of_a_bed_is_every_sphere_s_surface_and_its_top_within_a_radius(make_world):
    """Two close-packed layers: each cell is the highest sphere surface over its centre (by every
    sphere), and the map's mean lies within one radius of the bed's top."""
    r = 0.01
    x = hex_bed(r, 0.1)
    s = load_scene(scene([{"position": [0, 0, 0], "radius": r}], planes=FLOOR)).with_particles(x, r)
    w = make_world(s)
    h = w.height_map([-0.07, -0.07], [0.07, 0.07], 0.0035)
    xs = -0.07 + 0.00175 + 0.0035 * np.arange(h.shape[1])
    ref = np.maximum(brute_heights(x, r, xs, xs), 0.0)
    np.testing.assert_allclose(h, ref, atol=2e-6)
    top = x[:, 2].max() + r
    assert top - r < h.mean() <= top


def test_a_depth_image_of_a_bed_is_the_nearest_sphere_of_every_ray(make_world):
    """Random grains seen from above at a slant: each pixel against every sphere (brute force)."""
    rng = np.random.default_rng(3)
    x = rng.uniform([-0.1, -0.1, 0.0], [0.1, 0.1, 0.05], (600, 3))
    r = rng.uniform(0.004, 0.012, 600)
    s = load_scene(scene([{"position": [0, 0, 0], "radius": 0.01}])).with_particles(x, r)
    w = make_world(s)
    tilt = quaternions.from_matrix(np.array([[0.6, 0, 0.8], [0, 1, 0], [-0.8, 0, 0.6]]))  # x forward, 53 deg down
    eye = np.array([-0.15, 0.02, 0.25])
    depth = w.render_depth(eye, tilt, width=48, height=36, horizontal_fov=1.2)
    rays = pixel_rays(48, 36, 1.2)
    _, rot = optical_frame_of(eye, tilt)
    d = rays @ rot.T
    oc = eye - x
    b = np.einsum("hwk,nk->hwn", d, oc)
    disc = b ** 2 - (np.sum(oc * oc, 1) - r * r)
    t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    t = np.where(t > 0, t, np.inf).min(axis=-1)
    ref = np.where(np.isfinite(t), t * rays[..., 2], np.nan)
    np.testing.assert_allclose(depth, ref, rtol=1e-4)
    assert np.isfinite(depth).mean() > 0.3


def test_planes_that_slope_have_their_exact_height_walls_none(make_world):
    slope = [{"normal": [-0.3, 0.0, 1.0], "offset": 0.0}, {"normal": [1.0, 0.0, 0.0], "offset": 0.5}]
    w = make_world(scene([{"position": [5, 5, 5], "radius": 0.01}], planes=slope))
    h = w.height_map([-0.4, -0.1], [0.4, 0.1], 0.05)
    xs = -0.4 + 0.025 + 0.05 * np.arange(16)
    np.testing.assert_allclose(h, np.broadcast_to(0.3 * xs, h.shape), atol=1e-6)


def test_a_camera_attached_to_a_collider_moves_with_it(make_world):
    w = make_world(scene(
        [{"position": [0, 0, 0.01], "radius": 0.01}], planes=FLOOR,
        colliders=[{"name": "arm", "shape": {"sphere": {"radius": 0.01}}, "position": [0, 0, 0.5],
                    "mode": "kinematic"}],
        sensors=[{"name": "wrist", "depth_camera": {"width": 8, "height": 6, "horizontal_fov": 0.5},
                  "position": [0, 0, -0.05], "orientation": list(DOWN), "rate_hz": 10, "attach_to": "arm"}]))
    assert w.sensor_image("wrist") == pytest.approx(np.full((6, 8), 0.45), rel=1e-5)
    w.set_collider_pose("arm", [0.3, 0.0, 0.8], [0, 0, 0.3826834, 0.9238795])
    x, q = w.sensors.pose("wrist")
    np.testing.assert_allclose(x, [0.3, 0.0, 0.75], atol=1e-7)
    np.testing.assert_allclose(w.sensor_image("wrist"), 0.75, rtol=1e-5)


def test_a_collider_moved_between_renders_is_seen_where_it_now_is(make_world):
    """The colliders' part of the geometry is kept while no collider moves: a pose set between two
    renders, with no step between them, must still show."""
    w = make_world(scene(
        [{"position": [5, 5, 5], "radius": 0.01}], planes=FLOOR,
        colliders=[{"name": "block", "shape": {"box": {"size": [0.1, 0.1, 0.04]}}, "position": [-0.2, 0, 0.02],
                    "mode": "kinematic"}]))
    look = dict(width=5, height=5, horizontal_fov=0.05)
    assert w.render_depth([0.2, 0.0, 1.0], DOWN, **look)[2, 2] == pytest.approx(1.0, rel=1e-6)
    assert w.height_map([0.15, -0.05], [0.25, 0.05], 0.1)[0, 0] == pytest.approx(0.0, abs=1e-6)
    w.set_collider_pose("block", [0.2, 0.0, 0.02])
    assert w.render_depth([0.2, 0.0, 1.0], DOWN, **look)[2, 2] == pytest.approx(0.96, rel=1e-5)
    assert w.height_map([0.15, -0.05], [0.25, 0.05], 0.1)[0, 0] == pytest.approx(0.04, rel=1e-5)


def test_a_camera_s_points_are_its_depths_unprojected_and_lie_on_what_it_sees(make_world):
    """The organized cloud of a tilted camera over a floor: each pixel's point is its depth along
    the pinhole ray, and in the world it lies on the floor; pixels without a return are NaN."""
    pitch = quaternions.from_matrix(np.array([[math.cos(-0.6), 0, math.sin(-0.6)], [0, 1, 0],
                                              [-math.sin(-0.6), 0, math.cos(-0.6)]]).T)
    w = make_world(scene(
        [{"position": [5, 5, 5], "radius": 0.01}], planes=FLOOR,
        sensors=[{"name": "tilt", "depth_camera": {"width": 24, "height": 18, "horizontal_fov": 1.6,
                                                    "far": 20.0},
                  "position": [0.1, 0.2, 0.7], "orientation": list(pitch), "rate_hz": 10}]))
    depth, points = w.sensor_image("tilt"), w.sensor_points("tilt")
    assert points.shape == (18, 24, 3) and points.dtype == np.float32
    rays = pixel_rays(24, 18, 1.6)
    hit = np.isfinite(depth)
    assert hit.any() and (~hit).any()
    np.testing.assert_array_equal(np.isfinite(points).all(-1), hit)
    assert np.isnan(points[~hit]).all()
    np.testing.assert_allclose(points[hit], (depth[..., None] * rays / rays[..., 2:3])[hit], rtol=1e-6)
    eye, rot = optical_frame_of([0.1, 0.2, 0.7], pitch)
    world_points = points[hit] @ rot.T + eye
    np.testing.assert_allclose(world_points[:, 2], 0.0, atol=3e-5)
    with pytest.raises(KeyError, match="no depth camera named 'bed'"):
        w.sensor_points("bed")


def test_the_optical_frame_looks_along_the_camera_body_x():
    _, q = optical_quaternion([0, 0, 0], DOWN)
    m = quaternions.to_matrix(q)
    np.testing.assert_allclose(m[:, 2], [0, 0, -1], atol=1e-12)  # optical z: the body's x, here down
    np.testing.assert_allclose(BODY_TO_OPTICAL @ [0, 0, 1], [1, 0, 0])  # optical z is body x


def test_float64_worlds_render_the_same(make_world):
    base = scene([{"position": [0, 0, 0.1], "radius": 0.05}], planes=FLOOR)
    images = []
    for precision in ("float32", "float64"):
        s = dict(base, world={"gravity": [0, 0, 0], "precision": precision})
        images.append(make_world(s).render_depth([0, 0, 1.0], DOWN, width=15, height=11, horizontal_fov=0.4))
    np.testing.assert_allclose(images[0], images[1], rtol=1e-6)
    assert images[0][5, 7] == pytest.approx(0.85, rel=1e-5)


HMAP = {"lower": [0, 0], "upper": [1, 1], "resolution": 0.1}
CAM = {"width": 4, "height": 4, "horizontal_fov": 1}


@pytest.mark.parametrize("sensor, where", [
    ({"name": "a b", "rate_hz": 1, "height_map": HMAP}, "sensors[0].name"),
    ({"name": "a", "height_map": HMAP}, "sensors[0].rate_hz"),
    ({"name": "a", "rate_hz": 0, "height_map": HMAP}, "sensors[0].rate_hz"),
    ({"name": "a", "rate_hz": 1, "height_map": {"lower": [0, 0], "upper": [1, 1], "resolution": 1e-6}},
     "sensors[0].height_map.resolution"),
    ({"name": "a", "rate_hz": 1, "height_map": HMAP,
      "position": [0, 0, 1]}, "sensors[0].position"),
    ({"name": "a", "rate_hz": 1, "depth_camera": dict(CAM, horizontal_fov=3.1), "position": [0, 0, 0]},
     "sensors[0].depth_camera.horizontal_fov"),
    ({"name": "a", "rate_hz": 1, "depth_camera": {"width": 4, "height": 4, "horizontal_fov": 1, "near": 2, "far": 1},
      "position": [0, 0, 0]}, "sensors[0].depth_camera.far"),
    ({"name": "a", "rate_hz": 1, "depth_camera": CAM, "position": [0, 0, 0],
      "attach_to": "nothing"}, "sensors[0].attach_to"),
    ({"name": "a", "rate_hz": 1, "depth_camera": CAM, "position": [0, 0, 0],
      "attach_to": {"body": 0}}, "sensors[0].attach_to.body"),
    ({"name": "a", "rate_hz": 1, "depth_camera": CAM}, "sensors[0].position"),
])
def test_bad_sensors_are_refused_with_their_key_path(sensor, where):
    with pytest.raises(SceneError, match="^" + re.escape(where) + ": "):
        load_scene(scene([{"position": [0, 0, 0], "radius": 0.01}], sensors=[sensor]))


def test_a_field_of_view_in_degrees_is_refused_as_such_and_ranges_have_units():
    for fov, said in ((60, "is in radians (1 to 170 degrees: 0.017453 .. 2.9671), got 60: 60 degrees is 1.047"),
                      (3.1, "must be <= 2.96706 rad, got 3.1")):
        with pytest.raises(SceneError, match=re.escape(said)):
            load_scene(scene(sensors=[{"name": "a", "rate_hz": 1, "position": [0, 0, 0],
                                       "depth_camera": dict(CAM, horizontal_fov=fov)}]))
    with pytest.raises(SceneError, match=re.escape("near: must be > 0 m, got 0")):
        load_scene(scene(sensors=[{"name": "a", "rate_hz": 1, "position": [0, 0, 0],
                                   "depth_camera": dict(CAM, near=0)}]))


def test_two_sensors_of_one_name_are_refused():
    item = {"name": "cam", "rate_hz": 1, "height_map": HMAP}
    with pytest.raises(SceneError, match=r"sensors\[1\].name: duplicate name 'cam': sensors\[0\]"):
        load_scene(scene([{"position": [0, 0, 0], "radius": 0.01}], sensors=[item, item]))


def test_render_depth_refuses_a_bad_camera(make_world):
    w = make_world(scene([{"position": [0, 0, 0], "radius": 0.01}]))
    with pytest.raises(ValueError, match=r"render_depth.width: must be >= 2"):
        w.render_depth([0, 0, 1], width=1)
    with pytest.raises(KeyError, match="no sensor named 'front'"):
        w.sensor_image("front")


def test_render_depth_takes_any_non_zero_quaternion_and_refuses_a_bad_pose(make_world):
    w = make_world(scene([{"position": [0, 0, 0], "radius": 0.1}]))
    unit = w.render_depth([0, 0, 1], DOWN, width=5, height=5)
    np.testing.assert_array_equal(w.render_depth([0, 0, 1], 2.5 * DOWN, width=5, height=5), unit)
    assert unit[2, 2] == pytest.approx(0.9, rel=1e-6)
    for pose, what in ((([0, 0, 1], [0, 0, 0, 0]), "non-zero quaternion"),
                       (([np.nan, 0, 1], DOWN), "position must be finite"),
                       (([0, 0, 1], [np.nan, 0, 0, 1]), "orientation must be finite"),
                       (([0, 0], DOWN), "position must be 3 numbers"),
                       (([0, 0, 2e4], DOWN), r"position\[2\]")):
        with pytest.raises(ValueError, match=what):
            w.render_depth(*pose, width=5, height=5)
    with pytest.raises(ValueError, match=r"height_map.resolution: 1e-310 m makes more than"):
        w.height_map([-1, -1], [1, 1], 1e-310)
    with pytest.raises(ValueError, match=r"height_map.lower: must be a list of 2 numbers"):
        w.height_map(0, [1, 1], 0.1)


def test_sensors_see_a_body_where_it_was_put(make_world):
    w = make_world(scene([{"position": [5, 5, 5], "radius": 0.01}],
                         bodies=[{"spheres": {"centers": [[0, 0, 0]], "radii": [0.1]}, "position": [0, 0, 0],
                                  "density": 500.0}]))
    assert w.render_depth([0, 0, 1], DOWN, width=3, height=3)[1, 1] == pytest.approx(0.9, rel=1e-6)
    w.set_body_pose(0, [0, 0, 0.5])
    assert w.render_depth([0, 0, 1], DOWN, width=3, height=3)[1, 1] == pytest.approx(0.4, rel=1e-6)
    assert w.height_map([-0.05, -0.05], [0.05, 0.05], 0.1)[0, 0] == pytest.approx(0.6, rel=1e-6)
