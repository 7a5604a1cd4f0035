"""ball_driver over real DDS on simulation time: a peer publishes /clock and reads the poses it
publishes; positions are checked against the path formulas, orientations against a rotation
about the spin axis at the spin rate, both at each pose's own stamp."""
import math
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from impetus_ros.ros.ball_driver import BallDriver, parse

START = 10.0  # s of simulation time at the first clock


@pytest.fixture
def drive():
    """drive(argv, times, topic) -> [(stamp, position (3,), quaternion (4,))], one pose per clock
    time in ``times`` (simulation seconds after START), read on ``topic`` by a peer."""
    made = []

    def run(argv, times, topic):
        rclpy.init()
        driver = BallDriver(parse(argv), parameter_overrides=[Parameter("use_sim_time", value=True)])
        peer = rclpy.create_node("driver_test_peer")
        ex = SingleThreadedExecutor()
        ex.add_node(driver)
        ex.add_node(peer)
        made.append((ex, driver, peer))
        got = []

        def on_pose(m):
            stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            p, o = m.pose.position, m.pose.orientation
            got.append((stamp, np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])))
        peer.create_subscription(PoseStamped, topic, on_pose, 10)
        clock = peer.create_publisher(Clock, "/clock", 10)

        def spin_until(cond, timeout):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.02)
                if cond():
                    return True
            return False
        assert spin_until(lambda: clock.get_subscription_count() > 0
                          and driver.pub.get_subscription_count() > 0, 10.0)
        for t in times:
            msg = Clock()
            ns = round((START + t) * 1e9)
            msg.clock.sec, msg.clock.nanosec = ns // 10 ** 9, ns % 10 ** 9
            for _ in range(50):  # /clock is best effort: publish again until the tick's pose comes
                clock.publish(msg)
                if spin_until(lambda t=t: got and abs(got[-1][0] - START - t) < 1e-9, 0.1):
                    break
            else:
                raise AssertionError(f"no pose at simulation time {START + t}")
        return got, driver, peer

    yield run
    for ex, driver, peer in made:
        ex.shutdown()
        driver.destroy_node()
        peer.destroy_node()
    rclpy.try_shutdown()


def rotation(q):
    """Rotation matrix of a unit quaternion x y z w."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def axis_angle(axis, angle):
    """Rodrigues' formula: the rotation by ``angle`` about the unit ``axis``."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


TIMES = [0.0, 0.1, 0.25, 0.5, 0.8, 1.3]


def test_a_named_collider_follows_the_loop_and_spins_about_z(drive):
    argv = ["--collider", "scoop", "--path", "loop", "--size", "0.08", "--height", "0.1",
            "--speed", "0.2", "--x", "0.01", "--y", "-0.02", "--spin-rate", "2.0"]
    got, _, peer = drive(argv, TIMES, "colliders/scoop/pose")
    assert peer.count_publishers("control_sphere/pose") == 0  # the ball is not driven
    t0 = got[0][0]
    assert t0 == pytest.approx(START)
    for stamp, p, q in got:
        tau = stamp - t0
        a = 0.2 * tau / 0.08  # rad along the loop
        np.testing.assert_allclose(p, [0.01 + 0.08 * math.cos(a), -0.02, 0.1 - 0.08 * math.sin(a)], atol=1e-12)
        np.testing.assert_allclose(q, [0, 0, math.sin(tau), math.cos(tau)], atol=1e-12)  # 2 rad/s: half-angle tau
    # the loop dips below its centre first: down through a bed, along the bottom towards -x
    assert got[2][1][2] < 0.1 and got[2][1][0] < got[1][1][0]


def test_spin_about_an_oblique_axis_from_a_starting_orientation(drive):
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    start = np.array([0.0, math.sin(0.3), 0.0, math.cos(0.3)])  # 0.6 rad about y
    argv = ["--collider", "auger", "--path", "hold", "--x", "0.2", "--height", "0.05",
            "--spin-axis", "1", "2", "2", "--spin-rate", "-1.5",
            "--orientation", *(str(2.0 * v) for v in start)]  # not unit: normalised
    got, _, _ = drive(argv, TIMES, "colliders/auger/pose")
    t0 = got[0][0]
    for stamp, p, q in got:
        tau = stamp - t0
        np.testing.assert_allclose(p, [0.2, 0.0, 0.05], atol=1e-15)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
        expected = axis_angle(axis, -1.5 * tau) @ axis_angle([0.0, 1.0, 0.0], 0.6)
        np.testing.assert_allclose(rotation(q), expected, atol=1e-12)
    # the world axis is fixed by the spin: R(t) R(0)^T leaves it where it is, turned by rate * t
    r0 = rotation(got[0][2])
    for stamp, _, q in got[1:]:
        turn = rotation(q) @ r0.T
        np.testing.assert_allclose(turn @ axis, axis, atol=1e-12)
        angle = math.acos(np.clip((np.trace(turn) - 1) / 2, -1, 1))
        assert angle == pytest.approx(abs(math.remainder(1.5 * (stamp - t0), 2 * math.pi)), abs=1e-9)


