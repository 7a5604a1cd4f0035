"""sim_node: steps the particle world on a timer and publishes it to ROS.

A thin adapter: the physics lives in impetus_ros.physics (no ROS there); this file maps
parameters (parameters.py), topics and services onto the World API; the publishing side
(poses, cloud, markers: encoded on the simulation's device, handed to Fast DDS from a thread of
their own, only when someone subscribes) is outputs.py. What the Foxglove live view does too
lives in impetus_ros.runtime: stepping bounded by a wall budget per tick (pacing.py), the
collider poses' gates and hold (inputs.py), the health on /diagnostics (health.py). No callback
lets an exception reach the executor (guards.py).

Clocks: timers run on the steady wall clock (this node publishes /clock, so it never waits for
one); everything about the simulation (stamps, a collider's hold timeout) is simulation time.
"""
from __future__ import annotations

import sys
import time

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy._rclpy_pybind11 import RCLError, UnknownROSArgsError
from rclpy.clock import Clock as RclClock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from impetus_ros.physics import World, load_scene
from impetus_ros.runtime import health
from impetus_ros.runtime.inputs import KinematicInputs
from impetus_ros.runtime.pacing import MAX_TICK_WALL, Pacer, RealTimeDue
from impetus_ros.warp_setup import announce_scene_kernels
from impetus_ros.wire.stamp import split_stamp

from . import parameters
from .guards import guarded, guarded_service, guarded_validator
from .outputs import MARKERS_DEFAULT_MAX_PARTICLES, Outputs
from .parameters import StartupRefused
from .sensor_outputs import SensorOutputs
from .subscriptions import PoseSubscriptions
from .throttle import KindThrottle
from .transport import prefer_asynchronous_publishing, publication_mode

# Stepping may use up to one timer period per tick. A node that cannot keep up then ticks back to
# back, and the executor still runs every other ready callback (publishing, services, parameters)
# between two ticks; a smaller share would leave the rest of each period idle and cost a
# compute-bound scene that share of its real-time factor. But never more than MAX_TICK_WALL: at a
# slow timer (rate_hz 1) a whole period of stepping would hold /diagnostics (1 Hz) and services.
WALL_BUDGET = 1.0


