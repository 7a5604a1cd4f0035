"""sim_node's sensors: each of the scene's ``sensors:`` on topics of its own (runtime/sensor_frames.py
names them), rendered on the simulation's device when its period of simulation time has passed
and only for the topics someone subscribes to; stamped with the simulation time of the state it
shows. Images and clouds go out from the hand-off thread (outputs.py), the small messages at once."""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import MapMetaData
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from impetus_ros.runtime.sensor_frames import IMAGE, POINT_CLOUD2, SensorSchedule, sensor_messages, topics_of

MSG_TYPES = {IMAGE: Image, POINT_CLOUD2: PointCloud2, "sensor_msgs/msg/CameraInfo": CameraInfo,
             "geometry_msgs/msg/PoseStamped": PoseStamped, "nav_msgs/msg/MapMetaData": MapMetaData}
BIG = (Image, PointCloud2)  # published from the hand-off thread, with the images' QoS


class SensorOutputs:
    def __init__(self, node, world, qos, handoff):
        self.handoff = handoff
        self.rig = world.sensors
        self.schedule = SensorSchedule(world.scene.sensors, world.dt)
        self.published: dict[str, int] = {}
        self.render_seconds = 0.0  # main-thread time of the last sensor frame
        self._pubs: dict[str, dict] = {}
        for spec in world.scene.sensors:
            pubs = {}
            for topic, msgtype in topics_of(spec).items():
                key = topic.rsplit("/", 1)[-1]
                pubs[key] = node.create_publisher(MSG_TYPES[msgtype], topic, qos if MSG_TYPES[msgtype] in BIG else 10)
                self.published[f"{spec.name}/{key}"] = 0
            self._pubs[spec.name] = pubs

    def publish_due(self, sim_time: float, stamp: tuple[int, int], frame_id: str):
        """Render and publish every sensor whose time has come, for its subscribed topics."""
        t0 = time.perf_counter()
        sent = False
        for name in self.schedule.due(sim_time):
            pubs = self._pubs[name]
            wanted = {k for k, p in pubs.items() if p.get_subscription_count()}
            if not wanted:
                continue
            for key, data in sensor_messages(self.rig, name, stamp, frame_id, wanted).items():
                self._send(f"{name}/{key}", pubs[key], data)
            sent = True
        if sent:
            self.render_seconds = time.perf_counter() - t0

    def _send(self, counter: str, publisher, data: bytes):
        if publisher.msg_type in BIG:
            def done():
                self.published[counter] += 1
            self.handoff.submit(f"sensors/{counter}", publisher, np.frombuffer(data, np.uint8), done)
        else:
            publisher.publish(data)
            self.published[counter] += 1