def test_the_control_ball_is_still_driven_on_its_own_topic_unrotated(drive):
    got, driver, peer = drive(["--path", "line", "--size", "0.2", "--speed", "0.4", "--height", "0.06"],
                              TIMES, "control_sphere/pose")
    assert driver.get_name() == "ball_driver"
    assert peer.count_publishers("colliders/control_sphere/pose") == 0
    t0 = got[0][0]
    for stamp, p, q in got:
        s = (0.4 * (stamp - t0)) % 0.8  # back and forth over [-0.2, 0.2] along x
        x = s - 0.2 if s < 0.4 else 0.6 - s
        np.testing.assert_allclose(p, [x, 0.0, 0.06], atol=1e-12)
        np.testing.assert_array_equal(q, [0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("argv, words", [
    (["--collider", "2scoop"], "--collider must be a collider name"),
    (["--collider", "colliders/x"], "--collider must be a collider name"),
    (["--spin-axis", "0", "0", "0", "--spin-rate", "1"], "--spin-axis must not be zero-length"),
    (["--spin-rate", "nan"], "--spin-rate must be finite"),
    (["--spin-rate", "1e7"], "--spin-rate must be finite and at most 1e+06"),
    (["--orientation", "0", "0", "0", "0"], "--orientation must be a non-zero quaternion"),
    (["--orientation", "0", "inf", "0", "1"], "--orientation must be a non-zero quaternion"),
    (["--frame-id", ""], "--frame-id '': frame_id must not be empty"),  # sim_node refuses such poses
    (["--frame-id", "/"], "--frame-id '/': frame_id '/' names no frame"),
])
def test_bad_options_are_refused_by_name(argv, words, capsys):
    with pytest.raises(SystemExit):
        parse(argv)
    assert words in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["--speed", "inf"], "--speed must be finite"),
    (["--speed", "nan"], "--speed must be finite"),
    (["--speed", "0"], "--speed must be > 0 m/s"),
    (["--speed", "2e4"], "--speed must be <= 10000 m/s"),
    (["--size", "inf"], "--size must be finite"),
    (["--size", "-0.1"], "--size must be > 0 m"),
    (["--height", "nan"], "--height must be finite"),
    (["--height=-inf"], "--height must be finite"),
    (["--height", "2e4"], "--height must be <= 10000 m"),
    (["--x", "inf"], "--x must be finite"),
    (["--y=-1e5"], "--y must be >= -10000 m"),
    (["--x", "9999.9", "--size", "0.2"], "--x: the figure8 path reaches 10000.1 m"),
    (["--path", "loop", "--height", "-9999.9", "--size", "0.2"], "--height: the loop path reaches -10000.1 m"),
    (["--rate", "inf"], "--rate must be finite"),
    (["--rate", "0"], "--rate must be > 0 Hz"),
    (["--rate", "-50"], "--rate must be > 0 Hz"),
    (["--rate", "1e5"], "--rate must be <= 1000 Hz"),
    (["--duration", "-5"], "--duration must be >= 0 s"),
    (["--duration", "nan"], "--duration must be finite"),
    (["--spin-rate", "157.1", "--rate", "50"], "--spin-rate 157.1 rad/s at --rate 50 Hz turns 3.142 rad between poses"),
    (["--spin-rate", "-10", "--rate", "2"], "half a turn or more"),
])
def test_numbers_a_pose_stream_cannot_carry_are_refused_by_name(argv, words, capsys):
    with pytest.raises(SystemExit) as exit_:
        parse(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert words in err, err


def test_just_under_half_a_turn_per_pose_and_the_bounds_themselves_are_accepted():
    args = parse(["--spin-rate", "157", "--rate", "50", "--speed", "1e4", "--x", "-9999.75", "--size", "0.25",
                  "--duration", "0"])
    assert args.spin_rate == 157.0 and args.rate == 50.0 and args.speed == 1e4
    assert parse(["--rate", "1000", "--path", "hold", "--height", "1e4", "--x", "1e4"]).rate == 1000.0


def test_help_says_how_fast_a_spin_may_be(capsys):
    with pytest.raises(SystemExit) as exit_:
        parse(["--help"])
    assert exit_.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "less than half a turn between poses" in out and "|spin-rate| < pi x rate" in out
