"""The bucket grid's table after any sequence of builds holds exactly the particles of the last
build, bucket by bucket, as a grouping in numpy says (wrapped indices, negative coordinates,
slots permuted between builds), although a build empties only the buckets the one before filled;
and ``fit`` splits the table among the axes as the particles' occupied cells ask."""
import numpy as np
import warp as wp

from impetus_ros.physics.neighbours.buckets import BucketGrid

CELL = 0.05
DIMS = 16
BITS = 12  # DIMS^3: an even split before any fit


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


def expected(x: np.ndarray, dims=(DIMS, DIMS, DIMS)) -> dict[int, list[int]]:
    c = np.floor(x * np.float32(1.0 / CELL)).astype(np.int64) & (np.array(dims) - 1)
    b = (c[:, 2] * dims[1] + c[:, 1]) * dims[0] + c[:, 0]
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
    grid = BucketGrid(n, CELL, BITS, "float32", device)
    assert grid.shape() == (DIMS, DIMS, DIMS)
    spread = rng.uniform(-2.0, 2.0, (n, 3)).astype(np.float32)  # wraps the 16^3 table several times
    clumped = rng.uniform(0.0, 0.12, (n, 3)).astype(np.float32)  # a few buckets: the rest must empty
    moved = (spread[rng.permutation(n)] + np.float32(0.37)).astype(np.float32)  # slots permuted
    one_cell = np.full((n, 3), -0.01, np.float32)
    for x in (spread, clumped, moved, one_cell, spread):
        build(grid, x)
        assert table(grid) == expected(x)
    build(grid, clumped, stale=0)  # an unflagged build leaves the table as it was
    assert table(grid) == expected(spread)


def fitted(x: np.ndarray, bits: int, device) -> tuple:
    grid = BucketGrid(len(x), CELL, bits, "float32", device)
    grid.fit(wp.array(x, dtype=wp.vec3, device=device), len(x))
    return grid


def occupied(x: np.ndarray) -> np.ndarray:
    c = np.floor(x * np.float32(1.0 / CELL)).astype(np.int64)
    return np.array([len(np.unique(c[:, a])) for a in range(3)])


def test_fit_gives_each_axis_what_its_occupied_cells_need_and_the_rest_to_the_widest(device):
    rng = np.random.default_rng(3)
    # a flat bed: 200 x 30 x 3 cells
    flat = rng.uniform([0, 0, 0], [200 * CELL, 30 * CELL, 3 * CELL], (6000, 3)).astype(np.float32)
    assert occupied(flat).tolist() == [200, 30, 3]
    # it needs 8 + 5 + 3 bits (the cell either side of the occupied ones included)
    assert fitted(flat, 16, device).shape() == (256, 32, 8)
    assert fitted(flat, 18, device).shape() == (512, 64, 8)  # bits over: the widest first, in turn
    assert fitted(flat, 14, device).shape() == (64, 32, 8)  # 2 short: the widest gives them up (it wraps)
    # one far particle does not stretch the table: cells are counted, not spanned
    wild = np.vstack([flat, [[1e4, 0.0, 0.0]]]).astype(np.float32)
    assert fitted(wild, 16, device).shape() == (256, 32, 8)
    # a single cell still gets 4 a side
    assert fitted(np.zeros((5, 3), np.float32), 6, device).shape() == (4, 4, 4)


def test_a_fitted_table_holds_exactly_the_particles_of_each_build(device):
    rng = np.random.default_rng(5)
    n = 3000
    flat = rng.uniform([-3.0, -0.4, 0.0], [3.0, 0.4, 0.1], (n, 3)).astype(np.float32)  # 120 x 16 x 2
    grid = fitted(flat, 12, device)
    dims = grid.shape()
    assert dims == (32, 32, 4)  # 7 + 5 + 2 bits asked, 2 over: x wraps its 120 cells onto 32
    build(grid, flat)
    assert table(grid) == expected(flat, dims)
