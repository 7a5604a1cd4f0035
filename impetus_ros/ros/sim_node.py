"""sim_node: steps the particle world on a timer and publishes it to ROS.

A thin adapter: the physics lives in impetus_ros.physics (no ROS there); this file maps
parameters, topics and services onto the World API, and writes the two big messages as
numpy-built CDR bytes (impetus_ros.ros.cdr), only when someone subscribes.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, PoseStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from impetus_ros.physics import NonFiniteStateError, SceneError, World

from . import cdr

MAX_BALL_COORD = 1.0e4  # m: a pose farther than this is a bug upstream, not a ball position
MAX_BALL_SPEED = 1.0e3  # m/s
BALL_HOLD_AFTER = 0.5  # s without a pose: the ball stops (no dead reckoning into the void)


def default_scene() -> str:
    """The installed config/default.yaml (ament share dir), else the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory("impetus_ros")) / "config" / "default.yaml"
        if path.exists():
            return str(path)
    except Exception:  # not installed through colcon/ament: fall back to the source tree
        pass
    return str(Path(__file__).resolve().parents[2] / "config" / "default.yaml")


def _double(lo, hi, text, step=0.0):
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=float(lo), to_value=float(hi), step=step)])


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sim_node", **kwargs)
        ro = dict(read_only=True)
        self.declare_parameter("scene", default_scene(), ParameterDescriptor(
            description="scene YAML file (read-only: restart to change)", **ro))
        self.declare_parameter("device", "auto", ParameterDescriptor(
            description="auto | cpu | cuda | cuda:N (read-only)", **ro))
        try:
            self.world = World.from_scene(self.get_parameter("scene").value,
                                          device=self._device_param())
        except SceneError as exc:
            raise SystemExit(f"sim_node: {exc}") from None
        w = self.world
        self.declare_parameter("rate_hz", 50.0, _double(1.0, 1000.0, "physics timer rate"))
        self.declare_parameter("dt", w.dt, _double(1e-6, 0.01, "physics step, s (checked "
                                                   "against the stable limit of the stiffest contact)"))
        self.declare_parameter("steps_per_tick", 0, ParameterDescriptor(
            description="physics steps per timer tick; 0: real time (1 / (rate_hz * dt))",
            integer_range=[IntegerRange(from_value=0, to_value=100000, step=1)]))
        self.declare_parameter("publish_rate_hz", 30.0, _double(0.1, 1000.0,
                                                                "poses/markers publish rate"))
        self.declare_parameter("frame_id", "world", ParameterDescriptor(
            description="header.frame_id of published messages; expected on control poses"))
        self.declare_parameter("publish_clock", True, ParameterDescriptor(
            description="publish simulation time on /clock"))
        self.declare_parameter("restitution", w.restitution, _double(0.0, 1.0, "material restitution"))
        self.declare_parameter("friction", w.friction, _double(0.0, 10.0, "Coulomb friction coefficient"))
        self.declare_parameter("gravity", [float(g) for g in w.gravity], ParameterDescriptor(
            description="gravity vector, m/s^2 (3 finite values, |g| <= 1000)"))
        self.declare_parameter("paused", False, ParameterDescriptor(description="stop stepping"))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        reliable = QoSProfile(depth=2, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
        self.pub_poses = self.create_publisher(PoseArray, "particles/poses", reliable)
        self.pub_markers = self.create_publisher(MarkerArray, "particles/markers", reliable)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(PoseStamped, "control_sphere/pose", self._on_ball_pose, 10)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)

        self.time_offset = 0.0  # sim time before the last reset: /clock never goes back
        self.fault: str | None = None
        self._last_ball = None  # (stamp seconds, position) of the last accepted pose
        self._last_ball_wall = None
        self._step_wall = 0.0  # EMA of wall seconds per tick's stepping
        self._rtf_window = [time.monotonic(), self.sim_time]
        self.rtf = 0.0
        self.published = {"poses": 0, "markers": 0, "clock": 0, "diagnostics": 0}
        # SPHERE_LIST has one scale for all: the median diameter (radii are fixed per scene)
        self.marker_diameter = 2.0 * float(np.median(w.radius)) if w.count else 0.0
        self.step_timer = self.create_timer(1.0 / self._p("rate_hz"), self._on_tick)
        self.pub_timer = self.create_timer(1.0 / self._p("publish_rate_hz"), self.publish_state)
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(
            f"{w.count} particles on {w.device}, dt {w.dt:g} s x {w.substeps} substep(s); "
            f"stages: {' -> '.join(w.stages) or 'none'}")

    # ---- parameters ---------------------------------------------------------------------------
    def _p(self, name):
        return self.get_parameter(name).value

    def _device_param(self):
        d = self.get_parameter("device").value
        return None if d == "auto" else d

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        """Reasons beyond the declared ranges (which rclpy checks itself)."""
        for p in params:
            if p.name == "gravity":
                g = list(p.value) if p.value is not None else []
                if len(g) != 3 or not all(math.isfinite(x) and abs(x) <= 1000 for x in g):
                    return SetParametersResult(successful=False, reason=(
                        f"gravity must be 3 finite values with |g_i| <= 1000, got {g}"))
            elif p.name == "frame_id" and not p.value:
                return SetParametersResult(successful=False, reason="frame_id must not be empty")
            elif p.name == "dt":
                limit = self.world.stable_dt()
                if self.world.scene.substeps is not None and p.value / self.world.scene.substeps > limit:
                    return SetParametersResult(successful=False, reason=(
                        f"dt {p.value:g} s exceeds the stable limit {limit:.3g} s with "
                        f"{self.world.scene.substeps} fixed substeps"))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]):
        w = self.world
        for p in params:
            if p.name == "restitution":
                w.set_material(restitution=p.value)
            elif p.name == "friction":
                w.set_material(friction=p.value)
            elif p.name == "gravity":
                w.set_gravity(p.value)
            elif p.name == "dt":
                w.set_dt(p.value)
            elif p.name == "rate_hz":
                self.step_timer.destroy()
                self.step_timer = self.create_timer(1.0 / p.value, self._on_tick)
            elif p.name == "publish_rate_hz":
                self.pub_timer.destroy()
                self.pub_timer = self.create_timer(1.0 / p.value, self.publish_state)

    # ---- stepping -----------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        return self.time_offset + self.world.time

    def steps_per_tick(self) -> int:
        n = self._p("steps_per_tick")
        return n if n > 0 else max(1, round(1.0 / (self._p("rate_hz") * self.world.dt)))

    def _on_tick(self):
        if self._p("paused") or self.fault:
            return
        self.advance()

    def advance(self):
        w = self.world
        if (self._last_ball_wall is not None and w.ball_velocity is not None
                and time.monotonic() - self._last_ball_wall > BALL_HOLD_AFTER):
            w.ball_velocity = np.zeros(3)
        t0 = time.perf_counter()
        try:
            w.step(self.steps_per_tick())
        except NonFiniteStateError as exc:
            self.fault = str(exc)
            self.get_logger().error(f"{exc}; stepping stopped, call ~/reset to recover")
        self._step_wall = 0.8 * self._step_wall + 0.2 * (time.perf_counter() - t0)
        if self._p("publish_clock"):
            self.pub_clock.publish(Clock(clock=self._stamp_msg()))
            self.published["clock"] += 1

    def _stamp(self):
        return cdr.split_stamp(self.sim_time)

    def _stamp_msg(self):
        sec, nsec = self._stamp()
        return Time(sec=sec, nanosec=nsec)

    # ---- publishing ---------------------------------------------------------------------------
    def publish_state(self):
        want_poses = self.pub_poses.get_subscription_count() > 0
        want_markers = self.pub_markers.get_subscription_count() > 0
        if not (want_poses or want_markers):
            return  # nobody listens: encode nothing
        w, stamp, frame = self.world, self._stamp(), self._p("frame_id")
        x = w.positions()
        if want_poses:
            self.pub_poses.publish(cdr.pose_array(stamp, frame, x, w.orientations()))
            self.published["poses"] += 1
        if want_markers:
            speed = np.linalg.norm(w.velocities(), axis=1)
            ball = None
            if w.ball_position is not None:
                ball = (w.ball_position, w.scene.control_sphere["radius"])
            self.pub_markers.publish(cdr.marker_array(stamp, frame, x, self.marker_diameter,
                                                      cdr.speed_colors(speed), ball, w.scene.planes))
            self.published["markers"] += 1

    def publish_diagnostics(self):
        now = time.monotonic()
        wall = now - self._rtf_window[0]
        if wall > 0:
            self.rtf = (self.sim_time - self._rtf_window[1]) / wall
        self._rtf_window = [now, self.sim_time]
        w = self.world
        st = w.stats()
        status = DiagnosticStatus(name="impetus_ros: physics", hardware_id=w.device)
        status.level, status.message = DiagnosticStatus.OK, "running"
        if self.fault:
            status.level, status.message = DiagnosticStatus.ERROR, self.fault
        elif self._p("paused"):
            status.message = "paused"
        elif st["dropped_particles"]:
            status.level = DiagnosticStatus.WARN
            status.message = f"slots grid dropped {st['dropped_particles']} particles"
        values = {
            "particles": st["particles"], "device": w.device,
            "step_time_ms": f"{1e3 * self._step_wall:.3f}",
            "steps_per_tick": self.steps_per_tick(), "dt": w.dt, "substeps": w.substeps,
            "real_time_factor": f"{self.rtf:.3f}", "sim_time": f"{self.sim_time:.4f}",
            "dropped_particles": st["dropped_particles"],
            "max_penetration": f"{st['max_penetration']:.6g}",
            "kinetic_energy": f"{st['kinetic_energy']:.6g}",
            "stages": " -> ".join(w.stages),
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._stamp_msg()
        self.pub_diag.publish(msg)
        self.published["diagnostics"] += 1

    # ---- control sphere -----------------------------------------------------------------------
    def _reject(self, why: str):
        self.get_logger().warn(f"control_sphere/pose rejected: {why}", throttle_duration_sec=2.0)

    def _on_ball_pose(self, msg: PoseStamped):
        w = self.world
        if w.scene.control_sphere is None:
            return self._reject("this scene has no control_sphere")
        frame = self._p("frame_id")
        if msg.header.frame_id and msg.header.frame_id != frame:
            return self._reject(f"frame_id {msg.header.frame_id!r}, expected {frame!r}")
        p = np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z])
        if not np.all(np.isfinite(p)):
            return self._reject(f"non-finite position {p.tolist()}")
        if np.abs(p).max() > MAX_BALL_COORD:
            return self._reject(f"position {p.tolist()} beyond {MAX_BALL_COORD:g} m")
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        velocity = np.zeros(3)
        if self._last_ball is not None and stamp > 0:
            dt = stamp - self._last_ball[0]
            if 0 < dt < 1.0:
                velocity = (p - self._last_ball[1]) / dt
        if np.linalg.norm(velocity) > MAX_BALL_SPEED:
            return self._reject(f"implied speed {np.linalg.norm(velocity):.3g} m/s beyond "
                                f"{MAX_BALL_SPEED:g} m/s")
        w.set_control_sphere(p, velocity)
        self._last_ball = (stamp, p)
        self._last_ball_wall = time.monotonic()

    # ---- services -----------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self.time_offset += self.world.time
        self.world.reset()
        self.fault = None
        self._last_ball = None
        response.success, response.message = True, (
            f"reset to the scene's initial state; simulation time continues at {self.sim_time:.4f} s")
        return response

    def _on_pause(self, request, response):
        self.set_parameters([Parameter("paused", Parameter.Type.BOOL, bool(request.data))])
        response.success = True
        response.message = "paused" if request.data else "running"
        return response

    def _on_step(self, request, response):
        if not self._p("paused"):
            response.success, response.message = False, "not paused: ~/step only works while paused"
        elif self.fault:
            response.success, response.message = False, self.fault
        else:
            self.advance()
            response.success, response.message = True, f"stepped to {self.sim_time:.4f} s"
        return response


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = SimNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C / SIGTERM: a clean exit, code 0
    except RCLError:
        if rclpy.ok():
            raise
        # Ctrl-C arrived while a tick was publishing: the context went away under it; clean exit.
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
