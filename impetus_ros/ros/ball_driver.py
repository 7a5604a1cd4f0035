"""ball_driver: publish a pose along a path, so the control ball or any kinematic collider can
be driven without code.

    ball_driver --path figure8 --speed 0.4 --height 0.06 --size 0.2
    ball_driver --collider scoop --path loop --size 0.08 --height 0.1 --speed 0.15
    ball_driver --collider paddle --path hold --spin-axis 0 0 1 --spin-rate 3.0

The control ball (the default, ``--collider control_sphere``) is posed on control_sphere/pose;
any other collider on colliders/<name>/pose. With ``--spin-rate`` the orientation turns about
``--spin-axis`` (world frame) at that many rad/s, starting from ``--orientation``.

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

from impetus_ros.physics import limits
from impetus_ros.runtime.frame_id import frame_id_refusal
from impetus_ros.runtime.inputs import CONTROL_SPHERE, pose_topic

PATHS = ("circle", "line", "figure8", "loop", "hold")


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
    if path == "loop":  # a circle in the x-z plane: down on the +x side, along the bottom towards -x, up
        a = speed * t / size
        return np.array([cx + size * math.cos(a), cy, height - size * math.sin(a)])
    if path == "hold":  # stay at the centre (a paddle or an auger that only spins)
        return np.array([cx, cy, height])
    raise ValueError(f"unknown path {path!r}; choose one of {', '.join(PATHS)}")


def spin_orientation(t: float, axis, rate: float, start=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    """Unit quaternion (x y z w) at time t: ``start`` turned by rate * t about the world ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    half = 0.5 * rate * t
    turn = np.concatenate([math.sin(half) * axis / np.linalg.norm(axis), [math.cos(half)]])
    return _quaternion_product(turn, np.asarray(start, dtype=np.float64))


def _quaternion_product(a, b) -> np.ndarray:
    """a * b (x y z w): rotate by b, then by a."""
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv), [aw * bw - av @ bv]])


