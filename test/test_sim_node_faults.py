"""A World fault (any SimulationFault, here a runaway speed) stops stepping, is an ERROR on
/diagnostics, and ~/reset recovers; the node never dies of it."""
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from impetus_ros.physics import limits
from node_helpers import call, collect


@pytest.fixture(scope="module")
def runaway_scene(tmp_path_factory):
    """One free sphere launched upwards at the top accepted speed, with gravity pulling it along:
    a legal scene whose speed passes limits.RUNAWAY_SPEED after 90 s of simulated time."""
    scene = {
        "world": {"dt": 0.01, "device": "cpu", "gravity": [0.0, 0.0, limits.GRAVITY_COMPONENT.hi]},
        "material": {"stiffness": 1000.0},
        "particles": [{"position": [0, 0, 0], "velocity": [0, 0, limits.SPEED.hi], "radius": 1000.0,
                       "mass": 1.0}],
        "collisions": {"particles": False},
    }
    path = tmp_path_factory.mktemp("scenes") / "runaway.yaml"
    path.write_text(yaml.safe_dump(scene))
    return str(path)


def test_a_runaway_stops_stepping_reports_error_and_reset_recovers(ros_node, runaway_scene):
    node, peer, spin_until = ros_node(scene=runaway_scene, rate_hz=50.0, steps_per_tick=1000)
    diags = collect(peer, DiagnosticArray, "/diagnostics")

    def last_level():
        return diags[-1].status[0].level if diags else None

    assert spin_until(lambda: last_level() == DiagnosticStatus.ERROR, timeout=30)
    assert "runaway" in diags[-1].status[0].message
    t = node.world.time
    spin_until(lambda: False, timeout=0.3)
    assert node.world.time == t  # stepping stopped
    late = collect(peer, MarkerArray, "particles/markers")  # the held state still goes out
    assert spin_until(lambda: len(late) >= 2, timeout=5)
    assert all(m.markers[1].header.stamp == late[0].markers[1].header.stamp for m in late)
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=True)).success
    r = call(peer, spin_until, Trigger, "/sim_node/step", Trigger.Request())
    assert not r.success and "runaway" in r.message
    r = call(peer, spin_until, Trigger, "/sim_node/reset", Trigger.Request())
    assert r.success and node.world.time == 0.0
    n = len(diags)
    assert spin_until(lambda: len(diags) > n, timeout=3)
    assert last_level() == DiagnosticStatus.OK
    assert call(peer, spin_until, SetBool, "/sim_node/pause", SetBool.Request(data=False)).success
    assert spin_until(lambda: node.world.time > 1.0, timeout=10)  # stepping again
