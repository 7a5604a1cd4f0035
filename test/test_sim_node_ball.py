"""control_sphere/pose: one clock (simulation time) for the hold timeout and the speed check, jumps
refused whatever their stamps, and one log throttle per kind of rejection."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool, Trigger

from impetus_ros.physics import limits
from impetus_ros.runtime.pose_gate import HOLD_AFTER
from node_helpers import call, collect


def pose(x, y=0.0, z=0.5, stamp=0.0, frame="world"):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), round((stamp % 1) * 1e9)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    return msg


@pytest.fixture
def driven(ros_node):
    """(node, publish, spin_until, peer) with the ball high above the layer (no contact)."""
    def start(**overrides):
        node, peer, spin_until = ros_node(**overrides)
        pub = peer.create_publisher(PoseStamped, "control_sphere/pose", 10)
        assert spin_until(lambda: pub.get_subscription_count() > 0)

        def publish(msg, until):
            pub.publish(msg)
            assert spin_until(until, timeout=5)
        return node, publish, spin_until, peer
    return start


def test_hold_timeout_runs_on_simulation_time(driven):
    node, publish, spin_until, peer = driven(paused=True)
    world = node.world
    publish(pose(0.0, stamp=1.0), lambda: np.array_equal(world.ball_position, [0.0, 0.0, 0.5]))
    # 0.1 m/s along x, from the stamps
    publish(pose(0.001, stamp=1.01), lambda: world.ball_velocity[0] > 0)
    np.testing.assert_allclose(world.ball_velocity, [0.1, 0.0, 0.0], rtol=1e-6)
    # Paused, wall time passes (longer than the hold) but simulation time does not: one tick
    # later the ball still moves on with its velocity (real-time factor ~0.003 here).
    spin_until(lambda: False, timeout=HOLD_AFTER + 0.2)
    t0 = node.sim_time
    assert call(peer, spin_until, Trigger, "/sim_node/step", Trigger.Request()).success
    np.testing.assert_allclose(world.ball_position[0], 0.001 + 0.1 * (node.sim_time - t0), rtol=1e-6)
    # Running, it stops HOLD_AFTER of simulation time after the pose, to the step.
    assert node.set_parameters([Parameter("steps_per_tick", value=50)])[0].successful
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=False)).success
    assert spin_until(lambda: node.sim_time > t0 + HOLD_AFTER + 0.05, timeout=10)
    np.testing.assert_array_equal(world.ball_velocity, [0.0, 0.0, 0.0])
    assert world.ball_position[0] == pytest.approx(0.001 + 0.1 * HOLD_AFTER, abs=0.1 * world.dt + 1e-9)


def moved_within(spin_until, w, seconds=1.0):
    """Whether the ball leaves x = 0 within ``seconds``: a pose arrives in milliseconds here."""
    return spin_until(lambda: abs(w.ball_position[0]) > 1e-9, timeout=seconds)


@pytest.mark.parametrize("odd_stamp", [0.0, 4.0, 6.5], ids=["zero", "backwards", "1.5 s later"])
def test_a_jump_is_refused_whatever_its_stamp(driven, odd_stamp):
    node, publish, spin_until, _ = driven()
    world = node.world
    publish(pose(0.0, stamp=5.0), lambda: np.array_equal(world.ball_position, [0.0, 0.0, 0.5]))
    publish(pose(9000.0, stamp=odd_stamp), lambda: True)
    assert not moved_within(spin_until, world)  # 9 km in a few ms of simulation time: refused
    # a move the elapsed simulation time allows is taken, stamp or not
    t = node.sim_time
    assert spin_until(lambda: node.sim_time > t + 0.05)
    publish(pose(0.01, stamp=odd_stamp), lambda: world.ball_position[0] > 0.005)
    assert world.ball_position[0] == pytest.approx(0.01)


def test_the_first_pose_is_compared_with_the_ball_where_it_is(driven):
    node, publish, spin_until, _ = driven()
    publish(pose(9000.0, stamp=1.0), lambda: True)
    assert not moved_within(spin_until, node.world)
    np.testing.assert_array_equal(node.world.ball_position, [0.0, 0.0, 0.5])


def test_each_kind_of_rejection_is_logged_under_its_own_throttle(driven):
    node, publish, spin_until, peer = driven()
    logs = collect(peer, Log, "/rosout")

    def ours():
        return [m.msg for m in logs if m.name == "sim_node" and "rejected" in m.msg]
    for msg in (pose(math.nan), pose(math.nan), pose(0.0, frame="map")):
        publish(msg, lambda: True)
    assert spin_until(lambda: any("frame_id 'map'" in m for m in ours()), timeout=5), ours()
    spin_until(lambda: False, timeout=0.3)
    got = ours()
    assert sum("frame_id 'map'" in m for m in got) == 1, got
    assert sum("must be finite" in m for m in got) == 1, got  # the second NaN: throttled
    assert node.reject.counts["position"] == 2  # but counted (on /diagnostics)


def test_a_ball_coasting_out_of_range_is_stopped_at_the_edge_not_a_fault(driven):
    """Dead reckoning may carry the ball past limits.COORDINATE, where World.set_control_sphere
    refuses it: the hold stops it at the edge, and stepping goes on."""
    node, publish, spin_until, _ = driven(steps_per_tick=50)
    w, edge = node.world, limits.COORDINATE.hi
    assert spin_until(lambda: node.sim_time > 1.1)  # a 10 km move is possible by now
    s = node.sim_time + 0.5
    publish(pose(edge - 5.2, stamp=s), lambda: w.ball_position[0] > 1.0)
    publish(pose(edge - 5.0, stamp=s + 0.01), lambda: w.ball_velocity[0] > 0)  # 20 m/s: 10 m to go
    t = node.sim_time
    assert spin_until(lambda: node.sim_time > t + HOLD_AFTER + 0.1, timeout=20)
    assert node.fault is None
    np.testing.assert_array_equal(w.ball_velocity, [0.0, 0.0, 0.0])
    assert w.ball_position[0] == edge
