"""impetus-bag render draws the colliders of `particles/markers` ("colliders" namespace, written by
the node's own encoder from a real World's collider specs and poses): a rotated static box, a
kinematic sphere and a kinematic mesh cube (test/data/cube_mesh.stl) land on the pixels that
ray-shape geometry (in numpy) says, in their markers' colours, with nothing of theirs outside their
silhouettes; the mesh cube draws as the analytic box of the same size and pose does; a mesh that
moves between frames is drawn where it now is; the camera frames the colliders."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from impetus_ros.bag import render as bag_render
from impetus_ros.bag.recorder import TYPESTORE
from impetus_ros.render import kernels
from impetus_ros.render.camera import Camera
from impetus_ros.render.renderer import LIGHT, Renderer
from impetus_ros.render.scene import Solid
from impetus_ros.wire.collider_markers import KINEMATIC_COLOUR, STATIC_COLOUR, collider_markers
from impetus_ros.wire.markers import marker_array, plane_markers, speed_colors
from impetus_ros.wire.pose_array import pose_array
from impetus_ros.wire.stamp import split_stamp
from test_render_bodies import at, convex_hull, is_colour, rotate, shows_none_of

W, H = 240, 160
CAM = Camera(eye=(0.0, -0.9, 0.45), target=(0.0, 0.0, 0.08), width=W, height=H, fov_deg=40.0)
R = 0.02
CUBE_MESH = Path(__file__).resolve().parent / "data" / "cube_mesh.stl"  # 0.1 m, centred
CUBE_EDGE = 0.1
BOX_Q = np.array([0.2, 0.1, 0.3, 0.9]) / np.linalg.norm([0.2, 0.1, 0.3, 0.9])
MESH_Q = np.array([0.1, -0.15, 0.35, 0.92]) / np.linalg.norm([0.1, -0.15, 0.35, 0.92])
BOX = {"name": "box", "shape": {"box": {"size": [0.16, 0.10, 0.08]}},
       "position": [-0.18, 0.0, 0.12], "orientation": BOX_Q.tolist(), "mode": "static"}
BALL = {"name": "ball", "shape": {"sphere": {"radius": 0.05}},
        "position": [0.15, 0.0, 0.10], "mode": "kinematic"}
MESH = {"name": "cube", "shape": {"mesh": {"file": str(CUBE_MESH)}},
        "position": [0.0, 0.16, 0.09], "orientation": MESH_Q.tolist(), "mode": "kinematic"}
FLOOR = np.array([[0.0, 0.0, 1.0, 0.0]])


def world_of(colliders):
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING
    from impetus_ros.physics.world import World
    return World.from_scene({
        "world": {"device": "cpu", "dt": 1e-3, "solver": "dem", "gravity": [0, 0, 0]},
        "particles": [{"block": {"lower": [0.30, 0.30, 0.0], "upper": [0.34, 0.34, 0.04],
                                 "radius": R, "spacing": 0.041}}],
        "colliders": colliders,
        "planes": [{"normal": [0, 0, 1], "offset": 0.0}]})


def write_bag(path, world, steps):
    """poses of the World's grains and markers of its colliders at each (t, {name: position})
    of steps (the World's colliders posed there first), markers before the poses of a stamp."""
    grains = world.positions().astype(np.float64)
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(grains), 1))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        poses = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray", typestore=TYPESTORE)
        markers = w.add_connection("/particles/markers", "visualization_msgs/msg/MarkerArray",
                                   typestore=TYPESTORE)
        for i, (t, moves) in enumerate(steps):
            for name, position in moves.items():
                world.set_collider_pose(name, position)
            colliders = collider_markers(world.collider_specs,
                                         [world.collider_pose(n) for n in world.collider_names])
            stamp, log = split_stamp(t), 1_700_000_000_000_000_000 + i * 10_000_000
            w.write(markers, log, marker_array(stamp, "world", grains, 2 * R,
                                               speed_colors(np.zeros(len(grains))),
                                               [*plane_markers(FLOOR, 1.0), *colliders]))
            w.write(poses, log + 1, pose_array(stamp, "world", grains, quats))
    return path


