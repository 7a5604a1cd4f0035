"""world.neighbours picks how contacts are found; world.grid, its old name, still works and says
so once, and the two may not disagree."""
import logging
import subprocess
import sys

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
    assert lines == [f"<dict>: world.grid is deprecated: write world.neighbours: {new} (grid: {old} selects it)"]
    assert load_scene(world(grid=old)).grid == old  # the old name of the search, read-only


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


@pytest.mark.parametrize("file_keys,override", [({"neighbours": "verlet_list"}, {"grid": "slots"}),
                                                ({"grid": "sorted"}, {"neighbours": "slots"}),
                                                ({"neighbours": "verlet_list"}, {"neighbours": "slots"})])
def test_an_override_of_either_key_replaces_the_files_choice(file_keys, override):
    assert load_scene(world(**file_keys), **override).neighbours == "slots"


def test_the_old_spelling_under_the_new_key_gets_a_hint():
    with pytest.raises(SceneError, match=r"got 'sorted' \(world\.grid: sorted was the old spelling of "
                                         r"neighbours: verlet_list\)"):
        load_scene(world(neighbours="sorted"))


def test_a_refused_file_with_the_old_key_says_one_thing(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("world: {grid: sorted}\nparticles: [{position: [0, 0, 0], radius: -1}]\n")
    r = subprocess.run([sys.executable, "-m", "impetus_ros.physics.cli", "--scene", str(f), "--steps", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [line for line in r.stderr.splitlines() if "radius" in line]
    assert len(r.stderr.splitlines()) == 1, r.stderr
