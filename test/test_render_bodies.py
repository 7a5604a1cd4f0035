"""impetus-bag render draws the rigid bodies of `particles/markers` ("bodies" namespace, written by
the node's own encoder): a rotated box and a cylinder land on the pixels that ray-solid geometry
(in numpy, from the quaternion's own formula) says, in their markers' colours, with a shadow and
nothing outside their silhouettes; the spheres of a World's sphere-cluster body are drawn where the
World puts them; frames take the latest markers stamped at or before them."""
from dataclasses import replace

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from impetus_ros.bag import render as bag_render
from impetus_ros.bag.recorder import TYPESTORE
from impetus_ros.render.camera import Camera
from impetus_ros.render.renderer import LIGHT, Renderer
from impetus_ros.wire.marker_types import CUBE, CYLINDER
from impetus_ros.wire.markers import ShapeMarker, marker_array, plane_markers, speed_colors
from impetus_ros.wire.pose_array import pose_array
from impetus_ros.wire.stamp import split_stamp

W, H = 240, 160
CAM = Camera(eye=(0.0, -0.9, 0.45), target=(0.0, 0.0, 0.08), width=W, height=H, fov_deg=40.0)
R = 0.02
GRAINS = np.array([[0.30, 0.30, R], [0.26, 0.30, R], [0.30, 0.26, R]])  # out of the bodies' way
FLOOR = np.array([[0.0, 0.0, 1.0, 0.0]])
BOX_Q = np.array([0.2, 0.1, 0.3, 0.9]) / np.linalg.norm([0.2, 0.1, 0.3, 0.9])
BOX = ShapeMarker("bodies", 0, CUBE, (-0.12, 0.0, 0.12, *BOX_Q), (0.16, 0.10, 0.08), (0.95, 0.45, 0.10, 1.0))
CYL_Q = np.array([np.sin(0.35), 0.0, 0.0, np.cos(0.35)])  # 40 degrees about x
CYL = ShapeMarker("bodies", 1, CYLINDER, (0.14, 0.02, 0.10, *CYL_Q), (0.10, 0.10, 0.12), (0.25, 0.85, 0.30, 1.0))


def rotate(q, v):
    """v rotated by the unit quaternion q (x y z w): v + 2w (u x v) + 2 u x (u x v)."""
    u, w = np.asarray(q[:3], float), float(q[3])
    return v + 2.0 * w * np.cross(u, v) + 2.0 * np.cross(u, np.cross(u, v))


def write_bag(path, steps):
    """poses of GRAINS and markers with `bodies` at each (t, bodies) of steps; the markers are
    logged before the poses of their stamp, as a node that publishes them first would."""
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(GRAINS), 1))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        poses = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray", typestore=TYPESTORE)
        markers = w.add_connection("/particles/markers", "visualization_msgs/msg/MarkerArray",
                                   typestore=TYPESTORE)
        for i, (t, bodies) in enumerate(steps):
            stamp, log = split_stamp(t), 1_700_000_000_000_000_000 + i * 10_000_000
            w.write(markers, log, marker_array(stamp, "world", GRAINS, 2 * R,
                                               speed_colors(np.zeros(len(GRAINS))),
                                               [*bodies, *plane_markers(FLOOR, 1.0)]))
            w.write(poses, log + 1, pose_array(stamp, "world", GRAINS, quats))
    return path


@pytest.fixture(scope="module")
def pictures(tmp_path_factory):
    """(the render at t = 0 with the bodies, the same without them)."""
    bag = write_bag(tmp_path_factory.mktemp("bodies") / "run", [(0.0, [BOX, CYL]), (0.1, [BOX, CYL])])
    s = bag_render.survey(bag)
    frame = next(bag_render.scene_frames(bag, s, np.array([0.0]), s.radius, "speed", 1.0))
    assert [b.kind for b in frame.solids] == ["box", "cylinder"]
    renderer = Renderer(W, H, "cpu", extent=(s.lower, s.upper))
    return renderer.render(frame, CAM), renderer.render(replace(frame, solids=[]), CAM)


def ray(x, y):
    """The unit ray through pixel (x, y)'s centre, as the kernel casts it."""
    forward, right, up = CAM.basis()
    sx = (2 * (x + 0.5) / W - 1) * CAM.tan_half_fov * CAM.aspect
    sy = (1 - 2 * (y + 0.5) / H) * CAM.tan_half_fov
    d = forward + sx * right + sy * up
    return d / np.linalg.norm(d)


