"""world.neighbours picks how contacts are found; world.grid, its old name, still works and says
so once, and the two may not disagree."""
import logging

import pytest

from impetus_ros.physics import SceneError, load_scene


def world(**keys):
    return {"world": keys, "particles": [{"position": [0, 0, 0], "radius": 0.01}]}


def test_the_verlet_list_is_the_default():
    assert load_scene(world()).neighbours == "verlet_list"


@pytest.mark.parametrize("value", ["verlet_list", "slots"])
def test_world_neighbours_selects_the_search(value, caplog):
    with caplog.at_level(logging.WARNING, logger="impetus_ros.physics"):
        assert load_scene(world(neighbours=value)).neighbours == value
    assert not caplog.records


@pytest.mark.parametrize("old,new", [("sorted", "verlet_list"), ("slots", "slots")])
def test_the_old_grid_key_is_read_with_one_deprecation_line(old, new, caplog):
    with caplog.at_level(logging.WARNING, logger="impetus_ros.physics"):
        assert load_scene(world(grid=old)).neighbours == new
    lines = [r.getMessage() for r in caplog.records]
    assert lines == [f"world.grid is deprecated: write world.neighbours: {new} (grid: {old} selects it)"]


def test_both_keys_may_agree_but_not_disagree():
    assert load_scene(world(grid="slots", neighbours="slots")).neighbours == "slots"
    with pytest.raises(SceneError, match=r"^world\.grid: 'sorted' selects neighbours 'verlet_list', "
                                         r"but world\.neighbours says 'slots'"):
        load_scene(world(grid="sorted", neighbours="slots"))


@pytest.mark.parametrize("keys,match", [({"neighbours": "sorted"}, r"^world\.neighbours: must be one of"),
                                        ({"grid": "list"}, r"^world\.grid: must be one of")])
def test_an_unknown_value_names_its_key(keys, match):
    with pytest.raises(SceneError, match=match):
        load_scene(world(**keys))