def frame_at(bag, t):
    s = bag_render.survey(bag)
    return s, next(bag_render.scene_frames(bag, s, np.array([t]), s.radius, "speed", 1.0))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """(frame, the render of it, the render without the colliders, the survey)."""
    world = world_of([BOX, BALL, MESH])
    bag = write_bag(tmp_path_factory.mktemp("colliders") / "run", world, [(0.0, {}), (0.1, {})])
    s, frame = frame_at(bag, 0.0)
    assert [b.kind for b in frame.solids] == ["box", "sphere"] and len(frame.meshes) == 1
    renderer = Renderer(W, H, "cpu", extent=(s.lower, s.upper))
    img = renderer.render(frame, CAM)
    return frame, img, renderer.render(replace(frame, solids=[], meshes=[]), CAM), s


def ray(x, y):
    forward, right, up = CAM.basis()
    sx = (2 * (x + 0.5) / W - 1) * CAM.tan_half_fov * CAM.aspect
    sy = (1 - 2 * (y + 0.5) / H) * CAM.tan_half_fov
    d = forward + sx * right + sy * up
    return d / np.linalg.norm(d)


def hits_box(o, d, centre, q, size, grow=1.0):
    q_inv = np.asarray(q) * [-1, -1, -1, 1]
    lo, ld = rotate(q_inv, o - np.asarray(centre)), rotate(q_inv, d)
    half = grow * np.asarray(size) / 2
    with np.errstate(divide="ignore"):
        a, b = (-half - lo) / ld, (half - lo) / ld
    near, far = np.minimum(a, b).max(), np.maximum(a, b).min()
    return bool(near <= far and far > 0)


def box_entry(o, d, centre, q, size):
    """(t, world normal) where the ray enters the box: the slab entered last."""
    q_inv = np.asarray(q) * [-1, -1, -1, 1]
    lo, ld = rotate(q_inv, o - np.asarray(centre)), rotate(q_inv, d)
    half = np.asarray(size) / 2
    near = (-np.sign(ld) * half - lo) / ld
    k = int(np.argmax(near))
    n = np.zeros(3)
    n[k] = -np.sign(ld[k])
    return near[k], rotate(q, n)


def sphere_entry(o, d, centre, radius):
    oc = o - np.asarray(centre)
    b = oc @ d
    t = -b - np.sqrt(b * b - (oc @ oc - radius * radius))
    return t, (oc + t * d) / radius


def lit_pixel(d, normal, rgba, shadowed=False):
    """The display colour of a surface of colour rgba, facing `normal`, seen along d: ambient +
    Lambert + the highlight (ambient alone in a shadow), as the kernel's shading model says."""
    light = LIGHT / np.linalg.norm(LIGHT)
    lit = 0.0 if shadowed else max(normal @ light, 0.0)
    half = (light - d) / np.linalg.norm(light - d)
    spec = kernels.SPECULAR * max(normal @ half, 0.0) ** kernels.SHININESS if lit > 0 else 0.0
    linear = np.asarray(rgba[:3]) ** 2.2 * (kernels.AMBIENT + kernels.DIFFUSE * lit) + spec
    return np.clip(linear, 0, 1) ** (1 / 2.2) * 255


def shows_surface(pixel, d, normal, rgba):
    """The pixel is that surface, lit or in a shadow, within 3 levels."""
    return any(np.abs(pixel - lit_pixel(d, normal, rgba, s)).max() <= 3 for s in (False, True))


def entry_normal(spec, d):
    """The world normal where the ray from the camera along d enters collider `spec`."""
    eye = np.asarray(CAM.eye)
    if "sphere" in spec["shape"]:
        return sphere_entry(eye, d, spec["position"], spec["shape"]["sphere"]["radius"])[1]
    size = spec["shape"]["box"]["size"] if "box" in spec["shape"] else [CUBE_EDGE] * 3
    return box_entry(eye, d, spec["position"], spec["orientation"], size)[1]


def hits_sphere(o, d, centre, radius):
    oc = np.asarray(centre) - o
    along = oc @ d
    return along > 0 and np.linalg.norm(oc - along * d) <= radius


def box_hull(centre, q, size):
    half = np.asarray(size) / 2
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    return convex_hull(CAM.project(np.array([centre + rotate(q, half * s) for s in signs]))[0])


