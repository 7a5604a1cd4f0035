"""sim_node parameters: startup values (in-process overrides and --ros-args) take the same checks and
reach the physics like runtime ones; atomic sets are checked as a whole; ranges follow
impetus_ros.physics.limits; use_sim_time is refused (the node publishes /clock)."""
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from impetus_ros.physics import World, limits
from impetus_ros.ros import parameters
from node_helpers import SCENE, collect

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fixed_substeps_scene(tmp_path_factory):
    """small_box with substeps: 1, so a dt past the stable step is refused rather than substepped."""
    raw = yaml.safe_load(Path(SCENE).read_text())
    raw["world"]["substeps"] = 1
    path = tmp_path_factory.mktemp("scenes") / "fixed_substeps.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def client_of(peer, spin_until):
    client = AsyncParameterClient(peer, "sim_node")
    assert spin_until(client.services_are_ready)
    return client


def set_atomically(client, spin_until, **values):
    fut = client.set_parameters_atomically([Parameter(k, value=v) for k, v in values.items()])
    assert spin_until(fut.done)
    return fut.result().result


# ---- startup, in-process ------------------------------------------------------------------------
def test_startup_values_reach_the_physics(ros_node):
    node, _, _ = ros_node(dt=2.5e-4, friction=0.0, gravity=[0.0, 0.0, -1.62], restitution=0.6)
    world = node.world
    assert (world.dt, world.friction, world.restitution) == (2.5e-4, 0.0, 0.6)
    np.testing.assert_array_equal(world.gravity, [0.0, 0.0, -1.62])
    assert "friction" not in world.stages[-1]  # friction 0: the kernel without tangential code


def test_the_node_declares_the_parameters_it_documents(ros):
    node, _, _ = ros
    declared = set(node.get_parameters_by_prefix(""))
    assert set(parameters.NAMES) <= declared
    assert declared - set(parameters.NAMES) <= {"use_sim_time", "start_type_description_service"}


@pytest.mark.parametrize("overrides, why", [
    ({"gravity": [0.0, 0.0]}, "gravity must be 3 values"),
    ({"gravity": [0.0, 0.0, -2000.0]}, "gravity[2] must be >= -1000"),
    ({"frame_id": ""}, "frame_id must not be empty"),
    ({"dt": 0.0}, "dt out of range Min: 1e-07"),
    ({"restitution": 1.5}, "out of range"),
    ({"rate_hz": 0.0}, "rate_hz"),
])
def test_startup_values_are_refused_like_runtime_ones(ros_node, overrides, why):
    with pytest.raises(SystemExit, match=re.escape(why)):
        ros_node(**overrides)


def test_startup_dt_past_the_stable_step_is_refused(ros_node, fixed_substeps_scene):
    limit = World.from_scene(fixed_substeps_scene).stable_dt()
    with pytest.raises(SystemExit, match="stable limit"):
        ros_node(scene=fixed_substeps_scene, dt=min(2.0 * limit, limits.DT.hi))


# ---- startup, as a process --------------------------------------------------------------------
def sim_node_process(*params, scene=SCENE):
    args = [sys.executable, "-m", "impetus_ros.ros.sim_node", "--ros-args", "-p", f"scene:={scene}",
            "-p", "device:=cpu"]
    for p in params:
        args += ["-p", p]
    env = {k: v for k, v in os.environ.items() if k != "RMW_FASTRTPS_PUBLICATION_MODE"}
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env)


def test_startup_refusals_as_a_process_are_one_line_and_exit_2(fixed_substeps_scene):
    limit = World.from_scene(fixed_substeps_scene).stable_dt()
    cases = {  # refused: (what the one line names, the process)
        "device tpu": ("device", sim_node_process("device:=tpu")),
        "device 3": ("device", sim_node_process("device:=3")),
        "rate 0": ("rate_hz", sim_node_process("rate_hz:=0.0")),
        "gravity 2": ("gravity must be 3", sim_node_process("gravity:=[0.0, 0.0]")),
        "frame empty": ("frame_id must not be empty", sim_node_process("frame_id:=''")),
        "dt unstable": ("stable limit", sim_node_process(f"dt:={2.0 * limit!r}",
                                                         scene=fixed_substeps_scene)),
        "a typo": ("no parameter 'devcie' (did you mean device?)", sim_node_process("devcie:=cpu")),
        "no scene": ("cannot read scene file", sim_node_process(scene="/nonexistent/scene.yaml")),
    }
    try:
        for name, (expect, proc) in cases.items():
            _, err = proc.communicate(timeout=60)
            ours = [line for line in err.splitlines() if line.startswith("sim_node:")]
            assert proc.returncode == 2, (name, err)
            assert "Traceback" not in err, (name, err)
            assert len(ours) == 1 and expect in ours[0], (name, err)
    finally:
        for _, proc in cases.values():
            proc.kill()
            proc.wait()


