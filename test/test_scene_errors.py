"""A bad scene gets one clear error naming the key path and the reason."""
import math
import re

import pytest

from impetus_ros.physics import SceneError, World, limits, load_scene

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
    (with_(world__dt=-1e-3), r"^world\.dt: must be >= 1e-07 s"),
    (with_(world__solver="pbd"), r"^world\.solver: must be one of"),
    (with_(world__gravity=[0, 0]), r"^world\.gravity: "),
    (with_(material__restitution=1.5), r"^material\.restitution: must be <= 1"),
    (with_(material__friction=math.nan), r"^material\.friction: must be finite"),
    ({"particles": [{"position": [0, 0, 1], "radius": -1}]}, r"^particles\[0\]\.radius: must be >= 1e-05 m, got -1"),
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


@pytest.mark.parametrize("text,value", [("1e5", 1e5), ("1E-3", 1e-3), (".5e2", 50.0), ("2.0e3", 2e3),
                                        ("1.e2", 100.0), ("+1e+5", 1e5), ("1_000.5", 1000.5)])
def test_yaml_floats_are_numbers_however_spelled(tmp_path, text, value):
    f = tmp_path / "s.yaml"  # PyYAML (YAML 1.1) alone reads 1e5, 2.0e3 and .5e2 as strings
    f.write_text(f"world: {{gravity: [0, 0, -.5e1]}}\nmaterial: {{stiffness: {text}}}\nparticles: []\n")
    scene = load_scene(f)
    assert scene.stiffness == value and scene.gravity[2] == -5.0


@pytest.mark.parametrize("text", ["'0.05'", "'1e5'", '"1e5"', "1e5x", "0.05 m"])
def test_a_string_is_never_a_number(tmp_path, text):
    f = tmp_path / "s.yaml"
    f.write_text(f"material: {{friction: {text}}}\nparticles: []\n")
    with pytest.raises(SceneError, match=r"s\.yaml: material\.friction: must be a number, got str"):
        load_scene(f)


def test_top_level_must_be_a_mapping(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("- particles: []\n")
    with pytest.raises(SceneError, match=r"^\S*s\.yaml: the top level must be a mapping, got list$"):
        load_scene(f)


# The scene accepts exactly what limits (and so World's setters and the node) accept: the bound
# itself, not the next float past it.
@pytest.mark.parametrize("path,rule", [
    ("world__dt", limits.DT), ("material__restitution", limits.RESTITUTION),
    ("material__friction", limits.FRICTION), ("material__stiffness", limits.STIFFNESS),
    ("material__density", limits.DENSITY), ("world__max_separation_speed", limits.MAX_SEPARATION_SPEED),
    ("particles__0__radius", limits.RADIUS), ("particles__0__mass", limits.MASS),
])
def test_scene_rules_are_the_limits_table(path, rule):
    key = path.replace("__0__", "[0].").replace("__", ".")
    massive = {"particles__0__mass": 1.0}  # a density-derived mass has a rule of its own
    for bad, words in [(math.nextafter(rule.hi, math.inf), f"must be <= {rule.hi:g}"),
                       (rule.lo if rule.lo_open else math.nextafter(rule.lo, -math.inf),
                        f"must be {'>' if rule.lo_open else '>='} {rule.lo:g}")]:
        with pytest.raises(SceneError, match="^" + re.escape(f"{key}: {words}")):
            load_scene(with_(**{**massive, path: bad}))
    good = [rule.hi] + ([] if rule.lo_open else [rule.lo])
    for value in good:
        assert load_scene(with_(**{**massive, path: value}))


def test_a_bad_value_is_quoted_briefly():
    big = [[[list(range(1000))] * 1000] * 1000]  # shared references, like YAML aliases: ~1e9 items
    with pytest.raises(SceneError) as exc:
        load_scene(with_(world__dt=big))
    assert str(exc.value).startswith("world.dt: must be a number, got list [[[[") and len(str(exc.value)) < 120


def test_with_particles_applies_the_scene_rules():
    base = load_scene({"particles": []})
    assert base.with_particles([[0, 0, 1], [0, 0, 2]], 0.05).count == 2
    with pytest.raises(SceneError, match=r"^particles\[1\]\.radius: must be >= 1e-05 m, got 0"):
        base.with_particles([[0, 0, 1], [0, 0, 2]], [0.05, 0.0])
    with pytest.raises(SceneError, match=r"^particles\[0\]\.position\[2\]: must be <= 10000 m"):
        base.with_particles([[0, 0, 1e39]], 0.05)
    with pytest.raises(SceneError, match=r"^particles\[0\]\.velocity: speed must be <= 10000 m/s"):
        base.with_particles([[0, 0, 1]], 0.05, velocity=[[6e3, 6e3, 6e3]])
    with pytest.raises(SceneError, match=r"^particles\[0\]\.mass: must be >= 1e-09 kg"):
        base.with_particles([[0, 0, 1]], 0.05, mass=1e-300)
    with pytest.raises(SceneError, match=r"^particles\[0\]: mass \(from material\.density"):
        base.with_particles([[0, 0, 1]], 1e-5)


def test_shipped_scenes_load():
    for name, n in [("default", 2560), ("seed_like", 10240), ("bounce", 1), ("dense_pile", 10648)]:
        assert load_scene(f"config/{name}.yaml").count == n


# Both loaders (libyaml's parser, and PyYAML's own where it was built without libyaml) read the
# same numbers and stop a hostile document the same way.
@pytest.mark.parametrize("loader", ["PyLoader", "CLoader"])
@pytest.mark.parametrize("text,outcome", [
    ("a: [1e5, .5e2, 2.0e3, '1e5', 3]", {"a": [1e5, 50.0, 2e3, "1e5", 3]}),
    ("a: " + "[" * 40 + "]" * 40, r"^nested deeper than 32 levels at line 1$"),
    ("\n".join(["l0: &l0 [a, a, a, a, a, a, a, a, a]"]
               + [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)]),
     r"^more than 250,000 YAML nodes by line 6 \(an alias counts every node it repeats\)$"),
    ("a: &a [0, *a]", r"^alias \*a at line 1 is used inside its own anchor"),
    ("a: \x07", r"^not valid YAML.*character"),
    ("a: 1\n---\nb: 2", r"^not valid YAML \(line 2, column 1\): expected a single document"),
    ("a: 2001-13-45", r"^not valid YAML: cannot read a value \(month must be in 1\.\.12\)$"),
])
def test_both_yaml_loaders_agree(loader, text, outcome):
    from impetus_ros.physics.scene import file as scene_file
    cls = getattr(scene_file, loader, None)
    if cls is None:
        pytest.skip("PyYAML without libyaml")
    if isinstance(outcome, dict):
        assert scene_file.load_yaml(text, cls) == outcome
    else:
        with pytest.raises(SceneError, match=outcome):
            scene_file.load_yaml(text, cls)