class BallDriver(Node):
    def __init__(self, args, **kwargs):
        name = "ball_driver" if args.collider == CONTROL_SPHERE else f"ball_driver_{args.collider}"
        super().__init__(name, **kwargs)
        self.args = args
        self.topic = pose_topic(args.collider)
        self.pub = self.create_publisher(PoseStamped, self.topic, 10)
        self.t0 = None
        self.create_timer(1.0 / args.rate, self.tick)
        spin = f", spinning {args.spin_rate} rad/s about {args.spin_axis}" if args.spin_rate else ""
        self.get_logger().info(f"{self.topic}: {args.path} path, {args.speed} m/s, size {args.size} m at "
                               f"height {args.height} m{spin}, {args.rate} Hz "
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
        q = spin_orientation(t - self.t0, a.spin_axis, a.spin_rate, a.orientation)
        msg = PoseStamped()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = a.frame_id
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        self.pub.publish(msg)


# The accepted range of each number; a path must also stay within the scene's coordinates.
SPEED = limits.Range(0.0, limits.SPEED.hi, "m/s", lo_open=True)
SIZE = limits.Range(0.0, limits.COORDINATE.hi, "m", lo_open=True)
RATE = limits.Range(0.0, 1000.0, "Hz", lo_open=True)  # faster only loads DDS: no step is that short
DURATION = limits.Range(0.0, math.inf, "s")
# How far each path reaches from its centre along x, y and z, in units of --size.
PATH_REACH = {"circle": (1.0, 1.0, 0.0), "line": (1.0, 0.0, 0.0), "figure8": (1.0, 0.5, 0.0),
              "loop": (1.0, 0.0, 1.0), "hold": (0.0, 0.0, 0.0)}


def parse(argv):
    ap = argparse.ArgumentParser(prog="ball_driver", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--collider", default=CONTROL_SPHERE,
                    help="name of the collider to drive (control_sphere: the control ball)")
    ap.add_argument("--path", choices=PATHS, default="figure8",
                    help="loop: a circle in the x-z plane about height; hold: stay at the centre")
    ap.add_argument("--speed", type=float, default=0.4, help=f"m/s along the path ({SPEED.text()})")
    ap.add_argument("--size", type=float, default=0.2, help=f"half-extent of the path, m ({SIZE.text()})")
    ap.add_argument("--height", type=float, default=0.06,
                    help="z of the path: the ball's centre, a collider's origin, m")
    ap.add_argument("--x", type=float, default=0.0, help="path centre x, m")
    ap.add_argument("--y", type=float, default=0.0, help="path centre y, m (the path stays within "
                                                         f"+-{limits.COORDINATE.hi:g} m on every axis)")
    ap.add_argument("--orientation", type=float, nargs=4, default=[0.0, 0.0, 0.0, 1.0],
                    metavar=("X", "Y", "Z", "W"), help="starting orientation (quaternion)")
    ap.add_argument("--spin-axis", type=float, nargs=3, default=[0.0, 0.0, 1.0], metavar=("X", "Y", "Z"),
                    help="world-frame axis the orientation turns about")
    ap.add_argument("--spin-rate", type=float, default=0.0,
                    help="rad/s about --spin-axis (0: no spin); less than half a turn between poses, "
                         "|spin-rate| < pi x rate: the receiver takes the angular velocity from "
                         "successive orientations, and half a turn or more reads as a slower or "
                         "backward spin")
    ap.add_argument("--rate", type=float, default=50.0, help=f"poses per second ({RATE.text()})")
    ap.add_argument("--frame-id", default="world")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many s (0: never)")
    ap.add_argument("--wall-time", dest="sim_time", action="store_false",
                    help="use wall time instead of /clock")
    args = ap.parse_args(argv)
    for name, rule in (("speed", SPEED), ("size", SIZE), ("height", limits.COORDINATE), ("x", limits.COORDINATE),
                       ("y", limits.COORDINATE), ("rate", RATE), ("duration", DURATION)):
        try:
            rule.check(getattr(args, name), f"--{name}")
        except ValueError as exc:
            ap.error(str(exc))
    for name, reach in zip(("x", "y", "height"), PATH_REACH[args.path]):
        centre = getattr(args, name)
        far = centre + math.copysign(reach * args.size, centre)
        if abs(far) > limits.COORDINATE.hi:
            ap.error(f"--{name}: the {args.path} path reaches {far:g} m (--{name} {centre:g} and --size "
                     f"{args.size:g}), beyond +-{limits.COORDINATE.hi:g} m")
    why = frame_id_refusal(args.frame_id)
    if why:  # sim_node refuses every pose that names no frame
        ap.error(f"--frame-id {args.frame_id!r}: {why}")
    if not limits.COLLIDER_NAME.fullmatch(args.collider):
        ap.error(f"--collider must be a collider name (letters, digits and underscores, not starting "
                 f"with a digit, at most 64 characters), got {args.collider!r}")
    if not math.isfinite(args.spin_rate) or abs(args.spin_rate) > limits.ANGULAR_SPEED.hi:
        ap.error(f"--spin-rate must be finite and at most {limits.ANGULAR_SPEED.hi:g} rad/s in size, "
                 f"got {args.spin_rate}")
    turn = abs(args.spin_rate) / args.rate
    if turn >= math.pi:
        ap.error(f"--spin-rate {args.spin_rate:g} rad/s at --rate {args.rate:g} Hz turns {turn:.4g} rad between "
                 f"poses, half a turn or more: a pose stream cannot carry it (the receiver takes the angular "
                 f"velocity from successive orientations and would read a slower or backward spin); "
                 f"raise --rate above {abs(args.spin_rate) / math.pi:.4g} Hz or lower --spin-rate")
    for name, zero in (("spin_axis", "must not be zero-length"), ("orientation", "must be a non-zero quaternion")):
        v = np.asarray(getattr(args, name), dtype=np.float64)
        if not np.isfinite(v).all() or not np.abs(v).max() > 0.0:
            ap.error(f"--{name.replace('_', '-')} {zero} of finite numbers, got {' '.join(map(str, v))}")
        v = v / np.abs(v).max()  # scaled first: 1e300 or 1e-300 components normalise too
        setattr(args, name, v / np.linalg.norm(v))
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
