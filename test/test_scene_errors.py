"""A bad scene gets one clear error naming the key path and the reason."""
import math

import pytest

from impetus_ros.physics import SceneError, World, load_scene

GOOD = {"particles": [{"position": [0, 0, 1], "radius": 0.05}]}


def with_(**changes):
    scene = {"world": {"device": "cpu"}, "particles": [{"position": [0, 0, 1], "radius": 0.05}]}
    for path, value in changes.items():
        node = scene
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node.setdefault(k, {})
        node[keys[-1]] = value
    return scene


@pytest.mark.parametrize("scene,match", [
    (with_(world__colour="red"), r"^world\.colour: unknown key \(allowed: device, dt"),
    (with_(world__dt="fast"), r"^world\.dt: must be a number"),
    (with_(world__dt=-1e-3), r"^world\.dt: must be > 0"),
    (with_(world__solver="pbd"), r"^world\.solver: must be one of"),
    (with_(world__gravity=[0, 0]), r"^world\.gravity: "),
    (with_(material__restitution=1.5), r"^material\.restitution: must be <= 1"),
    (with_(material__friction=math.nan), r"^material\.friction: must be finite"),
    ({"particles": [{"position": [0, 0, 1], "radius": -1}]}, r"^particles\[0\]\.radius: must be > 0"),
    ({"particles": [{"position": [0, math.inf, 1], "radius": 1}]}, r"^particles\[0\]\.position"),
    ({"particles": [{"block": {"lower": [0, 0, 0], "upper": [1, 1, -1], "radius": 0.1}}]},
     r"^particles\[0\]\.block\.upper\[2\]: must be >= lower"),
    ({"particles": [{"random": {"lower": [0, 0, 0], "upper": [1, 1, 1], "radius": 0.1}}]},
     r"^particles\[0\]\.random\.count: required key is missing"),
    ({"particles": [], "planes": [{"normal": [0, 0, 0]}]}, r"^planes\[0\]\.normal: must not be zero-length"),
    ({"particles": [], "control_sphere": {"position": [0, 0, 0]}}, r"^control_sphere\.radius: required key is missing"),
    ({"particles": "many"}, r"^particles: must be a list"),
    ({}, r"^particles: required key is missing"),
])
def test_bad_scene_names_key_and_reason(scene, match):
    with pytest.raises(SceneError, match=match):
        World.from_scene(scene)


def test_file_errors_name_the_file(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("world: {dt: 1.0e-4}\nparticles:\n  - {position: [0, 0, 1], radius: zero}\n")
    with pytest.raises(SceneError, match=r"bad\.yaml: particles\[0\]\.radius: must be a number"):
        load_scene(f)
    f.write_text("world: [unclosed\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(f)
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(tmp_path / "missing.yaml")


def test_yaml_exponent_without_sign_is_a_number(tmp_path):
    f = tmp_path / "s.yaml"  # PyYAML (YAML 1.1) reads 1e5 as the string '1e5'
    f.write_text("material: {stiffness: 1e5}\nparticles: []\n")
    assert load_scene(f).stiffness == 1e5


def test_shipped_scenes_load():
    for name, n in [("default", 2560), ("seed_like", 10240), ("bounce", 1), ("dense_pile", 10648)]:
        assert load_scene(f"config/{name}.yaml").count == n
