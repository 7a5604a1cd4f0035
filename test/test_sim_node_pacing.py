"""In-range settings that ask for more steps a tick than fit (steps_per_tick 100000; dt 1e-6 in real
time) must not freeze sim_node: it falls behind real time, says so on /diagnostics, and keeps
answering services and Ctrl-C."""
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import SetBool

from node_helpers import SCENE, collect

ANSWER_WITHIN = 2.0  # s


def timed(spin_until, fut):
    t0 = time.monotonic()
    assert spin_until(fut.done, timeout=10)
    return time.monotonic() - t0


def values(diag):
    return {kv.key: kv.value for kv in diag.status[0].values}


def test_a_huge_steps_per_tick_still_answers_and_reports_falling_behind(ros_node):
    node, peer, spin_until = ros_node(rate_hz=50.0, steps_per_tick=100000)
    diags = collect(peer, DiagnosticArray, "/diagnostics")
    params = AsyncParameterClient(peer, "sim_node")
    pause = peer.create_client(SetBool, "/sim_node/pause")
    assert spin_until(lambda: params.services_are_ready() and pause.service_is_ready())
    assert spin_until(lambda: len(diags) >= 3, timeout=5)  # 1 Hz, on time
    d = diags[-1].status[0]
    assert d.level == DiagnosticStatus.WARN and "skipped" in d.message, d.message
    v = values(diags[-1])
    assert int(v["steps_skipped"]) > 0 and int(v["steps_done"]) > 0
    assert float(v["real_time_factor"]) > 0  # it does step, only slower than asked
    assert timed(spin_until, params.get_parameters(["dt"])) < ANSWER_WITHIN
    assert timed(spin_until, pause.call_async(SetBool.Request(data=True))) < ANSWER_WITHIN
    t = node.world.time
    spin_until(lambda: False, timeout=0.2)
    assert node.world.time == t  # paused


def test_a_tiny_dt_in_real_time_as_a_process_answers_and_exits_on_sigint():
    # 20 Hz x dt 1e-6: 50,000 steps a tick asked for
    proc = subprocess.Popen([sys.executable, "-m", "impetus_ros.ros.sim_node", "--ros-args",
                             "-p", f"scene:={SCENE}", "-p", "device:=cpu", "-p", "dt:=1e-6",
                             "-p", "rate_hz:=20.0"], env=dict(os.environ),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    rclpy.init()
    peer = rclpy.create_node("test_pacing_peer")
    diags = collect(peer, DiagnosticArray, "/diagnostics")
    pause = peer.create_client(SetBool, "/sim_node/pause")

    def spin_until(cond, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and proc.poll() is None:
            rclpy.spin_once(peer, timeout_sec=0.02)
            if cond():
                return True
        return False

    try:
        ok = spin_until(lambda: len(diags) >= 2 and pause.service_is_ready(), timeout=30)
        assert ok, (len(diags), pause.service_is_ready(), proc.poll())
        d = diags[-1].status[0]
        assert d.level == DiagnosticStatus.WARN and "real-time factor" in d.message, d.message
        assert timed(spin_until, pause.call_async(SetBool.Request(data=True))) < ANSWER_WITHIN
        assert timed(spin_until, pause.call_async(SetBool.Request(data=False))) < ANSWER_WITHIN
        n = len(diags)
        assert spin_until(lambda: len(diags) >= n + 2, timeout=4)  # still 1 Hz
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
        assert time.monotonic() - t0 < 3.0
        assert proc.returncode == 0, err
    finally:
        proc.kill()
        proc.wait()
        peer.destroy_node()
        rclpy.try_shutdown()


@pytest.mark.parametrize("dt, rate, ticks, steps", [(0.05, 50.0, 10, 4), (0.0075, 10.0, 30, 400),
                                                    (1e-4, 50.0, 3, 600)])
def test_real_time_steps_what_is_due_carrying_the_fraction(ros_node, dt, rate, ticks, steps):
    # a dt longer than the timer period must not be stepped once a tick (2.5x real time at
    # dt 0.05 and 50 Hz), and 13.3 steps a tick must not become 13
    node, _, _ = ros_node(dt=dt, rate_hz=rate, steps_per_tick=0, paused=True)
    assert sum(node._steps_due() for _ in range(ticks)) == steps


def test_empty_or_blank_startup_values_are_refused_in_one_line():
    for bad in ("gravity:=[]", "scene:=[]", "device:=[]", "dt:=[]", "frame_id:= "):
        scene = [] if bad.startswith("scene") else ["-p", f"scene:={SCENE}"]
        r = subprocess.run([sys.executable, "-m", "impetus_ros.ros.sim_node", "--ros-args",
                            *scene, "-p", bad], capture_output=True, text=True,
                           timeout=60, env={**os.environ, "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"]})
        assert r.returncode == 2, (bad, r.stderr[-500:])
        assert "Traceback" not in r.stderr
        assert [ln for ln in r.stderr.splitlines() if ln.startswith("sim_node:")], (bad, r.stderr)


def test_a_slow_timer_still_leaves_room_for_diagnostics_and_services(ros_node):
    # rate_hz 1 with a tiny dt: a whole 1 s period of stepping would hold the 1 Hz /diagnostics
    node, _, _ = ros_node(rate_hz=1.0, dt=1e-7, steps_per_tick=0)
    assert node.wall_budget() <= 0.25
