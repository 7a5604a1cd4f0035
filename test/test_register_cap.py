"""The step kernel's register cap: the highest that needs the fewest waves of blocks."""
import pytest

from impetus_ros.physics import World
from impetus_ros.physics.register_cap import AUTO, CAPS, register_cap, resolve, waves
from impetus_ros.physics.stepper import LaunchSettings

H200_SMS = 132


def test_one_wave_launch_keeps_the_highest_cap_that_fits_it():
    # 128-thread blocks, 65,536 registers an SM: 96 -> 5 blocks (84,480 threads a wave),
    # 80 -> 6 (101,376), 72 -> 7 (118,272), 64 -> 8 (135,168)
    assert register_cap(50_000, 128, H200_SMS) == 96
    assert register_cap(84_480, 128, H200_SMS) == 96
    assert register_cap(84_481, 128, H200_SMS) == 80
    assert register_cap(101_152, 128, H200_SMS) == 80  # the 32x trench's wheel bed
    assert register_cap(101_377, 128, H200_SMS) == 72
    assert register_cap(135_168, 128, H200_SMS) == 64


def test_many_waves_take_the_fewest_and_ties_the_highest():
    assert register_cap(1_000_000, 128, H200_SMS) == 64  # 8 waves at 64, 9 at 72, 10 at 80
    assert register_cap(150_000, 128, H200_SMS) == 96  # two waves at every cap
    assert register_cap(219_300, 128, H200_SMS) == 72  # two at 64 and 72, three at 80 and 96
    for n in (1, 1000, 99_452, 433_296, 1_032_408, 10_000_000):
        cap = register_cap(n, 128, 114)  # an H100 PCIe's SMs
        fewest = min(waves(n, c, 128, 114) for c in CAPS)
        assert waves(n, cap, 128, 114) == fewest
        assert all(c <= cap for c in CAPS if waves(n, c, 128, 114) == fewest)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="sm_count"):
        register_cap(100, 128, 0)


class _Cuda:
    is_cuda, sm_count = True, H200_SMS


class _Cpu:
    is_cuda, sm_count = False, 0


def test_resolve_keeps_an_explicit_cap_and_picks_auto_on_cuda_only():
    assert resolve(88, 10**6, 128, _Cuda()) == 88
    assert resolve(None, 10**6, 128, _Cuda()) is None
    assert resolve(AUTO, 10**6, 128, _Cuda()) == 64
    assert resolve(AUTO, 10**6, 128, _Cpu()) == CAPS[0]


def test_the_world_resolves_its_cap_once_for_its_particles():
    scene = {"world": {"dt": 1e-4, "solver": "dem"},
             "particles": [{"position": [0.0, 0.0, 0.1 * k], "radius": 0.02} for k in range(3)]}
    assert LaunchSettings().max_registers == AUTO
    world = World.from_scene(scene, device="cpu")
    assert world.solver.max_registers == CAPS[0]
    capped = World.from_scene(scene, device="cpu", launch=LaunchSettings(max_registers=72))
    assert capped.solver.max_registers == 72
