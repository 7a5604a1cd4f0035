"""sim_node's parameters: what each accepts, the check of a change as a whole, the World settings
it makes.

The physics ranges come from impetus_ros.physics.limits, so a value a scene file may not hold is
refused here too, with the same words. sim_node runs the same ``refusal`` and apply on its startup
values (``--ros-args -p``, launch files, parameter_overrides) as on every later set_parameters.
"""
from __future__ import annotations

from pathlib import Path

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.parameter import Parameter

from impetus_ros.physics import limits
from impetus_ros.physics.snapshot import check_writable
from impetus_ros.runtime.frame_id import frame_id_refusal
from impetus_ros.runtime.marker_budget import sphere_lists

from .outputs import MARKERS_DEFAULT_MAX_PARTICLES, RELIABILITY

PHYSICS = ("dt", "restitution", "friction", "gravity")  # World.configure checks these together
MAX_STEPS_PER_TICK = 100000
USE_SIM_TIME_REFUSED = ("sim_node publishes /clock, so it runs on wall time: use_sim_time would "
                        "make it wait for its own clock")


class StartupRefused(SystemExit):
    """A startup value sim_node cannot run with; main() prints the one-line reason, exit code 2."""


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


def _double(lo: float, hi: float, text: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)])


def _limit(rule: limits.Range, text: str) -> ParameterDescriptor:
    # rclpy's range is closed: a rule with an open lower end is left to World.configure in refusal().
    return _double(rule.lo, rule.hi, f"{text}: {rule.text()}")


def _descriptors(world) -> dict[str, tuple[object, ParameterDescriptor]]:
    """name: (default, descriptor) of every parameter that may change while running."""
    g = limits.GRAVITY_COMPONENT
    spheres = sum(sphere_lists(world))
    return {
        "rate_hz": (50.0, _double(1.0, 1000.0, "physics timer rate, Hz (wall time)")),
        "dt": (world.dt, _limit(limits.DT, "physics step, s; checked with restitution against "
                                           "the stable step of the stiffest contact")),
        "steps_per_tick": (0, ParameterDescriptor(
            description="physics steps per timer tick; 0: real time (1 / (rate_hz * dt)). Steps "
                        "that do not fit the tick's wall budget are skipped (see /diagnostics)",
            integer_range=[IntegerRange(from_value=0, to_value=MAX_STEPS_PER_TICK, step=1)])),
        "publish_rate_hz": (30.0, _double(0.1, 1000.0, "poses/markers publish rate, Hz")),
        "frame_id": ("world", ParameterDescriptor(
            description="header.frame_id of published messages; expected on control poses; "
                        "non-empty")),
        "publish_clock": (True, ParameterDescriptor(description="publish simulation time on /clock")),
        "restitution": (world.restitution, _limit(limits.RESTITUTION, "restitution of the default material")),
        "friction": (world.friction, _limit(limits.FRICTION, "Coulomb friction coefficient of the default material")),
        "gravity": ([float(c) for c in world.gravity], ParameterDescriptor(
            description=f"gravity vector: 3 values, each {g.text()}")),
        "paused": (False, ParameterDescriptor(description="stop stepping")),
        "publish_poses": (True, ParameterDescriptor(
            description="publish particles/poses (geometry_msgs/PoseArray, every particle)")),
        "publish_cloud": (True, ParameterDescriptor(
            description="publish particles/cloud (sensor_msgs/PointCloud2: x y z speed, every particle)")),
        "publish_markers": (spheres <= MARKERS_DEFAULT_MAX_PARTICLES, ParameterDescriptor(
            description=f"publish particles/markers (SPHERE_LISTs); default off above "
                        f"{MARKERS_DEFAULT_MAX_PARTICLES} spheres to draw, the particles' and the "
                        f"bodies' together (RViz draws that many slowly; particles/cloud has every "
                        f"particle)")),
        "publish_sensors": (True, ParameterDescriptor(
            description="publish the scene's sensors (sensors/<name>/...: depth images, height "
                        "maps) at their rate_hz of simulation time, each only while subscribed")),
        "snapshot_dir": ("", ParameterDescriptor(
            description="directory ~/save_state writes saved worlds to (empty: the node's working "
                        "directory); refused unless a file can be written there")),
        "max_markers": (MARKERS_DEFAULT_MAX_PARTICLES, ParameterDescriptor(
            description="at most this many spheres in the SPHERE_LISTs, the particles' and the "
                        "bodies' together: every k-th of each list, its first kept (each body "
                        "keeps one even below the bound); never decimates poses or cloud",
            integer_range=[IntegerRange(from_value=1, to_value=limits.MAX_PARTICLES, step=1)])),
    }


