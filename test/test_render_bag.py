"""impetus-bag render: bags written with rosbags' own Writer (poses, markers, a cloud) become movies
whose decoded frames show the spheres on the pixels the camera projects the bag's positions to."""
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from impetus_ros.bag import render as bag_render
from impetus_ros.bag.cli import main
from impetus_ros.bag.recorder import TYPESTORE
from impetus_ros.render.renderer import Renderer
from impetus_ros.render.scene import SceneFrame
from impetus_ros.wire.cloud import point_cloud2
from impetus_ros.wire.collider_markers import CONTROL_SPHERE_COLOUR
from impetus_ros.wire.marker_decode import decode_marker_array, marker_array_stamp
from impetus_ros.wire.marker_types import SPHERE
from impetus_ros.wire.markers import ShapeMarker, marker_array, plane_markers, speed_colors
from impetus_ros.wire.pose_array import pose_array
from impetus_ros.wire.stamp import split_stamp

R = 0.03
PLANES = np.array([[0, 0, 1, 0.0], [1, 0, 0, 0.4], [0, 1, 0, 0.4]])
BALL = (np.array([0.25, 0.25, 0.08]), 0.06)
RATE = 20.0  # messages per simulated second
# the control ball's marker, as sim_node draws it
BALL_MARKER = ShapeMarker("control_sphere", 0, SPHERE, (*BALL[0], 0, 0, 0, 1), (2 * BALL[1],) * 3,
                          CONTROL_SPHERE_COLOUR)


def positions_at(t):
    """Three spheres resting on the floor, moving along +x at 0.1, 0.2 and 0.3 m/s."""
    x0 = np.array([[-0.3, -0.15, R], [-0.3, 0.0, R], [-0.3, 0.15, R]])
    return x0 + np.array([[0.1], [0.2], [0.3]]) * [1.0, 0.0, 0.0] * t


def write_run(path, seconds=1.0, poses=True, markers=True, cloud=None, shift=(0, 0, 0)):
    """A bag like impetus-record's: poses + markers at RATE (and a cloud whose points are the
    poses moved by `shift`, when cloud is 'with_radius' or 'no_radius')."""
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for on, topic, msgtype in ((poses, "/particles/poses", "geometry_msgs/msg/PoseArray"),
                                   (cloud, "/particles/cloud", "sensor_msgs/msg/PointCloud2"),
                                   (markers, "/particles/markers",
                                    "visualization_msgs/msg/MarkerArray")):
            if on:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TYPESTORE)
        for i in range(int(round(seconds * RATE)) + 1):
            t = i / RATE
            stamp = split_stamp(t)
            log = 1_700_000_000_000_000_000 + i * 50_000_000
            x = positions_at(t)
            if poses:
                w.write(conns["/particles/poses"], log, pose_array(stamp, "world", x, quats))
            if cloud:
                radius = np.full(3, 2 * R, np.float32) if cloud == "with_radius" else None
                w.write(conns["/particles/cloud"], log + 1,
                        point_cloud2(stamp, "world", x + shift, np.full(3, 0.5), radius))
            if markers:
                w.write(conns["/particles/markers"], log + 2,
                        marker_array(stamp, "world", x, 2 * R, speed_colors(np.zeros(3)),
                                     [BALL_MARKER, *plane_markers(PLANES, 0.8)]))
    return path


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp("render") / "run")


def background(bag, cam):
    """The movie's picture with the particles left out (same camera, extent, ball and planes)."""
    s = bag_render.survey(bag)
    frame = next(bag_render.scene_frames(bag, s, np.array([s.first]), R, "speed", 1.0))
    renderer = Renderer(cam.width, cam.height, "cpu", extent=(s.lower, s.upper))
    return renderer.render(SceneFrame(0.0, np.zeros((0, 3)), R, np.zeros((0, 3)), frame.ball,
                                      frame.planes), cam)


def differs(a, b, xy):
    x, y = np.round(xy).astype(int)
    return int(np.abs(a[y, x].astype(int) - b[y, x].astype(int)).sum())


