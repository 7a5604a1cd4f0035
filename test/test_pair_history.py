"""A listed contact keeps its history at its partner's entry in the neighbour list
(contact_history.py): a rebuilt list must carry every spring to the partner's new entry, to a key
when the particle no longer fits its list, and back, and leave the physics as it was, bit for bit.
"""
import numpy as np
import pytest
import warp as wp

from impetus_ros.physics.contact_history import FREE, ContactHistory
from impetus_ros.physics.kernel_args import arg_structs
from impetus_ros.physics.kernels.history import make_carry_kernel

R = 0.01
ENTRIES, SLOTS = 8, 12


def random_rows(rng, n):
    """Per particle: its old list (None: it walked the grid), the old entries holding a contact,
    its keyed partners (only where it walked the grid: a listed particle keys walls only) and the
    new list (None: it walks the grid now), which keeps most partners, drops some, adds some."""
    rows = []
    for i in range(n):
        pool = [j for j in range(40) if j != i]
        old = None if rng.random() < 0.2 else np.sort(rng.choice(pool, rng.integers(0, ENTRIES + 1), replace=False))
        held = [] if old is None else [b for b in range(len(old)) if rng.random() < 0.6]
        keyed = [] if old is not None else [int(j) for j in rng.choice(pool, rng.integers(0, 6), replace=False)]
        new = None
        if rng.random() >= 0.2:
            keep = [int(j) for j in (keyed if old is None else old) if rng.random() < 0.7]
            extra = [int(j) for j in rng.choice(pool, 5, replace=False) if j not in keep]
            new = np.sort(np.array((keep + extra)[:rng.integers(0, ENTRIES + 1)], dtype=np.int64))
        rows.append((old, held, keyed, new))
    return rows


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_carry_moves_every_spring_to_its_partners_new_entry(device, seed):
    rng = np.random.default_rng(seed)
    n = 300
    rows = random_rows(rng, n)
    count = np.zeros(n, np.int32)
    items = np.full((n, ENTRIES), -7, np.int32)  # -7: an entry no list holds
    fresh_count = np.zeros(n, np.int32)
    fresh_items = np.full((n, ENTRIES), -7, np.int32)
    held = np.zeros(n, np.int64)
    key = np.full((SLOTS, n), FREE, np.int32)
    spring = rng.normal(size=(SLOTS, n, 3)).astype(np.float32)
    roll = rng.normal(size=(SLOTS, n, 3)).astype(np.float32)
    pair_spring = rng.normal(size=(ENTRIES, n, 3)).astype(np.float32)
    pair_roll = rng.normal(size=(ENTRIES, n, 3)).astype(np.float32)
    want = []  # per particle: partner -> (spring, roll) as held before
    for i, (old, hb, keyed, new) in enumerate(rows):
        key[0, i] = -2  # a wall's contact: it stays where it is
        had = {}
        if old is None:
            count[i] = ENTRIES + 3
            for k, j in enumerate(keyed, start=1):
                key[k, i] = j
                had[int(j)] = (spring[k, i].copy(), roll[k, i].copy())
        else:
            count[i], items[i, :len(old)] = len(old), old
            for b in hb:
                held[i] |= 1 << b
                had[int(old[b])] = (pair_spring[b, i].copy(), pair_roll[b, i].copy())
        if new is None:
            fresh_count[i] = ENTRIES + 1
        else:
            fresh_count[i], fresh_items[i, :len(new)] = len(new), new
        want.append(had)
    dev = device
    h = ContactHistory(n, "float32", dev, rolling=True, slots=SLOTS, entries=ENTRIES)
    h.key.assign(key)
    for a, v in ((h.spring, spring), (h.roll, roll), (h.pair_spring, pair_spring), (h.pair_roll, pair_roll)):
        a.assign(v)
    h.pair_held.assign(held.astype(np.uint32).view(np.int32))
    # (built here [particle, entry]; the device keeps the lists [entry, particle])
    arrays = [wp.array(np.ascontiguousarray(a.T), dtype=wp.int32, device=dev)
              for a in (count, items, fresh_count, fresh_items)]
    stale = wp.ones(1, dtype=wp.int32, device=dev)
    wp.launch(make_carry_kernel("float32", True), dim=n, device=dev,
              inputs=[stale, ENTRIES, *arrays, h.kernel_args(arg_structs("float32").history)])
    count2, items2 = arrays[0].numpy(), arrays[1].numpy().T
    held2 = h.pair_held.numpy().astype(np.int64) & 0xFFFFFFFF
    key2, spring2, roll2 = h.key.numpy(), h.spring.numpy(), h.roll.numpy()
    ps2, pr2 = h.pair_spring.numpy(), h.pair_roll.numpy()
    dropped = 0
    for i, (old, _, _, new) in enumerate(rows):
        assert count2[i] == fresh_count[i]
        assert key2[0, i] == -2  # the wall's contact is where it was
        np.testing.assert_array_equal(spring2[0, i], spring[0, i])
        got = {}  # partner -> (spring, roll), wherever it is kept now
        if new is not None:
            np.testing.assert_array_equal(items2[i, :len(new)], new)
            assert held2[i] >> len(new) == 0
            got = {int(j): (ps2[a, i], pr2[a, i]) for a, j in enumerate(new) if held2[i] >> a & 1}
        else:
            assert held2[i] == 0
        for k in range(1, SLOTS):
            if key2[k, i] >= 0:
                assert int(key2[k, i]) not in got  # moved, not copied
                got[int(key2[k, i])] = (spring2[k, i], roll2[k, i])
        expect = dict(want[i])
        if old is not None and new is not None:  # a listed partner the new list lacks: opened
            gone = [j for j in expect if j not in new]
            dropped += len(gone)
            for j in gone:
                del expect[j]
        assert got.keys() == expect.keys(), i
        for j, (s, r) in expect.items():
            np.testing.assert_array_equal(got[j][0], s)
            np.testing.assert_array_equal(got[j][1], r)
    assert dropped  # the cases include every kind: partners left, came, moved, went to keys and back
    kinds = {(old is None, new is None) for old, _, _, new in rows}
    assert kinds == {(False, False), (False, True), (True, False), (True, True)}