def hits_box(o, d, marker, grow=1.0):
    """Whether the ray (from o, along d) meets the box `marker` scaled by `grow`: slabs in the box
    frame (the ray turned by the inverse quaternion)."""
    centre, q = np.array(marker.pose[:3]), np.array(marker.pose[3:])
    q_inv = q * [-1, -1, -1, 1]
    lo, ld = rotate(q_inv, o - centre), rotate(q_inv, d)
    half = grow * np.array(marker.scale) / 2
    with np.errstate(divide="ignore"):
        a, b = (-half - lo) / ld, (half - lo) / ld
    near, far = np.minimum(a, b).max(), np.maximum(a, b).min()
    return bool(near <= far and far > 0)


def hits_cylinder(o, d, marker, grow=1.0):
    """Whether the ray meets the capped cylinder `marker` (axis = its z) scaled by `grow`: the
    ray's span inside the infinite cylinder, cut by the span between the caps."""
    centre, q = np.array(marker.pose[:3]), np.array(marker.pose[3:])
    q_inv = q * [-1, -1, -1, 1]
    lo, ld = rotate(q_inv, o - centre), rotate(q_inv, d)
    r, h = grow * marker.scale[0] / 2, grow * marker.scale[2] / 2
    a, b, c = ld[:2] @ ld[:2], lo[:2] @ ld[:2], lo[:2] @ lo[:2] - r * r
    if b * b - a * c < 0:
        return False
    root = np.sqrt(b * b - a * c)
    side = ((-b - root) / a, (-b + root) / a)
    with np.errstate(divide="ignore"):
        caps = sorted(((-h - lo[2]) / ld[2], (h - lo[2]) / ld[2]))
    near, far = max(side[0], caps[0]), min(side[1], caps[1])
    return bool(near <= far and far > 0)


def misses_sphere(o, d, centre, radius):
    oc = np.asarray(centre) - o
    along = max(oc @ d, 0.0)
    return np.linalg.norm(oc - along * d) > radius


def shading_of(pixel, rgba):
    """(a, b, residual): the pixel, back in linear light, as a * the marker's colour (diffuse and
    ambient light) + b * white (the highlight), fitted by least squares."""
    lin = (np.asarray(pixel, float) / 255.0) ** 2.2
    basis = np.stack([np.asarray(rgba[:3], float) ** 2.2, np.ones(3)], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, lin, rcond=None)
    return a, b, float(np.linalg.norm(basis @ [a, b] - lin))


def is_colour(pixel, rgba):
    """Shaded marker colour (at least the ambient light's share of it) plus a little white."""
    a, b, residual = shading_of(pixel, rgba)
    return a > 0.2 and b > -0.02 and residual < 0.01


def shows_none_of(pixel, rgba):
    """Nothing of that colour: floor, sky or another body."""
    a, b, residual = shading_of(pixel, rgba)
    return a < 0.1 or residual > 0.03


def at(img, xy):
    x, y = np.round(xy).astype(int)
    return img[y, x]