def test_mp4_frames_show_the_spheres_where_the_bag_says(run, tmp_path):
    import imageio.v3 as iio
    out = tmp_path / "run.mp4"
    path, frames, cam = bag_render.render_bag(run, out, fps=10, size=(192, 128), progress=False)
    assert path == out and frames == 11  # t = 0.0, 0.1 ... 1.0
    video = iio.imread(out, index=None)
    assert video.shape == (11, 128, 192, 3)
    empty = background(run, cam)
    corner = (4, 4)
    for k, img in enumerate(video):
        x = positions_at(k / 10)  # a message every 0.05 s: frame k shows the one stamped k/10
        for xy in cam.project(x)[0]:
            assert differs(img, empty, xy) > 60, (k, xy)
        assert differs(img, empty, corner) < 20  # the codec's error, far from everything
    # the fastest sphere's centre a frame later is where the first frame shows background
    later = cam.project(positions_at(1.0))[0][2]
    assert differs(video[0], empty, later) < 30


def test_gif_output_and_the_fallback_when_no_ffmpeg_is_found(run, tmp_path, monkeypatch, capsys):
    import imageio.v3 as iio
    gif = tmp_path / "run.gif"
    assert main(["render", str(run), "-o", str(gif), "--fps", "5", "--size", "96x64",
                 "--quiet"]) == 0
    assert f"wrote {gif}: 6 frames 96x64" in capsys.readouterr().out
    frames = iio.imread(gif, index=None)
    assert frames.shape[:3] == (6, 64, 96)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-such-ffmpeg"))
    with pytest.warns(UserWarning, match="no ffmpeg found"):
        path, count, _ = bag_render.render_bag(run, tmp_path / "x.mp4", fps=5, size=(96, 64),
                                               progress=False)
    assert path == tmp_path / "x.gif" and count == 6 and not (tmp_path / "x.mp4").exists()
    assert iio.imread(path, index=None).shape[:3] == (6, 64, 96)


def test_frames_hold_the_latest_message_at_or_before_their_time(run):
    s = bag_render.survey(run)
    assert s.topic == "/particles/poses" and s.messages == 21 and s.radius == pytest.approx(R)
    times = bag_render.frame_times(s.first, s.last, 8.0)  # between message stamps
    frames = list(bag_render.scene_frames(run, s, times, R, "speed", 1.0))
    assert len(frames) == len(times) == 9
    for f, t in zip(frames, times):
        shown = np.floor(t * RATE + 1e-9) / RATE
        assert np.allclose(f.positions, positions_at(shown), atol=1e-6)
        assert f.ball is not None and np.allclose(f.ball.centre, BALL[0])
        assert f.ball.radius == pytest.approx(BALL[1])
        assert len(f.planes) == 3
        assert np.allclose([p.normal for p in f.planes], PLANES[:, :3], atol=1e-9)
        assert np.allclose([p.offset for p in f.planes], PLANES[:, 3], atol=1e-9)
    # speeds come from successive poses: 0.1, 0.2, 0.3 m/s, so the colours are ordered on the ramp
    from impetus_ros.render.colors import by_speed
    assert np.allclose(frames[-1].colors, by_speed([0.1, 0.2, 0.3], 1.0), atol=1e-5)


def test_the_cloud_is_read_when_the_bag_has_one(tmp_path):
    bag = write_run(tmp_path / "cloud", seconds=0.2, cloud="with_radius", shift=(0, 0, 0.1))
    s = bag_render.survey(bag)
    assert s.topic == "/particles/cloud" and s.has_radii
    f = next(bag_render.scene_frames(bag, s, np.array([0.1]), None, "speed", 1.0))
    assert np.allclose(f.positions, positions_at(0.1) + [0, 0, 0.1], atol=1e-6)
    assert np.allclose(f.radii, 2 * R)  # its radius field wins over the markers' scale
    from impetus_ros.render.colors import by_speed
    assert np.allclose(f.colors, by_speed(np.full(3, 0.5), 1.0), atol=1e-6)  # its speed field


