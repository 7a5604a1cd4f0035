"""The bucket grid's table after any sequence of builds holds exactly the particles of the last
build, bucket by bucket, as a grouping in numpy says (wrapped indices, negative coordinates,
slots permuted between builds), although a build empties only the buckets the one before filled."""
import numpy as np
import warp as wp

from impetus_ros.physics.neighbours.buckets import BucketGrid

CELL = 0.05
DIMS = 16


def table(grid) -> dict[int, list[int]]:
    head, nxt = grid.head.numpy(), grid.next_of.numpy()
    out = {}
    for b in np.nonzero(head != -1)[0]:
        j, slots = int(head[b]), []
        while j != -1:
            slots.append(j)
            j = int(nxt[j])
            assert len(slots) <= len(nxt), f"bucket {b}: its chain loops"
        out[int(b)] = sorted(slots)
    return out


def expected(x: np.ndarray) -> dict[int, list[int]]:
    c = np.floor(x * np.float32(1.0 / CELL)).astype(np.int64) & (DIMS - 1)
    b = (c[:, 2] * DIMS + c[:, 1]) * DIMS + c[:, 0]
    out = {}
    for i, k in enumerate(b):
        out.setdefault(int(k), []).append(i)
    return out


def build(grid, x: np.ndarray, stale: int = 1):
    xs = wp.array(x, dtype=wp.vec3, device=grid.device)
    flag = wp.array([stale], dtype=wp.int32, device=grid.device)
    for cmd in grid.launches(xs, flag):
        cmd.launch()


def test_every_build_leaves_exactly_its_own_particles_in_the_table(device):
    rng = np.random.default_rng(7)
    n = 2000
    grid = BucketGrid(n, CELL, DIMS, "float32", device)
    spread = rng.uniform(-2.0, 2.0, (n, 3)).astype(np.float32)  # wraps the 16^3 table several times
    clumped = rng.uniform(0.0, 0.12, (n, 3)).astype(np.float32)  # a few buckets: the rest must empty
    moved = (spread[rng.permutation(n)] + np.float32(0.37)).astype(np.float32)  # slots permuted
    one_cell = np.full((n, 3), -0.01, np.float32)
    for x in (spread, clumped, moved, one_cell, spread):
        build(grid, x)
        assert table(grid) == expected(x)
    build(grid, clumped, stale=0)  # an unflagged build leaves the table as it was
    assert table(grid) == expected(spread)
