"""sim_node's pose topics over real DDS: a pose with an empty frame_id is refused, a refused
collider pose names the collider, a pose sent to a static collider's topic is refused with the
reason (counted on /diagnostics like every other refusal), never dropped unheard."""
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Log

from node_helpers import collect

SCENE = str(Path(__file__).parent / "scenes" / "colliders_small.yaml")


def pose(position, frame="world", stamp=0.0):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1) * 1e9))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(c) for c in position)
    msg.pose.orientation.w = 1.0
    return msg


def send(peer, spin_until, topic, msg, until):
    pub = peer.create_publisher(PoseStamped, topic, 10)
    assert spin_until(lambda: pub.get_subscription_count() > 0), f"nobody listens on {topic}"
    pub.publish(msg)
    assert spin_until(until, timeout=5)


def rejections(logs):
    return [m.msg for m in logs if m.name == "sim_node" and "rejected" in m.msg]


def test_a_pose_with_an_empty_frame_id_is_refused_and_counted(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE)
    logs = collect(peer, Log, "/rosout")
    world = node.world
    for topic, name in (("/control_sphere/pose", "control_sphere"), ("/colliders/paddle/pose", "paddle")):
        here = world.collider_pose(name)[0].copy()
        before = node.reject.counts["frame"]
        send(peer, spin_until, topic, pose(here, frame=""),
             lambda b=before: node.reject.counts["frame"] > b)
        np.testing.assert_array_equal(world.collider_pose(name)[0], here)
    assert spin_until(lambda: sum("frame_id ''" in m for m in rejections(logs)) >= 1, timeout=5)
    assert any(m.startswith("control_sphere/pose rejected: frame_id '', expected 'world'")
               for m in rejections(logs)), rejections(logs)


def test_a_refused_collider_pose_names_the_collider(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE, paused=True)  # no time passes: no jump allowed
    logs = collect(peer, Log, "/rosout")
    far = node.world.collider_pose("paddle")[0] + [1.0, 0.0, 0.0]
    send(peer, spin_until, "/colliders/paddle/pose", pose(far),
         lambda: any("paddle cannot jump" in m for m in rejections(logs)))
    assert not any("ball" in m for m in rejections(logs)), rejections(logs)


def test_a_pose_for_a_static_collider_is_refused_with_the_reason(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE)
    logs = collect(peer, Log, "/rosout")
    diagnostics = collect(peer, DiagnosticArray, "/diagnostics")
    here = node.world.collider_pose("plate")[0].copy()
    send(peer, spin_until, "/colliders/plate/pose", pose(here + [0.0, 0.0, 0.01]),
         lambda: any("colliders/plate/pose rejected" in m for m in rejections(logs)))
    assert any("collider 'plate' is static: it takes no pose" in m for m in rejections(logs))
    assert node.reject.counts["static"] == 1
    np.testing.assert_array_equal(node.world.collider_pose("plate")[0], here)
    assert spin_until(lambda: diagnostics and "static: 1" in {
        kv.key: kv.value for kv in diagnostics[-1].status[0].values}["rejected_poses"], timeout=5)


def test_the_start_up_log_says_which_colliders_take_no_pose(ros_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    node, peer, spin_until = ros_node(scene=SCENE)
    logs = []  # /rosout keeps its last messages for late subscribers (transient local)
    peer.create_subscription(Log, "/rosout", logs.append,
                             QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    line = "static colliders take no pose: plate (a pose on colliders/plate/pose is refused)"
    assert spin_until(lambda: any(m.name == "sim_node" and m.msg == line for m in logs), timeout=5), \
        [m.msg for m in logs]
