"""sim_node in-process, over real DDS on localhost: topics, control ball, parameters, services."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import Marker, MarkerArray

from node_helpers import call, collect

def test_topics_arrive_with_types_counts_and_frame(ros):
    node, peer, spin_until = ros
    poses = collect(peer, PoseArray, "particles/poses")
    markers = collect(peer, MarkerArray, "particles/markers")
    clocks = collect(peer, Clock, "/clock")
    diags = collect(peer, DiagnosticArray, "/diagnostics")
    assert spin_until(lambda: len(poses) >= 3 and markers and len(clocks) >= 3 and diags)
    n = node.world.count
    assert len(poses[-1].poses) == n and poses[-1].header.frame_id == "world"
    m = markers[-1].markers
    assert m[0].action == Marker.DELETEALL
    assert m[1].type == Marker.SPHERE_LIST and len(m[1].points) == len(m[1].colors) == n
    assert [x.type for x in m[2:]] == [Marker.SPHERE, Marker.CUBE, Marker.CUBE]  # ball, 2 planes
    stamps = [c.clock.sec + 1e-9 * c.clock.nanosec for c in clocks]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    keys = {kv.key for kv in diags[-1].status[0].values}
    assert {"particles", "device", "step_time_ms", "real_time_factor", "dropped_particles",
            "max_penetration", "kinetic_energy", "steps_skipped"} <= keys


def stamp_of(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_poses_on_the_wire_are_the_world_state_at_their_stamp(ros):
    """Paused, the state holds still: a message stamped with the paused time carries exactly it."""
    node, peer, spin_until = ros
    poses = collect(peer, PoseArray, "particles/poses")
    assert spin_until(lambda: node.world.time > 0.05 and poses)  # the layer is still settling
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=True)).success
    paused_at = node._stamp()
    expected = node.world.state()["position"].astype(np.float64)  # float32 widens exactly

    def stamped_now():
        return [m for m in poses if (m.header.stamp.sec, m.header.stamp.nanosec) == paused_at]

    assert spin_until(stamped_now)
    got = np.array([[q.position.x, q.position.y, q.position.z] for q in stamped_now()[0].poses])
    np.testing.assert_array_equal(got, expected)
    # and the comparison tells states apart: the first message (earlier stamp) differs
    first = poses[0]
    assert stamp_of(first) < paused_at[0] + 1e-9 * paused_at[1]
    assert not np.array_equal([[q.position.x, q.position.y, q.position.z] for q in first.poses], got)


def test_a_state_goes_out_once_per_stamp_while_stepping_and_again_while_paused(ros):
    """The publish timer firing twice between two steps (a slow tick), or after a reset at the
    same simulation time, sends nothing the second time: a repeated stamp would give a consumer a
    zero dt. Paused, the held state goes out again (and after a fault: test_sim_node_faults)."""
    node, peer, spin_until = ros
    markers = collect(peer, MarkerArray, "particles/markers")
    assert spin_until(lambda: node.world.time > 0.02 and markers)
    node.publish_state()  # (nothing new if the timer has just published this stamp)
    sent = node.published["markers"]
    node.publish_state()  # no step in between
    assert node.published["markers"] == sent
    node._on_reset(Trigger.Request(), Trigger.Response())  # the state changes, the stamp does not
    node.publish_state()
    assert node.published["markers"] == sent
    node.set_parameters([Parameter("paused", value=True)])
    node.publish_state()
    node.publish_state()
    assert node.published["markers"] == sent + 2


def test_nothing_is_encoded_without_subscribers(ros):
    node, peer, spin_until = ros
    spin_until(lambda: node.world.time > 0.05)
    assert node.published["poses"] == node.published["markers"] == 0
    assert node.published["clock"] > 0


def test_control_sphere_pushes_the_particles_it_touches(ros):
    node, peer, spin_until = ros
    pub = peer.create_publisher(PoseStamped, "control_sphere/pose", 10)
    x_start = node.world.state()["position"].copy()
    assert spin_until(lambda: node.world.time > 0.3)
    x0 = node.world.state()["position"].copy()
    resting = np.linalg.norm(x0 - x_start, axis=1).max()
    assert resting < 1e-3  # untouched, the layer stays where it is
    t = [0.0]

    def drive():  # sweep the ball through the layer along +x at 0.5 m/s, stamped in sim time
        msg = PoseStamped()
        msg.header.frame_id = "world"
        t[0] += 0.01
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t[0]), int((t[0] % 1) * 1e9)
        msg.pose.position.x, msg.pose.position.z = -0.2 + 0.5 * t[0], 0.02
        pub.publish(msg)
        return t[0] > 0.8

    assert spin_until(drive, timeout=30)
    spin_until(lambda: False, timeout=0.5)
    assert node.world.ball_position[0] > 0.1
    moved = np.linalg.norm(node.world.state()["position"] - x0, axis=1)
    on_path = (np.abs(x0[:, 1]) < 0.03) & (x0[:, 0] < 0.15)
    assert moved[on_path].min() > 10 * resting  # everything in the ball's path was pushed


def test_nan_and_absurd_poses_are_rejected_and_the_node_survives(ros):
    node, peer, spin_until = ros
    pub = peer.create_publisher(PoseStamped, "control_sphere/pose", 10)
    before = node.world.ball_position.copy()
    for bad in ([math.nan, 0, 0], [0, math.inf, 0], [1e9, 0, 0]):
        msg = PoseStamped()
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = bad
        pub.publish(msg)
    t0 = node.world.time
    assert spin_until(lambda: node.world.time > t0 + 0.05)
    np.testing.assert_array_equal(node.world.ball_position, before)
    assert np.isfinite(node.world.state()["position"]).all()


def test_parameters_accepted_and_refused_through_the_service(ros):
    node, peer, spin_until = ros
    client = AsyncParameterClient(peer, "sim_node")
    assert spin_until(lambda: client.services_are_ready())

    def set_(name, value):
        fut = client.set_parameters([Parameter(name, value=value)])
        assert spin_until(fut.done)
        return fut.result().results[0]

    assert set_("restitution", 0.7).successful and node.world.restitution == 0.7
    assert set_("friction", 0.0).successful and "friction" not in node.world.stages[-1]
    assert set_("gravity", [0.0, 0.0, -1.62]).successful
    np.testing.assert_array_equal(node.world.gravity, [0, 0, -1.62])
    r = set_("restitution", 1.5)
    assert not r.successful and "out of range" in r.reason
    assert node.world.restitution == 0.7
    r = set_("gravity", [0.0, 0.0])
    assert not r.successful and "gravity must be 3" in r.reason
    assert not set_("frame_id", "").successful
    r = set_("scene", "/tmp/other.yaml")
    assert not r.successful and "read-only" in r.reason
    assert not set_("rate_hz", 0.0).successful
    assert set_("rate_hz", 20.0).successful
    assert set_("dt", 2.5e-4).successful and node.world.dt == 2.5e-4
    t0 = node.world.time
    assert spin_until(lambda: node.world.time > t0 + 0.01)  # still running


def test_pause_step_and_reset(ros):
    node, peer, spin_until = ros
    clocks = collect(peer, Clock, "/clock")
    assert spin_until(lambda: node.world.time > 0.02)
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=True)).success
    t_paused = node.world.time
    spin_until(lambda: False, timeout=0.3)
    assert node.world.time == t_paused
    r = call(peer, spin_until, Trigger, "/sim_node/step", Trigger.Request())
    assert r.success and node.world.time == pytest.approx(t_paused + 4 * node.world.dt)
    before_reset = node.sim_time
    r = call(peer, spin_until, Trigger, "/sim_node/reset", Trigger.Request())
    assert r.success and node.world.time == 0.0
    np.testing.assert_allclose(node.world.state()["position"], node.world.scene.position, atol=1e-6)
    assert node.sim_time == pytest.approx(before_reset)  # simulation time stays monotonic
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=False)).success
    n = len(clocks)
    assert spin_until(lambda: len(clocks) > n + 3)
    stamps = [c.clock.sec + 1e-9 * c.clock.nanosec for c in clocks]
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    r = call(peer, spin_until, Trigger, "/sim_node/step", Trigger.Request())
    assert not r.success and "not paused" in r.message
