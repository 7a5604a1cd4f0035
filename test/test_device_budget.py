"""The World checks its device's free memory against what the scene holds there per particle
before it allocates anything on it."""
import pytest
import warp as wp

from impetus_ros.physics import World, limits, load_scene
from impetus_ros.physics import model as model_module
from impetus_ros.physics.scene import SceneError

SCENE = {"world": {"device": "cpu"}, "material": {"rolling_friction": 0.1},
         "particles": [{"block": {"lower": [0, 0, 0], "upper": [0.42, 0.42, 0.2], "radius": 0.01}}]}


def test_a_world_its_device_cannot_hold_is_refused_with_both_figures(monkeypatch):
    scene = load_scene(SCENE)
    monkeypatch.setattr(model_module, "memory_available", lambda: 1 << 20)
    with pytest.raises(SceneError, match=r"^particles: 4,410 particles need 0.00 GiB on cpu \(1\d\d\d B each\), "
                                         r"more than the 0.00 GiB free there"):
        World.from_scene(scene)


def test_the_figure_counts_the_history_and_rolling_springs():
    base = World.from_scene(load_scene(dict(SCENE, material={})))
    rolling = World.from_scene(load_scene(SCENE))
    per, per_rolling = base.model.device_bytes_per_particle(), rolling.model.device_bytes_per_particle()
    # a 3 x float32 moment in each of 12 keyed entries and each of the list's 16 entries
    assert per_rolling - per == 12 * 12 + 16 * 12
    nb = rolling.solver.neighbours
    held = (rolling.solver.history.nbytes + nb.fresh_items.capacity + nb.fresh_count.capacity) / rolling.count
    # the history (and the rebuilt list it is carried to) is what it says beyond the engine's
    assert held == per_rolling - limits.BYTES_PER_PARTICLE


@pytest.mark.parametrize("radii", [(0.01, 0.01), (0.005, 0.02)])  # equal spheres; a list at its widest
def test_the_figure_is_never_less_than_what_the_world_holds(radii):
    from impetus_ros.bench.commit_rate import arrays_bytes

    small, big = radii
    parts = [{"block": {"lower": [0, 0, 0], "upper": [0.42, 0.42, 0.2], "radius": small}},
             {"block": {"lower": [0, 0, 0.25], "upper": [0.42, 0.42, 0.4], "radius": big}}]
    w = World.from_scene(load_scene(dict(SCENE, particles=parts)))
    w.step(2)
    holds = arrays_bytes(w) / w.count
    assert holds <= w.model.device_bytes_per_particle() < 2.0 * holds


def test_the_packed_constants_are_counted_once():
    """radius, 1/m, 1/I and 1/m_t are columns of one buffer: a view's capacity spans its owner."""
    from impetus_ros.bench.commit_rate import arrays_bytes
    from impetus_ros.physics.snapshot import device_arrays_nbytes

    w = World.from_scene(load_scene(SCENE))
    c = w.model.constants
    assert all(getattr(c, name).capacity == c.packed.capacity for name in c.NAMES)  # why it matters
    assert arrays_bytes(c) == c.packed.capacity + c.material.capacity
    assert arrays_bytes(w) == arrays_bytes(w, seen={id(getattr(c, name)) for name in c.NAMES})
    before = device_arrays_nbytes(w)
    c.radius = wp.clone(c.radius)  # a buffer of its own is one more buffer
    assert device_arrays_nbytes(w) == before + c.radius.capacity