def pile(rolling=0.1):
    rng = np.random.default_rng(7)
    pts = [[x * 1.99 * R + rng.normal(0, 0.02 * R), y * 1.99 * R + rng.normal(0, 0.02 * R), R + z * 1.995 * R]
           for x in range(5) for y in range(5) for z in range(4)]  # overlapping a little: released, they fly apart
    return {"world": {"dt": 5.0e-5},
            "material": {"friction": 0.5, "rolling_friction": rolling, "stiffness": 1.0e5, "density": 2500.0},
            "planes": [{"normal": [0, 0, 1], "offset": 0}, {"normal": [1, 0, 0], "offset": R},
                       {"normal": [0, 1, 0], "offset": R}],
            "particles": [{"position": p, "radius": R} for p in pts]}


def test_rebuilding_the_list_every_step_changes_nothing(make_world, monkeypatch):
    """A rebuild changes only which candidates the list holds (and their entries), never a
    touching pair's order or its spring: a world rebuilt every step runs bit for bit like one
    rebuilt when a particle moved half the skin."""
    import impetus_ros.physics.stepper as stepper
    monkeypatch.setattr(stepper, "REORDER_AFTER_REBUILDS", 10 ** 9)  # both keep their first order
    plain, rebuilt = make_world(pile()), make_world(pile())
    for _ in range(800):
        plain.step(1)
        rebuilt.stepper.a.stale.fill_(1)
        rebuilt.step(1)
    pairs = {k: v for k, v in rebuilt.open_contacts().items() if isinstance(k[1], int)}
    assert len(pairs) > 60 and any(np.any(s != 0) for s, _ in pairs.values())
    assert rebuilt.stats()["neighbour_rebuilds"] > 700 > 10 * plain.stats()["neighbour_rebuilds"]
    np.testing.assert_array_equal(rebuilt.positions(), plain.positions())
    np.testing.assert_array_equal(rebuilt.velocities(), plain.velocities())
    a, b = plain.open_contacts(), rebuilt.open_contacts()
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k][0], b[k][0])
        np.testing.assert_array_equal(a[k][1], b[k][1])