def test_arguments_outside_ros_args_are_refused_and_help_says_how():
    from impetus_ros.ros.sim_node import main
    run = [sys.executable, "-m", "impetus_ros.ros.sim_node"]
    out = subprocess.run(run + ["--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "--ros-args -p NAME:=VALUE" in out.stdout and "-p scene:=FILE" in out.stdout
    bad = subprocess.run(run + ["--scene", "x.yaml", "--ros-args", "-p", "device:=cpu"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert "unknown argument '--scene x.yaml': ROS parameters go after --ros-args" in bad.stderr
    assert main(["sim_node", "stray"]) == 2  # also where rclpy is not started
    assert main(["sim_node", "--ros-args", "-p", "scene:=x", "--help"]) == 0  # help wherever it is
    assert main(["sim_node", "--ros-args", "--bogus"]) == 2


def test_startup_values_as_a_process_reach_the_physics():
    proc = sim_node_process("dt:=2.5e-4", "friction:=0.0", "restitution:=0.6",
                            "gravity:=[0.0, 0.0, -1.62]")
    rclpy.init()
    peer = rclpy.create_node("test_diag_listener")
    diags = collect(peer, DiagnosticArray, "/diagnostics")
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end and not diags and proc.poll() is None:
            rclpy.spin_once(peer, timeout_sec=0.1)
        assert diags, proc.poll()
        values = {kv.key: kv.value for kv in diags[0].status[0].values}
    finally:
        proc.terminate()
        proc.wait(10)
        peer.destroy_node()
        rclpy.try_shutdown()
    # what the World runs with, as it reports it
    assert float(values["dt"]) == 2.5e-4
    assert float(values["friction"]) == 0.0 and float(values["restitution"]) == 0.6
    assert [float(g) for g in values["gravity"].split()] == [0.0, 0.0, -1.62]
    # the process chose asynchronous publishing for itself, as nobody set a mode
    assert values["publication_mode"] == "ASYNCHRONOUS"


# ---- runtime ------------------------------------------------------------------------------------
def test_restitution_and_dt_set_together_are_checked_as_they_will_be(ros_node, fixed_substeps_scene):
    node, peer, spin_until = ros_node(scene=fixed_substeps_scene)
    client = client_of(peer, spin_until)
    world = node.world
    e0, dt0 = world.restitution, world.dt
    # stable with today's restitution, unstable with 0 (critical damping lowers the limit)
    dt_a = 0.5 * (world.stable_dt(0.0) + world.stable_dt(e0))
    r = set_atomically(client, spin_until, restitution=0.0, dt=dt_a)
    assert not r.successful and "stable limit" in r.reason
    assert (world.restitution, world.dt) == (e0, dt0)  # nothing changed
    assert node.get_parameter("dt").value == dt0
    # unstable with today's restitution, stable with 1: the pair is accepted
    dt_b = 0.5 * (world.stable_dt(e0) + world.stable_dt(1.0))
    r = set_atomically(client, spin_until, restitution=1.0, dt=dt_b)
    assert r.successful, r.reason
    assert (world.restitution, world.dt) == (1.0, dt_b)
    t0 = world.time
    assert spin_until(lambda: world.time > t0 + 10 * dt_b)  # still stepping


def test_ranges_follow_the_physics_limits(ros):
    node, peer, spin_until = ros
    client = client_of(peer, spin_until)
    fut = client.describe_parameters(["dt", "restitution", "friction"])
    assert spin_until(fut.done)
    for d, rule in zip(fut.result().descriptors, (limits.DT, limits.RESTITUTION, limits.FRICTION)):
        rng = d.floating_point_range[0]
        assert (rng.from_value, rng.to_value) == (rule.lo, rule.hi), d.name
        assert rule.text() in d.description
    # a dt the scene file may hold (<= limits.DT.hi) is taken, with automatic substeps
    r = set_atomically(client, spin_until, dt=0.05)
    assert r.successful, r.reason
    assert node.world.dt == 0.05 and node.world.substeps > 1
    r = set_atomically(client, spin_until, gravity=[0.0, 0.0, 1001.0])
    assert not r.successful and "gravity[2] must be <= 1000" in r.reason


def test_use_sim_time_is_forced_off_at_startup_and_refused_later(ros_node):
    node, peer, spin_until = ros_node(use_sim_time=True)
    assert node.get_parameter("use_sim_time").value is False
    assert not node.get_clock().ros_time_is_active
    assert spin_until(lambda: node.world.time > 0.02, timeout=5)  # its timers run: no /clock wait
    client = client_of(peer, spin_until)
    r = set_atomically(client, spin_until, use_sim_time=True)
    assert not r.successful and "wall time" in r.reason
    assert not node.get_clock().ros_time_is_active
    t0 = node.world.time
    assert spin_until(lambda: node.world.time > t0 + 0.02, timeout=5)