class SimNode(Node):
    def __init__(self, **kwargs):
        try:
            super().__init__("sim_node", **kwargs)
        except ParameterException as exc:  # use_sim_time of a wrong type (rclpy declares it)
            raise StartupRefused(f"sim_node: {exc}") from None
        try:
            self.outputs = None
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self):
        self._wall_clock = RclClock(clock_type=ClockType.STEADY_TIME)
        self._run_on_wall_time()
        scene, device = parameters.declare_setup(self)
        reliability, cloud_radius = parameters.declare_outputs(self)
        unknown = parameters.unknown_overrides(self)  # a typo'd -p, said before the World is made
        if unknown:
            raise StartupRefused(f"sim_node: {unknown}")
        try:
            checked = load_scene(scene)  # a refused scene is said before any kernel compiles
            announce_scene_kernels()
            self.world = World.from_scene(checked, device=device)
        except (ValueError, RuntimeError) as exc:  # SceneError, or a device warp cannot open
            raise StartupRefused(f"sim_node: {exc}") from None
        world = self.world
        self.time_offset = 0.0  # sim time before the last reset: /clock never goes back
        self._published_at = None  # the stamp of the state last published
        self.due = RealTimeDue()
        self.fault: str | None = None
        self.pacer = Pacer()
        self.reject = KindThrottle(lambda text: self.get_logger().warn(text))
        self._step_wall = 0.0  # EMA of wall seconds per tick's stepping
        self.health = health.Health(self.sim_time)
        self.outputs = Outputs(self, world, reliability, cloud_radius)
        self.sensor_outputs = (SensorOutputs(self, world, self.outputs.qos, self.outputs.handoff)
                               if world.scene.sensors else None)
        self.published = self.outputs.published  # poses, cloud, markers; clock, diagnostics here
        self.published.update(clock=0, diagnostics=0)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)

        # Startup values take the same check and apply as any later change (which also makes
        # the step and publish timers).
        startup = parameters.declare_runtime(self, world)
        why = parameters.refusal(startup, world)
        if why:
            raise StartupRefused(f"sim_node: {why}")
        self.step_timer = self.pub_timer = None
        self._apply(startup)
        self.add_on_set_parameters_callback(guarded_validator(self, "parameter check", self._validate))
        self.add_post_set_parameters_callback(guarded(self, "parameter apply", self._apply))

        self.inputs = KinematicInputs(world, self.sim_time)
        self.pose_subscriptions = PoseSubscriptions(self, self.inputs, lambda: self._p("frame_id"),
                                                    self.reject)
        self.create_service(Trigger, "~/reset", guarded_service(self, "~/reset", self._on_reset))
        self.create_service(SetBool, "~/pause", guarded_service(self, "~/pause", self._on_pause))
        self.create_service(Trigger, "~/step", guarded_service(self, "~/step", self._on_step))
        self.create_service(Trigger, "~/save_state", guarded_service(self, "~/save_state", self._on_save_state))
        self.diag_timer = self._timer(1.0, self.publish_diagnostics, "diagnostics")
        self.get_logger().info(
            f"{world.count} particles on {world.device}, dt {world.dt:g} s x {world.substeps} "
            f"substep(s); stages: {' -> '.join(world.stages) or 'none'}; Fast DDS publication: "
            f"{publication_mode()}" + (f"; state from {world.started_from}" if world.started_from else ""))
        spheres = sum(self.outputs.sphere_lists)
        if spheres > MARKERS_DEFAULT_MAX_PARTICLES and not self._p("publish_markers"):
            self.get_logger().info(
                f"particles/markers off: {spheres} spheres to draw (particles and bodies) exceed "
                f"{MARKERS_DEFAULT_MAX_PARTICLES}, which RViz draws slowly; particles/cloud "
                f"(PointCloud2) carries every particle (publish_markers:=true with max_markers "
                f"decimates the spheres)")

    @property
    def rtf(self) -> float:
        """The real-time factor of the last /diagnostics window."""
        return self.health.rtf

    @property
    def pub_poses(self):
        return self.outputs.publishers["poses"]

    @property
    def pub_cloud(self):
        return self.outputs.publishers["cloud"]

    @property
    def pub_markers(self):
        return self.outputs.publishers["markers"]

    def destroy_node(self):
        if getattr(self, "outputs", None) is not None:
            self.outputs.close()  # the hand-off thread ends before its publishers go
        return super().destroy_node()

    def _run_on_wall_time(self):
        if self.get_parameter("use_sim_time").value:
            self.get_logger().warn(f"use_sim_time:=true ignored: {parameters.USE_SIM_TIME_REFUSED}")
            self.set_parameters([Parameter("use_sim_time", value=False)])

    def _timer(self, period_s: float, callback, what: str, old=None):
        if old is not None:
            self.destroy_timer(old)
        return self.create_timer(period_s, guarded(self, what, callback), clock=self._wall_clock)

    # ---- parameters ---------------------------------------------------------------------------
    def _p(self, name):
        return self.get_parameter(name).value

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        why = parameters.refusal(params, self.world)
        return SetParametersResult(successful=why is None, reason=why or "")

    def _apply(self, params: list[Parameter]):
        settings = parameters.world_settings(params)
        if settings:
            self.world.configure(**settings)  # checked together in _validate: as it was dry-run
        for p in params:
            if p.name == "rate_hz":
                self.step_timer = self._timer(1.0 / p.value, self._on_tick, "step", self.step_timer)
            elif p.name == "publish_rate_hz":
                # self.publish_state looked up now: a wrapper set on the instance is kept
                self.pub_timer = self._timer(1.0 / p.value, self.publish_state, "publish", self.pub_timer)

    # ---- stepping -----------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        return self.time_offset + self.world.time

    def steps_per_tick(self) -> int:
        """Steps a tick asks for, on average (the wall budget may allow fewer)."""
        n = self._p("steps_per_tick")
        return n if n > 0 else max(1, round(1.0 / (self._p("rate_hz") * self.world.dt)))

    def _steps_due(self) -> int:
        """Steps this tick: steps_per_tick, or in real time the steps whose time has come. The
        fraction carries over, so 13.3 steps a tick average 13.3 and a dt longer than the timer
        period is stepped every few ticks instead of once a tick (faster than real time)."""
        n = self._p("steps_per_tick")
        if n > 0:
            return n
        return self.due.steps(1.0 / self._p("rate_hz"), self.world.dt)

    def wall_budget(self) -> float:
        return min(WALL_BUDGET / self._p("rate_hz"), MAX_TICK_WALL)

    def _on_tick(self):
        if self._p("paused") or self.fault:
            return
        self.advance()

    def advance(self, target: int | None = None) -> int:
        """One tick: up to ``target`` steps (default: those due) within the wall budget, then /clock.
        Steps that do not fit are dropped, not owed: the simulation falls behind real time."""
        t0 = time.perf_counter()
        done = 0
        try:
            target = self._steps_due() if target is None else target
            done = self.pacer.run(target, self.wall_budget(), self._step_chunk)
        except Exception as exc:  # a SimulationFault or a bug: the state can't be trusted either way
            self.fault = health.fault_text(exc)
            self.get_logger().error(f"{self.fault}; stepping stopped, call ~/reset to recover")
        self._step_wall = 0.8 * self._step_wall + 0.2 * (time.perf_counter() - t0)
        if self._p("publish_clock"):
            self.pub_clock.publish(Clock(clock=self._stamp_msg()))
            self.published["clock"] += 1
        if self.sensor_outputs is not None and self._p("publish_sensors") and not self.fault:
            self.sensor_outputs.publish_due(self.sim_time, self._stamp(), self._p("frame_id"))
        self.outputs.poll()  # messages whose copy finished during these steps go out now
        return done

    def _step_chunk(self, k: int) -> int:
        return self.inputs.step(k, self.sim_time)

    def _stamp(self):
        return split_stamp(self.sim_time)

    def _stamp_msg(self):
        sec, nsec = self._stamp()
        return Time(sec=sec, nanosec=nsec)

    # ---- publishing ---------------------------------------------------------------------------
    def publish_state(self):
        stamp = self._stamp()
        held = self._p("paused") or self.fault is not None
        if stamp == self._published_at and not held:
            # Stepping, but no step since the last publication (a slow tick, or a reset at the
            # same simulation time): a repeated stamp would give a consumer a zero dt (a wrench
            # averaged over no time), and the next step comes within a tick. Paused or stopped
            # by a fault, the held state goes out again for subscribers that join meanwhile.
            return
        self._published_at = stamp
        enabled = {k: self._p(f"publish_{k}") for k in ("poses", "cloud", "markers")}
        self.outputs.publish(stamp, self._p("frame_id"), enabled, self._p("max_markers"))

    def publish_diagnostics(self):
        window = self.health.window(self.sim_time, self.pacer)
        st = self.world.stats()
        warned = health.warnings(window, self.wall_budget(), st["dropped_particles"], st["history_overflow"])
        level, message = health.verdict(self.fault, self._p("paused"), warned)
        status = DiagnosticStatus(name="impetus_ros: physics", hardware_id=self.world.device,
                                  level=bytes([level]), message=message)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self._diagnostics(window, st).items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._stamp_msg()
        self.pub_diag.publish(msg)
        self.published["diagnostics"] += 1

    def _diagnostics(self, window: health.Window, st: dict) -> dict:
        world = self.world
        return {
            "particles": st["particles"], "device": world.device,
            "step_time_ms": f"{1e3 * self._step_wall:.3f}",
            "wall_per_step_us": f"{1e6 * self.pacer.step_seconds:.1f}",
            "steps_per_tick": self.steps_per_tick(), "steps_done": window.done,
            "steps_skipped": window.skipped,
            "dt": world.dt, "substeps": world.substeps, "restitution": world.restitution,
            "friction": world.friction, "gravity": " ".join(f"{g:g}" for g in world.gravity),
            "real_time_factor": f"{window.rtf:.3f}", "sim_time": f"{self.sim_time:.4f}",
            "dropped_particles": st["dropped_particles"],
            "history_overflow": st["history_overflow"],
            "max_penetration": f"{st['max_penetration']:.6g}",
            **health.motion(st),
            "bodies": st["bodies"], "body_kinetic_energy": f"{st['body_kinetic_energy']:.6g}",
            "stages": " -> ".join(world.stages),
            "rejected_poses": ", ".join(f"{k}: {n}" for k, n in sorted(self.reject.counts.items())),
            **self.outputs.diagnostics(),
            **({"sensors_render_ms": f"{1e3 * self.sensor_outputs.render_seconds:.3f}",
                "sensors_published": ", ".join(f"{k}: {n}" for k, n in self.sensor_outputs.published.items())}
               if self.sensor_outputs is not None else {}),
            "publication_mode": publication_mode(),
        }

    # ---- services -----------------------------------------------------------------------------
    def _on_reset(self, request, response):
        self.time_offset += self.world.time
        self.world.reset()
        self.fault = None
        self.inputs.restart(self.sim_time)
        start = f"the saved world {self.world.started_from}" if self.world.started_from else "the scene's initial state"
        response.success, response.message = True, (
            f"reset to {start}; simulation time continues at {self.sim_time:.4f} s")
        return response

    def _on_save_state(self, request, response):
        """The whole world to snapshot_dir (between ticks: the step has finished on the device)."""
        if self.fault:
            response.success, response.message = False, f"not saved: {self.fault}"
            return response
        stem = f"{self.get_name()}_t{self.sim_time:.4f}s_step{self.world.steps}"
        path = parameters.snapshot_path(self._p("snapshot_dir"), f"{stem}.npz")
        k = 1
        while path.exists():  # two saves of one paused state: keep both
            k += 1
            path = path.with_name(f"{stem}_{k}.npz")
        try:
            written = self.world.save_state(path)
        except (OSError, ValueError) as exc:
            response.success, response.message = False, f"not saved: {exc}"
            return response
        response.success, response.message = True, str(written)
        return response

    def _on_pause(self, request, response):
        result = self.set_parameters([Parameter("paused", value=bool(request.data))])[0]
        response.success = result.successful
        response.message = ("paused" if request.data else "running") if result.successful else result.reason
        return response

    def _on_step(self, request, response):
        if not self._p("paused"):
            response.success, response.message = False, "not paused: ~/step only works while paused"
        elif self.fault:
            response.success, response.message = False, self.fault
        else:
            asked = self.steps_per_tick()
            done = self.advance(asked)
            response.success = self.fault is None
            response.message = self.fault or (
                f"stepped to {self.sim_time:.4f} s" + ("" if done == asked else
                                                       f" ({done} of {asked} steps: wall budget)"))
        return response