def test_a_particle_past_its_list_keeps_its_springs_by_key_and_back(make_world):
    """A wider reach gives particles more candidates than the list holds: their springs move to
    keys (they walk the grid), and back to list entries once they fit again; none is lost."""
    w = make_world(pile())
    w.step(800)
    before = w.open_contacts()
    assert sum(isinstance(k[1], int) for k in before) > 60
    nb, st = w.solver.neighbours, w.stepper
    flag, spare = wp.ones(1, dtype=wp.int32, device=w.device), wp.zeros(1, dtype=wp.int32, device=w.device)
    skin = nb._skin
    over = []
    for reach in (1.6 * R, skin):  # past the list for most particles, then as built
        nb._skin = type(skin)(reach)
        flag.fill_(1)
        nb.refresh(st.a.x, w.model.constants.radius, flag, spare, w.solver.body_args, cache=False)
        over.append(int((nb.count.numpy() > nb.capacity).sum()))
        after = w.open_contacts()
        assert after.keys() == before.keys()
        for k in before:
            np.testing.assert_array_equal(after[k][0], before[k][0])
            np.testing.assert_array_equal(after[k][1], before[k][1])
    assert 0 < over[0] < w.count and over[1] == 0
    assert w.stats()["history_overflow"] == 0


def test_a_reorder_moves_the_lists_with_their_springs(make_world):
    """The cell order moves particles to other slots: each list goes with its particle, its
    entries renamed, so the contacts (and the next rebuild's carry) keep every spring."""
    w = make_world(pile())
    w.step(800)  # the grains flew apart: the cell order of the first step no longer holds
    before, ids = w.open_contacts(), w.solver.slot_ids()
    w.stepper.reorder_due = True
    w.step(0)
    assert (w.solver.slot_ids() != ids).sum() > w.count // 4
    nb, st = w.solver.neighbours, w.stepper
    flag, spare = wp.ones(1, dtype=wp.int32, device=w.device), wp.zeros(1, dtype=wp.int32, device=w.device)
    for rebuilt in (False, True):  # the reordered lists, then the list rebuilt from them
        if rebuilt:
            nb.refresh(st.a.x, w.model.constants.radius, flag, spare, w.solver.body_args, cache=False)
        after = w.open_contacts()
        assert after.keys() == before.keys() and sum(isinstance(k[1], int) for k in after) > 60
        for k in before:
            np.testing.assert_array_equal(after[k][0], before[k][0])
            np.testing.assert_array_equal(after[k][1], before[k][1])


def assert_held_matches_keys(w):
    """``held`` (which keyed slots hold a contact: the step reads it, not the keys) is the keys'."""
    h = w.solver.history
    taken = (h.key.numpy() != FREE).astype(np.int64)
    bits = (taken << np.arange(h.slots, dtype=np.int64)[:, None]).sum(axis=0)
    np.testing.assert_array_equal(h.held.numpy(), bits)


def test_the_held_slots_follow_the_keys(make_world):
    """Through contacts opening and closing on walls and grains, rebuilds, a reorder and particles
    that walk the grid (their pair contacts keyed): the step's mask of held keyed slots is right."""
    w = make_world(pile())
    for _ in range(4):
        w.step(200)
        assert_held_matches_keys(w)
    w.stepper.reorder_due = True
    w.step(1)
    assert_held_matches_keys(w)
    nb, st = w.solver.neighbours, w.stepper
    flag, spare = wp.ones(1, dtype=wp.int32, device=w.device), wp.zeros(1, dtype=wp.int32, device=w.device)
    nb._skin = type(nb._skin)(1.6 * R)  # past the list: pair contacts go to keys
    nb.refresh(st.a.x, w.model.constants.radius, flag, spare, w.solver.body_args, cache=False)
    assert (nb.count.numpy() > nb.capacity).any()
    assert_held_matches_keys(w)
    assert int(w.solver.history.held.numpy().max()) > 1  # pairs keyed besides a wall
    w.step(50)  # walking the grid, stepping
    assert_held_matches_keys(w)


