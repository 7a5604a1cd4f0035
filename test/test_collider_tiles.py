"""The step split by collider tiles (collider_tiles.py): the tiles near no collider stepped by a
kernel without the collider code, the others by one with it; the same step as one kernel (bit for
bit on the CPU), with every particle a collider may touch in a marked tile."""
import numpy as np
import pytest

from impetus_ros.physics import World
from impetus_ros.physics.collider_tiles import TILE_SHIFT, TILED_FROM
from impetus_ros.physics.kernel_args import arg_structs
from impetus_ros.physics.stepper import LaunchSettings
from test_collider_calls import BLADE, R, TOOL, bed


def scene():
    """A 24 x 24 x 4 bed (18 tiles) with a ball and a spinning blade moving through it."""
    return bed([TOOL, BLADE], n_side=24)


def posed(w):
    w.set_collider_pose("tool", (0.03, 0.06, 0.045), velocity=(0.5, 0.2, -0.3), angular_velocity=(0, 0, 0))
    w.set_collider_pose("blade", (0.2, 0.15, 0.05), velocity=(-0.4, 0.0, -0.2),
                        angular_velocity=(0.0, 0.0, 30.0))
    return w


def near_any(w) -> np.ndarray:
    """The particles inside some collider's box and bounding sphere (collider_calls.near_collider),
    in slot order, at the colliders' device pose."""
    x = w.stepper.a.x.numpy().astype(np.float64)  # by slot, as the tiles are
    r = w.model.constants.radius.numpy().astype(np.float64)
    c = w.model.colliders
    out = np.zeros(len(x), bool)
    for k in range(c.count):
        rel = x - c.x_d.numpy()[k]
        box = np.all(np.abs(rel) < c.extent_d.numpy()[k] + r[:, None], axis=1)
        out |= box & (np.linalg.norm(rel, axis=1) < c.bound_d.numpy()[k] + r)
    return out


def test_the_split_step_is_the_one_kernels_step(make_world, device):
    def run(tiles):
        w = posed(make_world(scene(), launch=LaunchSettings(collider_tiles=tiles)))
        marks = []
        for _ in range(6):
            w.step(40)
            if tiles:
                marks.append(int(w.solver.tiles.near_tile.numpy().sum()))
        return (w.positions(), w.velocities(), np.asarray(w.collider_wrench("tool")[0]),
                np.asarray(w.collider_wrench("blade")[1])), marks, w
    one, _, w1 = run(False)
    split, marks, w = run(True)
    assert w1.solver.tiles is None and "collider_tiles" in w.stages
    tiles = len(w.solver.tiles.near_tile)
    assert tiles == 18 and all(0 < m < tiles for m in marks) and len(set(marks)) > 1  # they move
    assert np.abs(one[2]).max() > 0.0 and np.abs(one[3]).max() > 0.0  # both tools are in the grains
    if device == "cpu":
        for a, b in zip(one, split):
            np.testing.assert_array_equal(a, b)
    else:  # CUDA may round the two kernels' multiply-adds differently
        np.testing.assert_allclose(one[0], split[0], atol=0.002 * R)
        np.testing.assert_allclose(one[1], split[1], atol=1e-3)


def test_every_particle_a_collider_may_touch_is_in_a_marked_tile(make_world):
    w = posed(make_world(scene(), launch=LaunchSettings(collider_tiles=True)))
    seen = 0
    for _ in range(12):
        w.step(20)
        w.solver.tiles.mark(w.model.colliders.kernel_args(arg_structs("float32").colliders))  # this pose
        near = near_any(w)
        marked = np.repeat(w.solver.tiles.near_tile.numpy() != 0, 1 << TILE_SHIFT)[: len(near)]
        assert not np.any(near & ~marked)
        seen += int(near.sum())
    assert seen > 100


def test_a_saved_world_bounds_its_tiles_when_loaded(make_world, tmp_path):
    launch = LaunchSettings(collider_tiles=True)
    w = posed(make_world(scene(), launch=launch))
    w.step(60)
    path = w.save_state(tmp_path / "mid.npz")
    w.step(120)
    loaded = World.from_state(path, launch=launch)
    loaded.step(120)
    np.testing.assert_array_equal(loaded.positions(), w.positions())


def test_auto_splits_only_big_worlds_and_a_wrong_setting_is_refused(make_world):
    assert make_world(scene()).solver.tiles is None
    assert TILED_FROM > 24 * 24 * 4
    assert make_world(bed([], n_side=24), launch=LaunchSettings(collider_tiles=True)).solver.tiles is None
    with pytest.raises(ValueError, match=r"collider_tiles: True, False or 'auto', got 'yes'"):
        LaunchSettings(collider_tiles="yes")