NAMES = ("scene", "device", "qos_reliability", "cloud_radius", "rate_hz", "dt", "steps_per_tick",
         "publish_rate_hz", "frame_id", "publish_clock", "restitution", "friction", "gravity",
         "paused", "publish_poses", "publish_cloud", "publish_markers", "publish_sensors", "max_markers",
         "snapshot_dir")


def _declare(node, name: str, default, descriptor: ParameterDescriptor):
    """Declare with the startup override; rclpy's own refusal (type, range) as a StartupRefused."""
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        expected = Parameter.Type(descriptor.type).name.lower()
        raise StartupRefused(f"sim_node: parameter {name}: expected a {expected} "
                             f"(like {default!r})") from None
    except ParameterException as exc:
        why = str(exc).split("Reason: ", 1)[-1].removesuffix(f": {name}")
        raise StartupRefused(f"sim_node: parameter {name}: {why}") from None
    if value is None:  # `-p name:=[]` or a blank value: rclpy leaves the parameter unset
        raise StartupRefused(f"sim_node: parameter {name}: no value given (like {default!r})")
    return value


def declare_setup(node) -> tuple[str, str | None]:
    """scene and device: read-only (they make the World), so checked before the World exists."""
    ro = dict(read_only=True)
    scene = _declare(node, "scene", default_scene(), ParameterDescriptor(
        description="scene YAML file (read-only: restart to change)", **ro))
    device = _declare(node, "device", "auto", ParameterDescriptor(
        description="auto | cpu | cuda | cuda:N (read-only)", **ro))
    if not limits.DEVICE_NAME.fullmatch(device):
        raise StartupRefused(f"sim_node: parameter device: {device!r} is not one of auto, cpu, "
                             f"cuda, cuda:N")
    return scene, None if device == "auto" else device


def declare_outputs(node) -> tuple[str, bool]:
    """qos_reliability and cloud_radius: read-only (a publisher's QoS and a cloud's fields are
    fixed when it is made)."""
    ro = dict(read_only=True)
    reliability = _declare(node, "qos_reliability", "reliable", ParameterDescriptor(
        description="QoS reliability of particles/poses, particles/cloud, particles/markers: "
                    "reliable | best_effort (the sensor-data convention) (read-only)", **ro))
    if reliability not in RELIABILITY:
        raise StartupRefused(f"sim_node: parameter qos_reliability: {reliability!r} is not one of "
                             f"{', '.join(RELIABILITY)}")
    radius = _declare(node, "cloud_radius", False, ParameterDescriptor(
        description="add a radius field to particles/cloud (read-only)", **ro))
    return reliability, radius


def declare_runtime(node, world) -> list[Parameter]:
    """Declare the parameters that may change while running (defaults from the World's scene);
    returns their startup values, which the caller checks and applies like any later change."""
    descriptors = _descriptors(world)
    for name, (default, descriptor) in descriptors.items():
        _declare(node, name, default, descriptor)
    return [node.get_parameter(name) for name in descriptors]


def unknown_overrides(node) -> str | None:
    """A startup value (``-p``, a parameters file) for a parameter sim_node does not have, e.g. a
    typo, which rclpy would keep unused and unsaid: the reason to refuse it, naming the closest."""
    declared = set(node._parameters) | set(NAMES)  # rclpy keeps what it was given in _parameter_overrides
    unknown = sorted(n for n in node._parameter_overrides if n not in declared and not n.startswith("qos_overrides."))
    if not unknown:
        return None
    import difflib
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, sorted(declared), n=1)
        hints.append(f"{name!r}" + (f" (did you mean {close[0]}?)" if close else ""))
    return (f"no parameter {', '.join(hints)}; its parameters are {', '.join(sorted(declared))} "
            "(docs/ros_interface.md)")


def snapshot_path(directory: str, name: str) -> Path:
    """Where ~/save_state writes ``name`` for the snapshot_dir parameter ``directory``."""
    return Path(directory or ".").expanduser().absolute() / name


def world_settings(params: list[Parameter]) -> dict:
    """World.configure keyword arguments for the physics parameters among ``params``."""
    out = {}
    for p in params:
        if p.name in PHYSICS:
            out[p.name] = [float(c) for c in p.value] if p.name == "gravity" else p.value
    return out


def refusal(params: list[Parameter], world) -> str | None:
    """Why this change (all of ``params`` at once, as they will be) is refused, else None.
    rclpy has already checked types, read-only and the descriptor ranges."""
    for p in params:
        if p.name == "frame_id" and frame_id_refusal(p.value):
            return frame_id_refusal(p.value)
        if p.name == "use_sim_time" and p.value:
            return USE_SIM_TIME_REFUSED
        if p.name == "snapshot_dir":
            try:
                check_writable(snapshot_path(p.value, "probe.npz"))
            except OSError as exc:
                return f"snapshot_dir: {exc}"
    settings = world_settings(params)
    if settings:
        try:
            world.configure(dry_run=True, **settings)
        except ValueError as exc:
            return str(exc)
    return None