def test_a_cloud_without_radii_and_no_markers_asks_for_radius(tmp_path, capsys):
    bag = write_run(tmp_path / "bare", seconds=0.1, poses=False, markers=False, cloud="no_radius")
    assert main(["render", str(bag), "-o", str(tmp_path / "a.gif"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pass --radius" in err
    assert main(["render", str(bag), "-o", str(tmp_path / "a.gif"), "--radius", "0.02",
                 "--size", "64x48", "--quiet"]) == 0


@pytest.mark.parametrize("args, words", [
    (["--size", "191x128"], "even width"),
    (["--size", "12x4000000"], "--size"),
    (["--size", "big"], "WIDTHxHEIGHT"),
    (["--camera", "zoom=2"], "KEY=VALUE"),
    (["--camera", "target=1,2"], "3 finite"),
    (["--camera", "dist=-1"], "dist"),
    (["--fps", "0"], "--fps"),
    (["--vmax", "0"], "--vmax"),
    (["-o", "movie.webm"], "unknown movie type"),
])
def test_bad_arguments_are_one_line(run, tmp_path, capsys, args, words, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["render", str(run), "--quiet"] + (args if "-o" in args else ["-o", "m.mp4"] + args)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and words in err, err
    assert not any(tmp_path.glob("m.*"))


def test_a_bag_without_particles_says_so(tmp_path, capsys):
    bag = write_run(tmp_path / "markers_only", seconds=0.1, poses=False)
    assert main(["render", str(bag), "--quiet"]) == 2
    assert "no /particles/cloud or /particles/poses messages" in capsys.readouterr().err


def test_marker_shapes_read_what_rclpy_serialized():
    """Every skipped list non-empty (texture, uv, mesh data, text), so each skip is exercised;
    a body's SPHERE_LIST points are read, the particles' skipped."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Point
    from rclpy.serialization import serialize_message
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray, UVCoordinate

    a = Marker(ns="particles", id=4, type=Marker.SPHERE_LIST, action=Marker.ADD,
               points=[Point(x=1.0, y=2.0, z=3.0)] * 5, colors=[ColorRGBA(r=1.0, a=1.0)] * 5,
               lifetime=Duration(sec=1, nanosec=7), text="hello", mesh_resource="package://m.dae",
               texture_resource="tex", uv_coordinates=[UVCoordinate(u=0.5, v=0.25)] * 3)
    a.header.frame_id = "world"
    a.scale.x, a.scale.y, a.scale.z = 0.03, 0.03, 0.03
    a.texture.format = "png"
    a.texture.data = bytes(range(7))
    a.mesh_file.filename = "mesh.stl"
    a.mesh_file.data = bytes(range(11))
    b = Marker(ns="control_sphere", id=0, type=Marker.SPHERE, action=Marker.ADD)
    b.pose.position.x, b.pose.position.y, b.pose.position.z = 0.1, -0.2, 0.3
    b.pose.orientation.w = 1.0
    b.scale.x = 0.12
    b.color.r, b.color.g, b.color.b, b.color.a = 1.0, 0.4, 0.1, 0.8
    c = Marker(ns="bodies", id=2, type=Marker.SPHERE_LIST, action=Marker.ADD,
               points=[Point(x=0.1, y=0.2, z=0.3), Point(x=-1.5, y=2.5, z=1e-3)])
    a.header.stamp.sec, a.header.stamp.nanosec = 3, 250_000_000
    raw = bytes(serialize_message(MarkerArray(markers=[a, b, c])))
    got = decode_marker_array(raw)
    assert [(m.ns, m.id, m.type, m.action, m.points) for m in got] == [
        ("particles", 4, Marker.SPHERE_LIST, Marker.ADD, 5), ("control_sphere", 0, Marker.SPHERE,
                                                              Marker.ADD, 0),
        ("bodies", 2, Marker.SPHERE_LIST, Marker.ADD, 2)]
    assert got[0].point_list is None  # the particles' list is skipped, a body's is read
    assert np.array_equal(got[2].point_list, [[0.1, 0.2, 0.3], [-1.5, 2.5, 1e-3]])
    assert got[0].stamp == pytest.approx(3.25) and marker_array_stamp(raw) == pytest.approx(3.25)
    assert marker_array_stamp(bytes(serialize_message(MarkerArray()))) is None
    assert np.allclose(got[0].scale, 0.03) and np.allclose(got[1].pose, [0.1, -0.2, 0.3, 0, 0, 0, 1])
    assert np.allclose(got[1].color, [1.0, 0.4, 0.1, 0.8])
    with pytest.raises(ValueError, match="cut short|past the end"):
        decode_marker_array(raw[:len(raw) // 2])


def test_a_damaged_marker_message_is_one_line(tmp_path, capsys):
    bag = tmp_path / "bad"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        p = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray", typestore=TYPESTORE)
        m = w.add_connection("/particles/markers", "visualization_msgs/msg/MarkerArray",
                             typestore=TYPESTORE)
        w.write(p, 1, pose_array((0, 0), "world", positions_at(0), np.tile([0, 0, 0, 1.0], (3, 1))))
        w.write(m, 2, b"\x00\x01\x00\x00\x05\x00\x00\x00")
    assert main(["render", str(bag), "-o", str(tmp_path / "x.gif"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cannot be decoded" in err