USAGE = """usage: sim_node [--ros-args -p NAME:=VALUE ...]

Steps the scene's particle world on a timer and publishes it to ROS. Everything it takes is a ROS
parameter, given after --ros-args (as `ros2 run impetus_ros sim_node --ros-args ...` passes it):
  -p scene:=FILE      the scene (default: config/default.yaml)
  -p device:=cpu      auto | cpu | cuda | cuda:N
  -p rate_hz:=100.0   ... and the rest: docs/ros_interface.md lists every parameter, topic and
                      service (a parameter sim_node does not have is refused with the list)"""


def main(args=None) -> int:
    argv = sys.argv if args is None else list(args)
    if "-h" in argv[1:] or "--help" in argv[1:]:  # before or after --ros-args
        print(USAGE)
        return 0
    try:
        rest = remove_ros_args(argv)[1:]  # what is left once --ros-args ... is taken out
    except UnknownROSArgsError as exc:
        print(f"sim_node: not a ROS argument after --ros-args: {exc} (sim_node --help)", file=sys.stderr)
        return 2
    except RCLError as exc:  # malformed --ros-args
        print(f"sim_node: {exc}", file=sys.stderr)
        return 2
    if rest:
        print(f"sim_node: unknown argument {' '.join(rest)!r}: ROS parameters go after --ros-args, "
              "e.g. sim_node --ros-args -p scene:=FILE -p device:=cpu (sim_node --help)", file=sys.stderr)
        return 2
    prefer_asynchronous_publishing()  # before Fast DDS starts (transport.py says why)
    try:
        rclpy.init(args=argv)
    except RCLError as exc:  # malformed --ros-args
        print(f"sim_node: {exc}", file=sys.stderr)
        return 2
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
