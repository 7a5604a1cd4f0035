"""ball_driver: publish control_sphere/pose along a path, so the ball can be driven without code.

    ball_driver --path figure8 --speed 0.4 --height 0.06 --size 0.2

By default it runs on simulation time (/clock from sim_node): the path is traced at ``speed``
in simulated seconds whatever the real-time factor, and the stamps let sim_node derive the
ball's velocity.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

PATHS = ("circle", "line", "figure8")


def path_point(path: str, t: float, speed: float, size: float, height: float,
               centre=(0.0, 0.0)) -> np.ndarray:
    """Position at time t on a closed path of half-extent ``size`` traced at ~``speed`` m/s."""
    cx, cy = centre
    if path == "circle":
        a = speed * t / size
        return np.array([cx + size * math.cos(a), cy + size * math.sin(a), height])
    if path == "line":  # back and forth along x over [-size, size]
        s = (speed * t) % (4 * size)
        x = s - size if s < 2 * size else 3 * size - s
        return np.array([cx + x, cy, height])
    if path == "figure8":  # lemniscate of Gerono; its mean speed is ~1.2 * size * da/dt
        a = speed * t / (1.2 * size)
        return np.array([cx + size * math.sin(a), cy + size * math.sin(a) * math.cos(a), height])
    raise ValueError(f"unknown path {path!r}; choose one of {', '.join(PATHS)}")


class BallDriver(Node):
    def __init__(self, args, **kwargs):
        super().__init__("ball_driver", **kwargs)
        self.args = args
        self.pub = self.create_publisher(PoseStamped, "control_sphere/pose", 10)
        self.t0 = None
        self.create_timer(1.0 / args.rate, self.tick)
        self.get_logger().info(f"{args.path} path, {args.speed} m/s, size {args.size} m at "
                               f"height {args.height} m, {args.rate} Hz "
                               f"({'simulation' if args.sim_time else 'wall'} time)")

    def tick(self):
        now = self.get_clock().now()
        t = now.nanoseconds * 1e-9
        if t == 0.0:
            return  # sim time not received yet
        if self.t0 is None:
            self.t0 = t
        a = self.args
        if a.duration and t - self.t0 > a.duration:
            raise SystemExit(0)
        p = path_point(a.path, t - self.t0, a.speed, a.size, a.height, (a.x, a.y))
        msg = PoseStamped()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = a.frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        msg.pose.orientation.w = 1.0
        self.pub.publish(msg)


def parse(argv):
    ap = argparse.ArgumentParser(prog="ball_driver", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--path", choices=PATHS, default="figure8")
    ap.add_argument("--speed", type=float, default=0.4, help="m/s along the path")
    ap.add_argument("--size", type=float, default=0.2, help="half-extent of the path, m")
    ap.add_argument("--height", type=float, default=0.06, help="z of the ball centre, m")
    ap.add_argument("--x", type=float, default=0.0, help="path centre x, m")
    ap.add_argument("--y", type=float, default=0.0, help="path centre y, m")
    ap.add_argument("--rate", type=float, default=50.0, help="poses per second")
    ap.add_argument("--frame-id", default="world")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many s (0: never)")
    ap.add_argument("--wall-time", dest="sim_time", action="store_false",
                    help="use wall time instead of /clock")
    args = ap.parse_args(argv)
    for name in ("speed", "size", "rate"):
        if not getattr(args, name) > 0:
            ap.error(f"--{name} must be > 0")
    return args


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = BallDriver(args, parameter_overrides=[Parameter("use_sim_time", value=args.sim_time)])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
