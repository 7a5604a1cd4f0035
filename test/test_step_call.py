"""Step calls launched without waiting (World.step(n, wait=False)): the same physics as waiting
calls, each call's wrench read one call late, faults still raised, nothing read twice or lost."""
from dataclasses import replace

import numpy as np
import pytest

from impetus_ros.bench import terramechanics as tm
from impetus_ros.physics import World, load_scene
from impetus_ros.physics.step_call import MAX_PENDING
from impetus_ros.physics.world import LaunchSettings, RunawayStateError


def drive(world, periods: int, ahead: bool):
    """The wheel pushed through the shipped bed: a pose a period, its wrench read after the
    period (waiting) or after the next one was launched (ahead)."""
    (x, y, _), q = world.collider_pose(tm.WHEEL)
    z = 0.098  # the rim a few mm into the grains
    wrenches, last = [], None
    for k in range(periods):
        world.set_collider_pose(tm.WHEEL, [x + 0.002 * k, y, z], q, velocity=[0.2, 0.0, 0.0],
                                angular_velocity=[0.0, 3.0, 0.0])
        call = world.step(5, wait=not ahead)
        if not ahead:
            wrenches.append(world.collider_wrench(tm.WHEEL))
        else:
            if last is not None:
                wrenches.append(last.collider_wrench(tm.WHEEL))
            last = call
    if ahead:
        wrenches.append(last.collider_wrench(tm.WHEEL))
    return wrenches


def test_calls_launched_ahead_step_the_same_and_read_each_call_s_own_wrench(make_world):
    waits = make_world(tm.WHEEL_SCENE)
    ahead = make_world(tm.WHEEL_SCENE)
    w_waits = drive(waits, 12, ahead=False)
    w_ahead = drive(ahead, 12, ahead=True)
    assert len(w_waits) == len(w_ahead) == 12
    assert np.abs(np.array(w_waits)[:, 0]).max() > 0.1  # the wheel pushed grains: N, not round-off
    np.testing.assert_array_equal(np.array(w_waits), np.array(w_ahead))
    a, b = waits.state(), ahead.state()
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert waits.time == ahead.time and waits.steps == ahead.steps
    assert ahead.stepper.pending == 0


def test_a_call_read_after_a_later_one_is_refused(make_world):
    world = make_world(tm.WHEEL_SCENE)
    first = world.step(2, wait=False)
    second = world.step(2, wait=False)
    assert world.stepper.pending <= 2
    second.collider_wrench(tm.WHEEL)
    assert first.done and second.done
    with pytest.raises(RuntimeError, match="later call"):
        first.collider_wrench(tm.WHEEL)


def test_calls_ahead_are_bounded_and_read_by_the_world_s_own_reads(make_world):
    world = make_world(tm.WHEEL_SCENE)
    for _ in range(3 * MAX_PENDING):
        world.step(1, wait=False)
        assert world.stepper.pending <= MAX_PENDING
    world.stats()
    assert world.stepper.pending == 0
    world.step(1, wait=False)
    world.collider_wrench(tm.WHEEL)
    assert world.stepper.pending == 0


def near_runaway() -> World:
    """Particle 1 passes the runaway speed (1e5 m/s) at step 10 (as in test_step_graphs)."""
    base = load_scene({"world": {"device": "cpu", "dt": 0.01, "gravity": [0, 0, -1000.0]},
                       "particles": [{"position": [0, 0, 0], "radius": 1000.0, "mass": 1.0},
                                     {"position": [5000.0, 0, 0], "radius": 1000.0, "mass": 1.0}],
                       "collisions": {"particles": False}})
    return World(replace(base, velocity=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -99_900.0]])),
                 launch=LaunchSettings(graphs=True))


def test_a_fault_in_a_call_ahead_is_raised_when_it_is_read_and_after():
    world = near_runaway()
    call = world.step(12, wait=False)  # no raise: not read yet
    with pytest.raises(RunawayStateError, match=r"at step 10 \(particle 1,"):
        call.wait()
    with pytest.raises(RunawayStateError, match=r"at step 10 \(particle 1,"):
        world.step(1)
    with pytest.raises(ValueError, match="faulted"):
        world.save_state("unused.npz")


def test_a_fault_ahead_is_raised_by_the_next_step_call():
    world = near_runaway()
    world.step(12, wait=False)
    with pytest.raises(RunawayStateError, match=r"at step 10"):
        world.step(1)  # reads the finished call before it launches


def test_a_reset_forgets_nothing_it_should_keep_and_keeps_no_pending_fault():
    world = near_runaway()
    world.step(12, wait=False)
    world.reset()  # the pending call's fault is read, then the reset clears it
    assert world.stepper.pending == 0
    world.step(5)  # steps 1-5 of the new run: no fault
    assert world.steps == 5


