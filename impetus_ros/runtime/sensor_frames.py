"""The scene's sensors as messages, for every front end (sim_node, the Foxglove view): when each
is due, and the CDR bytes of each of its topics for the world's state now.

A sensor is due at each multiple of its period (1 / rate_hz) of simulation time: paused, it
sends nothing new; faster than real time, it keeps its rate in simulation time. Topics (relative
names), by kind:

- depth camera NAME: sensors/NAME/depth (Image 32FC1, metres along the optical axis, NaN where
  nothing is within near .. far) and sensors/NAME/camera_info (CameraInfo), both in frame
  NAME_optical (z forward, x right, y down); sensors/NAME/pose (PoseStamped: that frame in
  frame_id, since tf2 is not on this graph); sensors/NAME/points (PointCloud2, organized like the
  image: x y z of each pixel in NAME_optical, NaN where it has no return).
- height map NAME: sensors/NAME/height (Image 32FC1 in frame_id, row r at y = lower_y +
  (r + 1/2) resolution, column c at x likewise) and sensors/NAME/info (nav_msgs/MapMetaData:
  its resolution, cells and lower corner as a map's origin).
"""
from __future__ import annotations

import math

from impetus_ros.sensors.poses import optical_quaternion
from impetus_ros.wire.depth_points import depth_points
from impetus_ros.wire.image import image_32fc1
from impetus_ros.wire.sensor_messages import camera_info, map_meta_data, pose_stamped

IMAGE = "sensor_msgs/msg/Image"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
TOPICS = {  # kind: {topic key: message type}
    "depth_camera": {"depth": IMAGE, "camera_info": "sensor_msgs/msg/CameraInfo",
                     "pose": "geometry_msgs/msg/PoseStamped", "points": POINT_CLOUD2},
    "height_map": {"height": IMAGE, "info": "nav_msgs/msg/MapMetaData"},
}


def optical_frame_id(name: str) -> str:
    return f"{name}_optical"


def topics_of(spec) -> dict[str, str]:
    """{relative topic name: message type} of one sensor."""
    return {f"sensors/{spec.name}/{key}": t for key, t in TOPICS[spec.kind].items()}


class SensorSchedule:
    def __init__(self, specs, dt: float):
        self.specs = {s.name: s for s in specs}
        self.dt = dt
        self._due = {s.name: 0.0 for s in specs}

    def due(self, sim_time: float) -> list[str]:
        """The sensors whose time has come at ``sim_time``; each is then due at its next multiple."""
        slack = 0.5 * self.dt  # a state half a step short of the due time is the one due
        out = []
        for name, spec in self.specs.items():
            if sim_time + slack < self._due[name]:
                continue
            period = 1.0 / spec.rate_hz
            self._due[name] = (math.floor((sim_time + slack) / period) + 1) * period
            out.append(name)
        return out


def sensor_messages(rig, name: str, stamp: tuple[int, int], frame_id: str, wanted) -> dict[str, bytes]:
    """{topic key: CDR bytes} of sensor ``name`` for the world now, for the keys in ``wanted``
    (the image is rendered once, only when it or its points are wanted; the rest is cheap)."""
    spec = rig.specs[name]
    out = {}
    if spec.kind == "depth_camera":
        optical = optical_frame_id(name)
        if "depth" in wanted or "points" in wanted:
            image = rig.render(name)
            if "depth" in wanted:
                out["depth"] = image_32fc1(stamp, optical, image.numpy())
            if "points" in wanted:
                out["points"] = depth_points(stamp, optical, rig.points(name).numpy())
        if "camera_info" in wanted:
            p = spec.params
            out["camera_info"] = camera_info(stamp, optical, p.width, p.height, p.intrinsics()).getvalue()
        if "pose" in wanted:
            out["pose"] = pose_stamped(stamp, frame_id, *optical_quaternion(*rig.pose(name))).getvalue()
    else:
        p = spec.params
        if "height" in wanted:
            out["height"] = image_32fc1(stamp, frame_id, rig.render(name).numpy())
        if "info" in wanted:
            out["info"] = map_meta_data(stamp, p.resolution, p.cells, p.lower).getvalue()
    return out