def silhouette(marker):
    """The box's 8 corners projected, and the convex hull of them (the silhouette's corners)."""
    centre, q = np.array(marker.pose[:3]), np.array(marker.pose[3:])
    half = np.array(marker.scale) / 2
    corners = np.array([centre + rotate(q, half * s) for s in np.array(np.meshgrid(
        [-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T])
    px = CAM.project(corners)[0]
    return px, convex_hull(px)


def convex_hull(points):
    """Andrew's monotone chain: the hull's vertices, counter-clockwise, no collinear ones."""
    pts = sorted(map(tuple, points))

    def turn(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 1e-9:
                out.pop()
            out.append(p)
        return out[:-1]
    return np.array(half(pts) + half(pts[::-1]))


def test_box_and_cylinder_centres_show_their_marker_colours(pictures):
    img, empty = pictures
    for marker in (BOX, CYL):
        xy = CAM.project(np.array(marker.pose[:3]))[0][0]
        assert 0 <= xy[0] < W and 0 <= xy[1] < H
        assert is_colour(at(img, xy), marker.color), (marker.mtype, at(img, xy))
        assert shows_none_of(at(empty, xy), marker.color)
    # each is its own colour, not the other's
    assert shows_none_of(at(img, CAM.project(np.array(BOX.pose[:3]))[0][0]), CYL.color)


def test_the_rotated_box_silhouette_turns_where_its_projected_corners_are(pictures):
    img, _ = pictures
    px, hull = silhouette(BOX)
    assert 4 <= len(hull) <= 6
    assert np.ptp(hull[:, 0]) > 40  # big enough that 3 pixels in or out is clearly in or out
    inner = hull.mean(axis=0)
    for v in hull:
        towards = (inner - v) / np.linalg.norm(inner - v)
        assert is_colour(at(img, v + 3.0 * towards), BOX.color), v
        assert shows_none_of(at(img, v - 3.0 * towards), BOX.color), v


def test_every_pixel_around_the_box_agrees_with_ray_box_geometry(pictures):
    """Box colour where the ray meets the box (shrunk by 1 %), none where it misses it (grown by
    1 %); rays grazing an edge in between are not judged."""
    img, _ = pictures
    px, _ = silhouette(BOX)
    (x0, y0), (x1, y1) = np.floor(px.min(0)).astype(int) - 4, np.ceil(px.max(0)).astype(int) + 4
    eye = np.asarray(CAM.eye)
    judged = {True: 0, False: 0}
    for y in range(max(y0, 0), min(y1, H - 1) + 1):
        for x in range(max(x0, 0), min(x1, W - 1) + 1):
            d = ray(x, y)
            if hits_box(eye, d, BOX, 0.99):
                assert is_colour(img[y, x], BOX.color), (x, y, img[y, x])
                judged[True] += 1
            elif not hits_box(eye, d, BOX, 1.01):
                assert shows_none_of(img[y, x], BOX.color), (x, y, img[y, x])
                judged[False] += 1
    assert judged[True] > 800 and judged[False] > 500, judged


def test_every_pixel_around_the_cylinder_agrees_with_ray_cylinder_geometry(pictures):
    """As for the box: side and cap, tilted 40 degrees towards the camera."""
    img, _ = pictures
    centre = CAM.project(np.array(CYL.pose[:3]))[0][0]
    judged = {True: 0, False: 0}
    eye = np.asarray(CAM.eye)
    for y in range(int(centre[1]) - 30, int(centre[1]) + 31):
        for x in range(int(centre[0]) - 30, int(centre[0]) + 31):
            d = ray(x, y)
            if hits_cylinder(eye, d, CYL, 0.99):
                assert is_colour(img[y, x], CYL.color), (x, y, img[y, x])
                judged[True] += 1
            elif not hits_cylinder(eye, d, CYL, 1.01) and not hits_box(eye, d, BOX, 1.01):
                assert shows_none_of(img[y, x], CYL.color), (x, y, img[y, x])
                judged[False] += 1
    assert judged[True] > 500 and judged[False] > 500, judged


def test_just_outside_the_silhouette_is_the_floor_or_sky_as_without_bodies(pictures):
    """Pixels 2.5 px outside the box's silhouette corners whose floor point no body shadows
    (towards the light: clear of the grown box and the cylinder's bounding sphere) are exactly
    what the picture without the bodies has there."""
    img, empty = pictures
    _, hull = silhouette(BOX)
    light = LIGHT / np.linalg.norm(LIGHT)
    eye = np.asarray(CAM.eye)
    cyl_reach = np.linalg.norm(np.array(CYL.scale) / 2)
    inner, checked = hull.mean(axis=0), 0
    for v in hull:
        xy = np.round(v + 2.5 * (v - inner) / np.linalg.norm(v - inner)).astype(int)
        d = ray(*xy)
        assert not hits_box(eye, d, BOX, 1.01)
        if d[2] < 0:  # a floor point: is it in a body's shadow?
            p = eye + d * (-eye[2] / d[2])
            if hits_box(p, light, BOX, 1.05) or not misses_sphere(p, light, CYL.pose[:3], cyl_reach):
                continue
        assert np.array_equal(img[xy[1], xy[0]], empty[xy[1], xy[0]]), (xy, img[xy[1], xy[0]])
        checked += 1
    assert checked >= 2


def test_the_box_shadows_the_floor_along_the_light(pictures):
    img, empty = pictures
    light = LIGHT / np.linalg.norm(LIGHT)
    centre = np.array(BOX.pose[:3])
    under = centre - light * centre[2] / light[2]  # the floor point whose light passes the centre
    xy = CAM.project(under)[0][0]
    assert not hits_box(np.asarray(CAM.eye), ray(*np.round(xy).astype(int)), BOX, 1.01)
    assert at(img, xy).astype(int).sum() < 0.8 * at(empty, xy).astype(int).sum()


def test_frames_take_the_latest_markers_stamped_at_or_before_them(tmp_path):
    moved = replace(BOX, pose=(0.10, 0.0, 0.12, *BOX_Q))
    bag = write_bag(tmp_path / "moving", [(0.0, [BOX]), (0.1, [BOX]), (0.2, [moved]), (0.3, [moved])])
    s = bag_render.survey(bag)
    frames = list(bag_render.scene_frames(bag, s, np.array([0.0, 0.15, 0.2, 0.3]), s.radius,
                                          "speed", 1.0))
    xs = [f.solids[0].centre[0] for f in frames]
    assert np.allclose(xs, [-0.12, -0.12, 0.10, 0.10])
    # the camera's box holds the box at both places
    for marker in (BOX, moved):
        corners = np.array(marker.pose[:3]) + np.array(marker.scale) / 2 * [[-1, -1, -1], [1, 1, 1]]
        assert np.all(s.lower <= corners.min(0) + 1e-3) and np.all(corners.max(0) - 1e-3 <= s.upper)


def test_a_world_sphere_cluster_body_is_drawn_as_its_spheres_in_its_colour(tmp_path):
    """A World with a box and a three-sphere body: markers from body_markers over the World's
    body state, through the node's encoder into a bag; the frame holds the World's body spheres
    after the grains, and each sphere's projected centre shows body 1's colour. --color body
    draws the grains alike, --color speed by speed; the bodies keep their colours either way."""
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING
    from impetus_ros.physics.world import World
    from impetus_ros.render.colors import by_body, by_speed
    from impetus_ros.wire.body_markers import body_color, body_markers
    from impetus_ros.wire.marker_types import SPHERE_LIST
    world = World.from_scene({
        "world": {"device": "cpu", "dt": 1e-3, "solver": "dem", "gravity": [0, 0, 0]},
        "particles": [{"block": {"lower": [0.26, 0.26, 0.0], "upper": [0.34, 0.34, 0.04],
                                 "radius": R, "spacing": 0.041}}],
        "bodies": [{"box": {"size": [0.12, 0.06, 0.06], "sphere_radius": 0.015},
                    "position": [-0.12, 0.0, 0.1]},
                   {"spheres": {"centers": [[-0.05, 0, 0], [0, 0, 0], [0.05, 0, 0]],
                                "radii": [0.025, 0.025, 0.025]},
                    "position": [0.12, 0.0, 0.1], "orientation": [0, 0, np.sin(0.3), np.cos(0.3)]}],
        "planes": [{"normal": [0, 0, 1], "offset": 0.0}]})
    bodies = body_markers(world.body_shapes, world.body_state(), world.body_spheres())
    assert [b.mtype for b in bodies] == [CUBE, SPHERE_LIST]
    grains = world.positions().astype(np.float64)
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(grains), 1))
    bag = tmp_path / "world"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        poses = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray", typestore=TYPESTORE)
        markers = w.add_connection("/particles/markers", "visualization_msgs/msg/MarkerArray",
                                   typestore=TYPESTORE)
        for i, t in enumerate((0.0, 0.1)):
            grains_t = grains + [0.0, 0.0, 0.0] if i == 0 else grains + [0.0, 0.01, 0.0]
            w.write(poses, 10 * i + 1, pose_array(split_stamp(t), "world", grains_t, quats))
            w.write(markers, 10 * i + 2, marker_array(
                split_stamp(t), "world", grains_t, 2 * R, speed_colors(np.zeros(len(grains))),
                [*bodies, *plane_markers(FLOOR, 1.0)]))
    s = bag_render.survey(bag)
    spheres = world.body_spheres()
    mine = spheres["body"] == 1
    n = len(grains)
    for mode in ("speed", "body"):
        f = next(bag_render.scene_frames(bag, s, np.array([0.1]), s.radius, mode, 1.0))
        assert len(f.positions) == n + mine.sum() and len(f.solids) == 1
        assert np.allclose(f.positions[n:], spheres["position"][mine], atol=1e-6)
        assert np.allclose(f.radii[n:], 0.025, atol=1e-6)
        expected = by_body(np.full(n, -1)) if mode == "body" else by_speed(np.full(n, 0.1), 1.0)
        assert np.allclose(f.colors[:n], expected, atol=1e-5)  # grains moved 0.01 m in 0.1 s
        linear = np.asarray(body_color(1)[:3]) ** 2.2  # the marker's colour, lit head-on
        assert np.allclose(f.colors[n:], linear, atol=1e-5)
        assert np.allclose(f.solids[0].color, np.asarray(body_color(0)[:3]) ** 2.2, atol=1e-5)
    img = Renderer(W, H, "cpu", extent=(s.lower, s.upper)).render(f, CAM)
    for xy in CAM.project(spheres["position"][mine])[0]:
        assert is_colour(at(img, xy), body_color(1)), (xy, at(img, xy))
    assert is_colour(at(img, CAM.project(np.array(bodies[0].pose[:3]))[0][0]), body_color(0))