# A key given twice in one mapping is refused (PyYAML keeps the last silently), by its key path
# and line; keys merged in with << may be overridden, as YAML intends.
@pytest.mark.parametrize("loader", ["PyLoader", "CLoader"])
@pytest.mark.parametrize("text,outcome", [
    ("colliders:\n  - {name: c, name: d, position: [0, 0, 0]}\n",
     r"^colliders\[0\]\.name: duplicate key 'name' at line 2 \(first at line 2\)$"),
    ("world:\n  dt: 0.001\n  seed: 1\n  dt: 0.002\nparticles: []\n",
     r"^world\.dt: duplicate key 'dt' at line 4 \(first at line 2\)$"),
    ("particles: []\nworld: {}\nparticles: []\n",
     r"^particles: duplicate key 'particles' at line 3 \(first at line 1\)$"),
    ("a: {'b': 1, b: 2}", r"^a\.b: duplicate key 'b' at line 1"),
    ("a: {1: x, 0x1: y}", r"^a\.0x1: duplicate key 1 at line 1"),
    ("a:\n  - [0, {k: 1}]\n  - [1, {k: 1, k: 2}]\n", r"^a\[1\]\[1\]\.k: duplicate key 'k' at line 3"),
    ("base: &b {x: 1, y: 2}\nm: {<<: *b, x: 3}\n", {"base": {"x": 1, "y": 2}, "m": {"x": 3, "y": 2}}),
    ("m: {<<: &b {x: 1, x: 2}, y: 3}\n", r"duplicate key 'x' at line 1"),
    ("a: {b: 1, c: 2}\nd: {b: 1}\n", {"a": {"b": 1, "c": 2}, "d": {"b": 1}}),
])
def test_a_duplicate_key_is_refused(loader, text, outcome):
    from impetus_ros.physics.scene import file as scene_file
    cls = getattr(scene_file, loader, None)
    if cls is None:
        pytest.skip("PyYAML without libyaml")
    if isinstance(outcome, dict):
        assert scene_file.load_yaml(text, cls) == outcome
    else:
        with pytest.raises(SceneError, match=outcome):
            scene_file.load_yaml(text, cls)


def test_a_duplicate_key_in_a_scene_file_names_the_file(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("particles: []\ncolliders:\n"
                 "  - {name: c, name: d, shape: {sphere: {radius: 0.1}}, position: [0, 0, 0.2]}\n")
    with pytest.raises(SceneError, match=r"s\.yaml: colliders\[0\]\.name: duplicate key 'name' at line 3"):
        load_scene(f)


@pytest.mark.parametrize("loader", ["PyLoader", "CLoader"])
def test_every_shipped_scene_file_reads_with_unique_keys(loader):
    from pathlib import Path
    from impetus_ros.physics.scene import file as scene_file
    cls = getattr(scene_file, loader, None)
    if cls is None:
        pytest.skip("PyYAML without libyaml")
    repo = Path(__file__).resolve().parents[1]
    files = sorted(repo.glob("config/*.yaml")) + sorted(repo.glob("test/scenes/*.yaml"))
    assert len(files) >= 10
    for f in files:
        assert isinstance(scene_file.load_yaml(scene_file.read_text(f), cls), dict), f
