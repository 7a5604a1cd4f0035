"""The ray caster: spheres land on the pixels the camera projects them to, at the size perspective
gives them; shadows fall where the light says; far pixels are untouched; the kernel compiles for
CUDA (PTX through NVRTC, no GPU needed)."""
import numpy as np
import pytest
import warp as wp

from impetus_ros.render.camera import Camera, framing
from impetus_ros.render.renderer import LIGHT, Renderer
from impetus_ros.render.scene import Ball, Plane, SceneFrame

W, H = 192, 128
CAM = Camera(eye=(0.0, -1.2, 0.45), target=(0.0, 0.0, 0.05), width=W, height=H, fov_deg=40.0)
R = 0.05
CENTRES = np.array([[-0.15, 0.0, R], [0.0, 0.0, R], [0.15, 0.0, R]])
RGB = np.array([[0.9, 0.1, 0.1], [0.1, 0.9, 0.1], [0.1, 0.1, 0.9]])
FLOOR = [Plane.from_normal((0, 0, 1), 0.0)]


def frame(centres=CENTRES, rgb=RGB, ball=None, planes=FLOOR):
    return SceneFrame(0.0, centres, R, rgb, ball, planes)


@pytest.fixture(scope="module")
def renderer():
    return Renderer(W, H, "cpu", extent=(np.array([-0.3, -0.3, 0.0]), np.array([0.3, 0.3, 0.2])))


def pixel(img, xy):
    x, y = np.round(xy).astype(int)
    return img[y, x].astype(int)


def projected_radius(cam, centre, r):
    f = cam.height / 2 / cam.tan_half_fov
    return r * f / cam.project(centre)[1][0]


def test_each_sphere_is_on_its_projected_pixel_at_its_projected_size(renderer):
    img = renderer.render(frame(), CAM)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    px, depth = CAM.project(CENTRES)
    assert np.all(depth > 0)
    for k, (xy, c) in enumerate(zip(px, CENTRES)):
        rp = projected_radius(CAM, c, R)
        assert rp > 6  # several pixels across: the test can tell inside from outside
        for dx in (-0.6, 0.0, 0.6):  # inside the disc: this sphere's own colour dominates
            v = pixel(img, xy + [dx * rp, 0])
            assert v[k] - max(np.delete(v, k)) > 60, (k, dx, v)
        for dy in (-1.6, 1.6):  # above / below the disc: floor or sky, not this colour
            v = pixel(img, xy + [0, dy * rp])
            assert v[k] - max(np.delete(v, k)) < 30, (k, dy, v)


def test_a_far_pixel_is_the_same_with_or_without_spheres(renderer):
    with_spheres = renderer.render(frame(), CAM)
    empty = renderer.render(frame(np.zeros((0, 3)), np.zeros((0, 3))), CAM)
    for xy in ((2, 2), (W - 3, 2), (5, H - 5), (W - 5, H - 5)):
        assert np.array_equal(with_spheres[xy[1], xy[0]], empty[xy[1], xy[0]])
    assert not np.array_equal(with_spheres, empty)


def test_a_sphere_shadows_the_floor_where_the_light_points(renderer):
    light = LIGHT / np.linalg.norm(LIGHT)
    lifted = CENTRES[1:2] + [0.0, 0.0, 0.05]  # a green sphere 0.1 m above the floor
    shadow = lifted[0] - light * lifted[0, 2] / light[2]  # its centre projected on z = 0
    lit = renderer.render(frame(np.zeros((0, 3)), np.zeros((0, 3))), CAM)
    shaded = renderer.render(frame(lifted, RGB[1:2]), CAM)
    xy = CAM.project(shadow)[0][0]
    assert 0 <= xy[0] < W and 0 <= xy[1] < H
    assert pixel(shaded, xy).sum() < 0.8 * pixel(lit, xy).sum()  # ambient only in the shadow
    # and a floor point well beside it keeps its light
    beside = CAM.project(shadow + [0.25, 0.0, 0.0])[0][0]
    assert np.array_equal(pixel(shaded, beside), pixel(lit, beside))


def test_the_control_ball_is_drawn_and_hides_what_is_behind_it(renderer):
    ball = Ball(np.array([0.0, -0.3, 0.1]), 0.08, (0.9, 0.9, 0.9))  # in front of the green sphere
    img = renderer.render(frame(ball=ball), CAM)
    v = pixel(img, CAM.project(ball.centre)[0][0])
    assert v.min() > 150 and v.max() - v.min() < 20  # light grey, not green


def test_many_overlapping_radii_hit_the_nearest_sphere(renderer):
    """Spheres of two radii crowded on one line of sight: the nearest one along the ray is drawn,
    as brute force over all of them says (the grid's reach covers the largest radius)."""
    rng = np.random.default_rng(3)
    centres = np.concatenate([rng.uniform([-0.2, -0.2, 0.02], [0.2, 0.2, 0.2], (300, 3)),
                              rng.uniform([-3, -1, -1], [3, 5, 2], (60, 3))])  # far-flung grains:
    radii = np.where(rng.random(360) < 0.2, 0.04, 0.01)  # empty space the march must skip
    rgb = rng.uniform(0.05, 0.95, (360, 3))
    renderer.render(SceneFrame(0.0, centres, radii, rgb, None, []), CAM)
    shown = renderer.sphere_at_pixels()
    forward, right, up = CAM.basis()
    xy, depth = CAM.project(centres)
    px = np.round(xy[180:][depth[180:] > 0]).astype(int)  # each on some sphere's disc
    crossed = 0
    for x, y in px:
        if not (0 <= x < W and 0 <= y < H):
            continue
        sx = (2 * (x + 0.5) / W - 1) * CAM.tan_half_fov * CAM.aspect
        sy = (1 - 2 * (y + 0.5) / H) * CAM.tan_half_fov
        d = forward + sx * right + sy * up
        d /= np.linalg.norm(d)
        oc = np.asarray(CAM.eye) - centres
        b = oc @ d
        disc = b * b - ((oc * oc).sum(1) - radii ** 2)
        t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        t[t <= 0] = np.inf
        crossed += np.isfinite(t).sum() > 1
        assert shown[y, x] == (int(np.argmin(t)) if np.isfinite(t.min()) else -1), (x, y)
    assert crossed > 15  # rays that pass through several spheres: the nearest one is drawn


def test_framing_puts_the_whole_box_in_the_picture():
    lo, hi = np.array([-0.3, -0.3, 0.0]), np.array([0.3, 0.3, 0.4])
    for az, el in ((-60, 28), (90, 10), (0, 80)):
        cam = framing(lo, hi, 320, 180, azimuth_deg=az, elevation_deg=el)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        px, depth = cam.project(corners)
        assert np.all(depth > 0)
        assert np.all((px >= 0) & (px <= [319, 179]))
        assert np.ptp(px[:, 0]) > 0.4 * 320 or np.ptp(px[:, 1]) > 0.4 * 180  # and fills it


def test_the_kernel_compiles_for_cuda(tmp_path):
    import impetus_ros.render.kernels as kernels
    wp.init()
    try:
        out = wp.compile_aot_module(kernels, arch=90, use_ptx=True, module_dir=tmp_path)
    except RuntimeError as exc:  # no NVRTC in this Warp build
        pytest.skip(f"no CUDA compiler here: {exc}")
    ptx = out[0].read_text()
    assert ".visible .entry trace_pixels" in ptx