def test_an_old_call_is_refused_after_a_reset_and_later_reads_are_untouched(make_world):
    world = make_world(tm.WHEEL_SCENE)
    (x, y, _), q = world.collider_pose(tm.WHEEL)
    world.set_collider_pose(tm.WHEEL, [x, y, 0.098], q, velocity=[0.2, 0, 0])
    old = world.step(20, wait=False)
    world.reset()
    with pytest.raises(RuntimeError, match="reset or loaded"):
        old.collider_wrench(tm.WHEEL)
    with pytest.raises(RuntimeError, match="reset or loaded"):
        old.wait()
    world.set_collider_pose(tm.WHEEL, [x, y, 0.098], q, velocity=[0.2, 0, 0])
    world.step(10)
    force, _ = world.collider_wrench(tm.WHEEL)
    fresh = make_world(tm.WHEEL_SCENE)
    fresh.set_collider_pose(tm.WHEEL, [x, y, 0.098], q, velocity=[0.2, 0, 0])
    fresh.step(10)
    np.testing.assert_array_equal(force, fresh.collider_wrench(tm.WHEEL)[0])
    assert abs(force[0]) > 0.1


def test_a_faulted_world_still_takes_a_new_setting():
    world = near_runaway()
    with pytest.raises(RunawayStateError):
        world.step(12)
    world.set_material(restitution=0.3)  # a setting is checked, not the fault (reset clears that)
    world.configure(dt=0.005, dry_run=True)


class BusyDevice:
    """Stands in for a GPU still running a call: its status copy is finished only once waited for."""

    class Event:
        done = False

    @staticmethod
    def install(monkeypatch):
        from impetus_ros.physics.stepper import Stepper
        monkeypatch.setattr(Stepper, "_new_event", lambda self: BusyDevice.Event())
        monkeypatch.setattr(Stepper, "_record", lambda self, e: setattr(e, "done", False))
        monkeypatch.setattr(Stepper, "_ready", staticmethod(lambda e: e.done))
        monkeypatch.setattr(Stepper, "_wait", staticmethod(lambda e: setattr(e, "done", True)))


def paddle_world(device):
    """Grains on a floor swept by a paddle (as in test_step_graphs' busy scene)."""
    return World.from_scene({
        "world": {"device": device, "dt": 2e-4},
        "material": {"restitution": 0.4, "friction": 0.4, "stiffness": 2e3},
        "particles": [{"block": {"lower": [-0.05, -0.05, 0.012], "upper": [0.05, 0.05, 0.06],
                                 "radius": 0.01, "spacing": 0.021, "jitter": 0.3}}],
        "planes": [{"normal": [0, 0, 1]}],
        "colliders": [{"name": "paddle", "shape": {"box": {"size": [0.01, 0.12, 0.03]}},
                       "position": [-0.08, 0.0, 0.02], "mode": "kinematic"}]})


def test_a_call_read_late_reports_its_speed_in_its_own_substep(monkeypatch):
    def fast_then_slow(world, wait):
        """A call with the paddle fast (more substeps), then one with it slow; the fastest
        particle speed the first call reports."""
        world.step(2)
        world.set_collider_pose("paddle", [-0.06, 0.0, 0.02], velocity=[20.0, 0.0, 0.0])
        first = world.step(4, wait=wait)
        fast = world.substeps
        world.set_collider_pose("paddle", [-0.05, 0.0, 0.02], velocity=[0.1, 0.0, 0.0])
        if wait:
            return fast, world.stepper.max_speed
        world.step(4, wait=False)  # its substeps are chosen while the first call is unread
        assert world.substeps != fast
        first.wait()
        return fast, world.stepper.max_speed
    waits = fast_then_slow(paddle_world("cpu"), True)
    BusyDevice.install(monkeypatch)
    ahead = fast_then_slow(paddle_world("cpu"), False)
    assert waits[0] > 1 and waits[1] > 0
    assert waits == ahead


def test_a_fault_read_before_a_reorder_keeps_naming_its_particle(monkeypatch):
    BusyDevice.install(monkeypatch)
    base = load_scene({"world": {"device": "cpu", "dt": 0.01, "gravity": [0, 0, -1000.0]},
                       "material": {"stiffness": 1e3},
                       "particles": [{"block": {"lower": [0, 0, 0], "upper": [1200, 1200, 1200],
                                                "radius": 100.0, "spacing": 300.0, "jitter": 0.3,
                                                "mass": 1.0}}]})
    n = len(base.position)
    v = np.zeros((n, 3))
    v[:, 0] = np.linspace(-50, 50, n)  # stirred: the list is rebuilt and the state reordered
    v[37] = [0, 0, -99_920.0]  # particle 37 passes 1e5 m/s at step 8
    x = base.position.copy()
    x[37] += [5000.0, 0, 0]
    world = World(replace(base, velocity=v, position=x))
    with pytest.raises(RunawayStateError, match=r"at step 8 \(particle 37,"):
        for _ in range(10):
            world.step(3, wait=False)
    assert world.steps <= 3 * MAX_PENDING  # the calls ahead stop at the first read that finds it
    with pytest.raises(RunawayStateError, match=r"particle 37,"):
        world.settle()
