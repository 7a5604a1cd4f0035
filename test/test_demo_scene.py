"""`make demo`'s movie shows what the project does: the control ball stays in view above the grains
as ball_driver sweeps it along the demo's path, and the scene has rigid bodies for it to shove.

The demo's scene is stepped headless with the ball posed as ball_driver poses it, and rendered from
the demo's camera at a few times; the pixel at the ball's projected centre must show the ball."""
import numpy as np
import pytest

from impetus_ros import demo
from impetus_ros.physics import World
from impetus_ros.render.camera import framing
from impetus_ros.render.renderer import SURFACES, Renderer
from impetus_ros.render.world_frame import frame_of_world
from impetus_ros.ros.ball_driver import path_point

WIDTH, HEIGHT = 192, 108
POSE_STEPS = 40  # ball_driver's 50 Hz at the scene's dt of 0.5 ms
TIMES = (0.5, 1.0, 1.5)


def demo_camera(frame):
    spec = demo.CAMERA
    lower, upper = frame.bounds()
    return framing(lower, upper, WIDTH, HEIGHT, azimuth_deg=spec.get("az", -60.0),
                   elevation_deg=spec.get("el", 28.0), fov_deg=spec.get("fov", 40.0),
                   distance=spec.get("dist"), target=spec.get("target"))


def ball_pose(t):
    b = demo.BALL_PATH
    return path_point(b["path"], t, b["speed"], b["size"], b["height"])


@pytest.fixture(scope="module")
def world():
    return World.from_scene(demo.DEMO_SCENE, device="cpu")


def test_the_demo_scene_has_bodies_for_the_ball_to_push(world):
    assert world.body_count >= 2
    assert world.has_control_sphere


def test_the_ball_is_in_view_at_every_sampled_time(world):
    renderer = Renderer(WIDTH, HEIGHT, "cpu")
    camera = None
    for t in TIMES:
        while world.time < t - 1e-9:
            world.set_control_sphere(ball_pose(world.time))
            world.step(POSE_STEPS)
        frame = frame_of_world(world)
        camera = camera or demo_camera(frame)
        image = renderer.render(frame, camera)
        pixels, _ = camera.project(frame.ball.centre)
        x, y = np.round(pixels[0]).astype(int)
        surface = renderer.surface_at_pixels()[y, x]
        assert surface == SURFACES["ball"], f"t = {t:g} s: the ball's centre is hidden"
        rgb = image[y, x].astype(float) / 255.0
        # the ball's grey-white, lit: no channel far from the others, unlike the blue grains
        assert np.ptp(rgb) < 0.12 and rgb.min() > 0.4, f"t = {t:g} s: pixel {rgb} is not the ball's"