def test_each_collider_centre_shows_its_marker_colour_lit_as_its_surface_faces(scene):
    """At the pixel of each collider's projected centre: the marker's colour (grey for the static
    box, orange for the kinematic ones), shaded for the normal where that pixel's ray enters the
    shape (numpy geometry) within 2 levels; the picture without colliders has something else."""
    _, img, empty, _ = scene
    for spec, colour in ((BOX, STATIC_COLOUR), (BALL, KINEMATIC_COLOUR), (MESH, KINEMATIC_COLOUR)):
        x, y = np.round(CAM.project(np.array(spec["position"]))[0][0]).astype(int)
        assert 0 <= x < W and 0 <= y < H
        d = ray(x, y)
        want = lit_pixel(d, entry_normal(spec, d), colour)
        assert np.abs(img[y, x] - want).max() <= 2, (spec["name"], img[y, x], want)
        assert np.abs(empty[y, x] - want).max() > 6, (spec["name"], empty[y, x], want)
        if spec["mode"] == "kinematic":
            assert is_colour(img[y, x], colour) and shows_none_of(empty[y, x], colour)


def test_every_pixel_around_the_sphere_agrees_with_ray_sphere_geometry(scene):
    """Its surface, shaded for its normal there, where the ray meets the sphere shrunk by 1 %;
    none of its colour where it misses it grown by 1 % (and the orange mesh cube beside it);
    grazing rays in between are not judged."""
    _, img, _, _ = scene
    centre, r = np.array(BALL["position"]), BALL["shape"]["sphere"]["radius"]
    cx, cy = np.round(CAM.project(centre)[0][0]).astype(int)
    eye, judged = np.asarray(CAM.eye), {True: 0, False: 0}
    for y in range(cy - 25, cy + 26):
        for x in range(cx - 25, cx + 26):
            d = ray(x, y)
            if hits_sphere(eye, d, centre, 0.99 * r):
                assert shows_surface(img[y, x], d, entry_normal(BALL, d), KINEMATIC_COLOUR), (
                    x, y, img[y, x], lit_pixel(d, entry_normal(BALL, d), KINEMATIC_COLOUR))
                judged[True] += 1
            elif not hits_sphere(eye, d, centre, 1.01 * r) and not hits_box(
                    eye, d, MESH["position"], MESH["orientation"], [CUBE_EDGE] * 3, 1.05):
                assert shows_none_of(img[y, x], KINEMATIC_COLOUR), (x, y, img[y, x])
                judged[False] += 1
    assert judged[True] > 400 and judged[False] > 600, judged


@pytest.mark.parametrize("spec", [BOX, MESH], ids=["box", "mesh"])
def test_just_outside_a_silhouette_is_what_the_picture_without_colliders_has(scene, spec):
    """3 px inside each projected corner of the silhouette: the collider's surface there, lit or
    shadowed; 3 px outside: exactly the floor or sky of the picture without colliders wherever
    no collider shadows that floor point, and never the orange of a kinematic one."""
    _, img, empty, _ = scene
    size = spec["shape"]["box"]["size"] if "box" in spec["shape"] else [CUBE_EDGE] * 3
    centre, q = np.array(spec["position"]), np.array(spec["orientation"])
    colour = STATIC_COLOUR if spec["mode"] == "static" else KINEMATIC_COLOUR
    hull = box_hull(centre, q, size)
    assert np.ptp(hull[:, 0]) > 25
    light, eye = LIGHT / np.linalg.norm(LIGHT), np.asarray(CAM.eye)
    inner, same = hull.mean(axis=0), 0
    for v in hull:
        towards = (inner - v) / np.linalg.norm(inner - v)
        x, y = np.round(v + 3.0 * towards).astype(int)
        d = ray(x, y)
        assert shows_surface(img[y, x], d, entry_normal(spec, d), colour), (v, img[y, x])
        xy = np.round(v - 3.0 * towards).astype(int)
        if spec["mode"] == "kinematic":
            assert shows_none_of(img[xy[1], xy[0]], colour), (v, img[xy[1], xy[0]])
        d = ray(*xy)
        if d[2] < 0:
            p = eye + d * (-eye[2] / d[2])
            if any(hits_box(p, light, c["position"], c.get("orientation", [0, 0, 0, 1]), s, 1.05)
                   for c, s in ((BOX, BOX["shape"]["box"]["size"]), (MESH, [CUBE_EDGE] * 3),
                                (BALL, [0.1] * 3))):
                continue  # in (or near) a collider's shadow
        if not any(hits_box(eye, d, c["position"], c.get("orientation", [0, 0, 0, 1]), s, 1.05)
                   for c, s in ((BOX, BOX["shape"]["box"]["size"]), (MESH, [CUBE_EDGE] * 3))):
            assert np.array_equal(img[xy[1], xy[0]], empty[xy[1], xy[0]]), (xy, img[xy[1], xy[0]])
            same += 1
    assert same >= 2