def test_a_file_from_before_the_listed_histories_loads_with_every_spring(tmp_path, device):
    """A saved world from before the list held its contacts' histories keeps every contact
    keyed: loaded, the listed ones move to their entries and it steps as the world that saved it."""
    from impetus_ros.physics import World

    w = World.from_scene(pile(), device=device)
    w.step(800)
    with np.load(w.save_state(tmp_path / "now.npz")) as z:
        e = {k: z[k] for k in z.files}
    key, spring, roll = e["device/history.key"], e["device/history.spring"], e["device/history.roll"]
    items, listed = e["device/list.items"], e["device/list.count"]
    held = e["device/history.pair_held"].astype(np.int64) & 0xFFFFFFFF
    moved = 0
    for i in range(len(listed)):  # the old layout: every contact keyed
        for s in range(items.shape[1]):
            if held[i] >> s & 1:
                k = int(np.flatnonzero(key[:, i] == FREE)[0])
                key[k, i] = items[i, s]
                spring[k, i], roll[k, i] = e["device/history.pair_spring"][s, i], e["device/history.pair_roll"][s, i]
                moved += 1
    assert moved > 60
    old = {k: v for k, v in e.items() if not k.startswith(("device/history.pair_", "device/list.count",
                                                          "device/list.items", "device/history.held"))}
    np.savez(tmp_path / "old.npz", **old)
    back = World.from_state(tmp_path / "old.npz", device=device)
    assert_held_matches_keys(back)
    a, b = w.open_contacts(), back.open_contacts()
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(b[k][0], a[k][0])
    w.step(200)
    back.step(200)
    np.testing.assert_array_equal(back.positions(), w.positions())


def test_a_world_saved_right_after_a_reorder_continues_bit_for_bit(tmp_path, device):
    """A reorder moves the lists and where they were built: the saved list, rebuilt on loading
    where it was built, is the list the springs are at."""
    from impetus_ros.physics import World

    w = World.from_scene(pile(), device=device)
    w.step(800)
    w.stepper.reorder_due = True
    w.step(0)
    back = World.from_state(w.save_state(tmp_path / "reordered.npz"), device=device)
    a, b = w.open_contacts(), back.open_contacts()
    assert a.keys() == b.keys() and len(a) > 60
    w.step(300)
    back.step(300)
    np.testing.assert_array_equal(back.positions(), w.positions())


def test_a_reorder_renames_only_the_lists_a_particle_holds(device):
    """A particle past its list walks the grid; its row holds whatever was there (nothing to
    rename, nor to read a slot by)."""
    from impetus_ros.physics.neighbours.verlet import NeighbourList

    n, cap = 6, 4
    nb = NeighbourList(n, 0.002, R, "float32", device, bodies=False, capacity=cap)
    rows = np.array([[1, 2, 0, 0], [0, 0, 0, 0], [0, 1, 5, 0]] + [[-2 ** 30] * cap] * 3, np.int32)
    counts = np.array([2, 1, 3, cap + 5, cap + 1, cap + 9], np.int32)  # 3, 4, 5 walk the grid
    nb.items.assign(np.ascontiguousarray(rows.T))  # the device keeps [entry, particle]
    nb.count.assign(counts)
    nb.x_built.assign(np.arange(3 * n, dtype=np.float32).reshape(n, 3))
    order = np.array([5, 3, 0, 2, 4, 1], np.int32)  # new slot s holds old slot order[s]
    new_of_old = np.argsort(order).astype(np.int32)
    nb.permute(wp.array(order, device=device), wp.array(new_of_old, device=device), n)
    got_counts, got_rows, got_x = nb.count.numpy(), nb.items.numpy().T, nb.x_built.numpy()
    np.testing.assert_array_equal(got_counts, counts[order])
    np.testing.assert_array_equal(got_x, np.arange(3 * n).reshape(n, 3)[order])
    for s, o in enumerate(order):
        if counts[o] <= cap:
            np.testing.assert_array_equal(got_rows[s, :counts[o]], new_of_old[rows[o, :counts[o]]])


def test_friction_off_keeps_no_spring_for_when_it_comes_back(make_world):
    """With friction off and rolling resistance on, contacts keep a history (the rolling moment)
    but their tangential spring must hold nothing: once friction is back, it starts from zero."""
    w = make_world(pile())
    w.step(400)
    assert any(np.any(s != 0) for s, _ in w.open_contacts().values())
    w.configure(friction=0.0)
    w.step(400)  # contacts open and close meanwhile
    contacts = w.open_contacts()
    assert len(contacts) > 60 and any(np.any(r != 0) for _, r in contacts.values())
    assert all(not np.any(s) for s, _ in contacts.values())