def test_the_mesh_cube_draws_as_the_analytic_box_at_its_pose(scene):
    """The TRIANGLE_LIST cube and a Solid box of its size and pose: the same picture (its
    silhouette and its shadow) but for a few pixels on edges. Its triangles wound the other way
    round draw the same: either side of a triangle faces out."""
    frame, img, empty, _ = scene
    mesh = frame.meshes[0]
    assert np.allclose(mesh.centre, MESH["position"])
    box = Solid("box", mesh.centre, mesh.rotation, [CUBE_EDGE] * 3, mesh.color)
    analytic = Renderer(W, H, "cpu", extent=frame.bounds()).render(
        replace(frame, meshes=[], solids=[*frame.solids, box]), CAM)
    meshed = Renderer(W, H, "cpu", extent=frame.bounds()).render(frame, CAM)
    hull = box_hull(mesh.centre, np.array(MESH["orientation"]), [CUBE_EDGE] * 3)
    x, y = hull[:, 0], hull[:, 1]
    area = 0.5 * abs(x @ np.roll(y, 1) - y @ np.roll(x, 1))  # the silhouette's, in pixels
    assert area > 600, area
    differ = np.abs(analytic.astype(int) - meshed.astype(int)).max(axis=2) > 8
    assert differ.sum() <= 0.03 * area, differ.sum()
    changed = np.abs(meshed.astype(int) - empty.astype(int)).max(axis=2) > 8
    assert changed.sum() > 1.5 * area  # the cube, its shadow and the other colliders
    inward = replace(mesh, corners=mesh.corners.reshape(-1, 3, 3)[:, ::-1].reshape(-1, 3))
    turned = Renderer(W, H, "cpu", extent=frame.bounds()).render(replace(frame, meshes=[inward]),
                                                                 CAM)
    assert np.abs(turned.astype(int) - meshed.astype(int)).max() <= 1


def test_a_mesh_moved_between_frames_is_drawn_where_it_now_is(tmp_path):
    """One Renderer drawing the mesh at two poses (its BVH refitted, not rebuilt) gives the same
    picture of the second as a fresh Renderer; the mesh's centre shows it at both places."""
    world = world_of([MESH])
    moved = [-0.12, 0.05, 0.09]
    bag = write_bag(tmp_path / "moving", world,
                    [(0.0, {}), (0.1, {}), (0.2, {"cube": moved}), (0.3, {})])
    s = bag_render.survey(bag)
    frames = list(bag_render.scene_frames(bag, s, np.array([0.0, 0.2]), s.radius, "speed", 1.0))
    assert np.allclose([f.meshes[0].centre for f in frames], [MESH["position"], moved])
    reused = Renderer(W, H, "cpu", extent=(s.lower, s.upper))
    first = reused.render(frames[0], CAM)
    second = reused.render(frames[1], CAM)
    fresh = Renderer(W, H, "cpu", extent=(s.lower, s.upper)).render(frames[1], CAM)
    assert np.array_equal(second, fresh)
    for img, where in ((first, MESH["position"]), (second, moved)):
        assert is_colour(at(img, CAM.project(np.array(where))[0][0]), KINEMATIC_COLOUR)
    assert shows_none_of(at(second, CAM.project(np.array(MESH["position"]))[0][0]),
                         KINEMATIC_COLOUR)
    for where in (MESH["position"], moved):  # the camera's box holds the mesh at both places
        corners = frames[0].meshes[0].corners @ frames[0].meshes[0].rotation.T + where
        assert np.all(s.lower <= corners.min(0) + 1e-6) and np.all(corners.max(0) - 1e-6 <= s.upper)


def test_the_camera_frames_the_colliders(scene):
    """The survey's box (what the camera frames) holds every collider's extent: the box's and
    the mesh's corners, the sphere's poles."""
    frame, _, _, s = scene
    box = frame.solids[0]
    half = np.asarray(BOX["shape"]["box"]["size"]) / 2
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    points = [np.array(BOX["position"]) + rotate(BOX_Q, half * sg) for sg in signs]
    points += list(frame.meshes[0].world_corners())
    points += [np.array(BALL["position"]) + 0.05 * sign * e for e in np.eye(3) for sign in (-1, 1)]
    points = np.array(points)
    assert np.all(s.lower <= points.min(0) + 1e-6) and np.all(points.max(0) - 1e-6 <= s.upper)
    assert np.allclose(box.centre, BOX["position"])
