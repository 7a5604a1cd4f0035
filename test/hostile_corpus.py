"""Hostile scene files: each case is a file impetus-sim must refuse with one line naming the key.

A case is (id, content, expected, rc). ``content`` is the file's text (written as UTF-8), its bytes,
or a function of the case directory that makes the file (or picks a path) and returns the
``--scene`` argument. ``expected`` is a regex the one stderr line must match: the key path, or
the file-level reason. Good scenes (rc 0) are controls: they keep the runner honest.
"""
from __future__ import annotations

import gzip
import os
import random
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SPHERE = "{position: [0, 0, 1], radius: 0.05}"


def scene(world="", material="", particle=SPHERE, extra="", particles=None):
    """A small valid scene on the CPU with one field replaced by raw YAML."""
    device = "" if world.lstrip().startswith("device:") else "device: cpu"  # a key given once
    w = ", ".join(x for x in (device, world) if x)
    body = f"[{particle}]" if particles is None else particles
    return f"world: {{{w}}}\nmaterial: {{{material}}}\nparticles: {body}\n{extra}"


def block(**fields):
    base = {"lower": "[0, 0, 0]", "upper": "[0.2, 0.2, 0.2]", "radius": "0.02"}
    base.update(fields)
    return "{block: {" + ", ".join(f"{k}: {v}" for k, v in base.items() if v is not None) + "}}"


def rand(**fields):
    base = {"count": "10", "lower": "[0, 0, 0]", "upper": "[0.2, 0.2, 0.2]", "radius": "0.02"}
    base.update(fields)
    return "{random: {" + ", ".join(f"{k}: {v}" for k, v in base.items() if v is not None) + "}}"


def laughs(levels, fan=9, leaf="lol"):
    """The 'billion laughs': each level a list of ``fan`` aliases of the previous one."""
    lines = [f"l0: &l0 [{', '.join([leaf] * fan)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * fan)}]" for i in range(1, levels)]
    return lines


def nested_laughs(level, fan=4):
    """Laughs defined inside one value: ``fan`` ** (level + 1) leaves, all under one key."""
    if level == 0:
        return "&x0 [" + ", ".join(["ha"] * fan) + "]"
    return f"&x{level} [{nested_laughs(level - 1, fan)}, " + ", ".join([f"*x{level - 1}"] * (fan - 1)) + "]"


# ---- file makers: the path itself is the hostile part -----------------------------------------

def _missing(d):
    return str(d / "missing.yaml")


def _directory(d):
    (d / "adir.yaml").mkdir()
    return str(d / "adir.yaml")


def _fifo(d):  # nobody ever writes to it: reading it blocks forever
    os.mkfifo(d / "pipe.yaml")
    return str(d / "pipe.yaml")


def _sparse(size):
    def make(d):
        p = d / "huge.yaml"
        with open(p, "wb") as f:
            f.truncate(size)
        return str(p)
    return make


def _symlink_to(target):
    def make(d):
        (d / "link.yaml").symlink_to(target)
        return str(d / "link.yaml")
    return make


def _mesh_body(obj_text, sphere_radius=0.01):
    """A scene of one mesh body whose OBJ file (beside it) holds ``obj_text``."""
    def make(d):
        (d / "m.obj").write_text(obj_text)
        (d / "s.yaml").write_text("world: {device: cpu}\n"
                                  f"bodies: [{{mesh: {{file: m.obj, sphere_radius: {sphere_radius}}}, position: [0, 0, 1]}}]\n")
        return "s.yaml"
    return make


def _mesh_path(make_mesh, where="body"):
    """A scene of one mesh body (or collider) whose file is what ``make_mesh(d)`` makes in the
    case directory and names: the file, not the scene, is the hostile part."""
    def make(d):
        file = make_mesh(d)
        item = (f"bodies: [{{mesh: {{file: '{file}', sphere_radius: 0.01}}, position: [0, 0, 1]}}]\n"
                if where == "body" else
                f"particles: []\ncolliders: [{{name: m, shape: {{mesh: {{file: '{file}'}}}}, position: [0, 0, 0]}}]\n")
        (d / "s.yaml").write_text("world: {device: cpu}\n" + item)
        return "s.yaml"
    return make


def _mesh_bytes(name, data):
    def make(d):
        (d / name).write_bytes(data)
        return name
    return make


def _mesh_directory(d):
    (d / "m.stl").mkdir()
    return "m.stl"


def _mesh_symlink_loop(d):
    (d / "a.stl").symlink_to(d / "b.stl")
    (d / "b.stl").symlink_to(d / "a.stl")
    return "a.stl"


def _cube_stl():
    """A binary STL of a 10 cm cube (84 + 12 x 50 bytes), written here: no trimesh import."""
    import struct
    corners = [(x, y, z) for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (-0.05, 0.05)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    triangles = [t for a, b, c, e in quads for t in ((a, b, c), (a, c, e))]
    return (bytes(80) + struct.pack("<I", len(triangles))
            + b"".join(struct.pack("<12fH", 0, 0, 0, *corners[a], *corners[b], *corners[c], 0)
                       for a, b, c in triangles))


_TETRAHEDRON = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n"
_rng = random.Random(8)
_GOOD = scene()

CASES = [
    # ---- the file itself: type, size, encoding -----------------------------------------------
    ("missing-file", _missing, r"missing\.yaml: cannot read scene file", 2),
    ("directory", _directory, r"adir\.yaml: .*directory", 2),
    ("dev-zero", lambda d: "/dev/zero", r"/dev/zero: .*not a regular file", 2),
    ("dev-null", lambda d: "/dev/null", r"/dev/null: .*not a regular file", 2),
    ("symlink-to-dev-zero", _symlink_to("/dev/zero"), r"link\.yaml: .*not a regular file", 2),
    ("fifo", _fifo, r"pipe\.yaml: .*not a regular file", 2),
    ("sparse-1GiB", _sparse(1 << 30), r"huge\.yaml: .*bytes, more than", 2),
    ("sparse-16MiB-plus-1", _sparse((16 << 20) + 1), r"huge\.yaml: .*bytes, more than", 2),
    ("utf16-le-bom", _GOOD.encode("utf-16"), r"UTF-16", 2),
    ("utf16-be-bom", b"\xfe\xff" + _GOOD.encode("utf-16-be"), r"UTF-16", 2),
    ("utf16-le-no-bom", _GOOD.encode("utf-16-le"), r"NUL byte", 2),
    ("utf32-bom", _GOOD.encode("utf-32"), r"UTF-16|UTF-32", 2),
    ("latin1-comment", ("# caf\xe9\n" + _GOOD).encode("latin-1"), r"not UTF-8 .*line 1", 2),
    ("latin1-value", scene(world="solver: d\xe9m").encode("latin-1"), r"not UTF-8 .*line 1", 2),
    ("random-binary", bytes(_rng.randrange(256) for _ in range(4096)), r"NUL byte|not UTF-8", 2),
    ("high-bytes", bytes(_rng.randrange(128, 256) for _ in range(4096)), r"not UTF-8", 2),
    ("elf-header", b"\x7fELF\x02\x01\x01\x00" + bytes(120), r"NUL byte", 2),
    ("gzip", gzip.compress(_GOOD.encode(), mtime=0), r"NUL byte|not UTF-8", 2),
    ("nul-mid-text", _GOOD.encode()[:20] + b"\x00" + _GOOD.encode()[20:], r"NUL byte", 2),
    ("truncated-utf8", (_GOOD + "# \xe9").encode()[:-1], r"not UTF-8", 2),
    ("utf8-surrogate", _GOOD.encode() + b"# \xed\xa0\x80\n", r"not UTF-8", 2),
    ("control-char", scene(world="solver: \x07dem"), r"not valid YAML", 2),
    ("empty", "", r"particles: required key is missing", 2),
    ("comments-only", "# nothing here\n# at all\n", r"particles: required key is missing", 2),
    ("15MiB-comment", "#" + "x" * (15 << 20) + "\n", r"particles: required key is missing", 2),
    ("15MiB-blank-lines", "\n" * (15 << 20), r"particles: required key is missing", 2),

    # ---- YAML syntax and tags ------------------------------------------------------------------
    ("unclosed-bracket", "world: [unclosed\n", r"not valid YAML \(line \d+", 2),
    ("tab-indent", "world:\n\tdt: 1\nparticles: []\n", r"not valid YAML", 2),
    ("bad-indent", "world:\n  dt: 1\n dt: 2\nparticles: []\n", r"not valid YAML", 2),
    ("duplicate-anchor", "world: {dt: &a 0.001, seed: &a 1}\nparticles: []\n", r"not valid YAML", 2),
    ("duplicate-key", "particles: []\ncolliders:\n  - {name: c, name: d, shape: {sphere: {radius: 0.1}}, position: [0, 0, 1]}\n",
     r"s\.yaml: colliders\[0\]\.name: duplicate key 'name' at line 3", 2),
    ("undefined-alias", "world: {dt: *nowhere}\nparticles: []\n", r"not valid YAML", 2),
    ("two-documents", _GOOD + "---\n" + _GOOD, r"not valid YAML", 2),
    ("python-tag", "!!python/object/apply:os.system ['echo pwned']\n", r"not valid YAML", 2),
    ("bad-binary", scene(world="dt: !!binary 'abc'"), r"not valid YAML .*base64", 2),
    ("float-tag-on-text", scene(world="dt: !!float abc"), r"not valid YAML|world\.dt", 2),
    ("bad-timestamp", scene(world="dt: 2001-13-45"), r"not valid YAML|world\.dt", 2),
    ("int-5000-digits", scene(world="seed: " + "9" * 5000), r"not valid YAML|world\.seed", 2),
    ("int-4000-digits", scene(particle=rand(count="9" * 4000)), r"particles\[0\]\.random\.count: must be <=", 2),
    ("long-dt-string", scene(world="dt: " + "x" * (1 << 20)), r"world\.dt: must be a number", 2),
    ("long-key", "? " + "k" * (1 << 20) + "\n: 1\n" + _GOOD, r"s\.yaml: 'k+\.\.\.k+': unknown key", 2),
    ("long-simple-key", "k" * (1 << 20) + ": 1\n" + _GOOD, r"not valid YAML", 2),
    ("unhashable-key", "? [a, b]\n: 1\nparticles: []\n", r"not valid YAML", 2),
    ("set-as-gravity", scene(world="gravity: !!set {a, b, c}"), r"world\.gravity: must be a list of 3", 2),
    ("long-tag", scene(world="dt: !<tag:" + "t" * 10000 + "> 1"), r"not valid YAML", 2),
    ("float-1M-digits", scene(world="dt: 1." + "0" * (1 << 20) + "1"), r"world\.dt: must be <= 0\.1", 2),
    ("hex-int-dt", scene(world="dt: 0x10"), r"world\.dt: must be <= 0\.1", 2),
    ("sexagesimal-dt", scene(world="dt: 1:30"), r"world\.dt: must be <= 0\.1", 2),

    # ---- alias bombs and size ------------------------------------------------------------------
    ("laughs-unknown-key", "\n".join(laughs(9)) + "\nparticles: []\n", r"YAML nodes", 2),
    ("laughs-as-particles", "\n".join(laughs(9, leaf="0")).replace("l8: ", "particles: ") + "\n",
     r"YAML nodes", 2),
    ("laughs-under-budget-as-dt", scene(world="dt: " + nested_laughs(7)), r"world\.dt: must be a number, got list", 2),
    ("laughs-under-budget-top-key", "\n".join(laughs(5)) + "\nparticles: []\n", r"l0: unknown key", 2),
    ("recursive-list", "world: {gravity: &g [0, 0, *g]}\nparticles: []\n", r"alias \*\w at line 1 is used inside its own anchor", 2),
    ("recursive-merge", "world: &w {<<: *w}\nparticles: []\n", r"alias \*\w at line 1 is used inside its own anchor", 2),
    ("20-aliases-of-1M-block-ok-keys",
     "particles: [&b " + block(upper="[4.82, 4.82, 4.82]", radius="0.01", spacing="0.02") + ", "
     + ", ".join(["*b"] * 19) + "]\n", r"particles: 27\d,\d{3},\d{3} particles .*more than 268,435,456", 2),
    ("flat-list-1M", "a: [" + "0, " * 1_000_000 + "]\nparticles: []\n", r"YAML nodes", 2),
    ("flat-particles-1M", "particles: [" + "0, " * 1_000_000 + "]\n", r"YAML nodes", 2),
    ("mapping-600k-keys", "\n".join(f"k{i}: 0" for i in range(600_000)) + "\n", r"YAML nodes", 2),
    ("merge-chain", "\n".join(["a0: &a0 {x: 1}"] + [f"a{i}: &a{i} {{<<: *a{i - 1}, y{i}: 1}}"
                                                          for i in range(1, 2000)]) + "\n",
     r"YAML nodes", 2),
    ("fanout-gravity-only", scene(world="gravity: [&x [" + ", ".join(["0.5"] * 5000) + "], *x, *x]"),
     r"world\.gravity\[0\]: must be a number", 2),

    # ---- nesting -------------------------------------------------------------------------------
    ("flow-100k-deep", "a: " + "[" * 100_000 + "]" * 100_000 + "\n", r"nested|nesting", 2),
    ("dash-50k-deep", "- " * 50_000 + "x\n", r"nested|nesting", 2),
    ("mapping-10k-deep", "a: " + "{a: " * 10_000 + "1" + "}" * 10_000 + "\n", r"nested|nesting", 2),
    ("block-mapping-200-deep", "".join(" " * i + "a:\n" for i in range(200)) + " " * 200 + "b: 1\n",
     r"nested|nesting", 2),
    ("gravity-40-deep", scene(world="gravity: " + "[" * 40 + "]" * 40), r"nested|nesting", 2),
    ("gravity-25-deep", scene(world="gravity: " + "[" * 25 + "]" * 25), r"world\.gravity: must be a list", 2),

    # ---- structure and types -------------------------------------------------------------------
    ("top-list", "- world: {}\n- particles: []\n", r"the top level must be a mapping, got list", 2),
    ("top-string", "hello\n", r"the top level must be a mapping, got str", 2),
    ("top-int", "42\n", r"the top level must be a mapping, got int", 2),
    ("particles-null", "particles:\n", r"particles: must be a list", 2),
    ("particles-mapping", "particles: {a: 1}\n", r"particles: must be a list", 2),
    ("particle-list", "particles: [[1, 2, 3]]\n", r"particles\[0\]: must be a mapping", 2),
    ("particle-int", "particles: [5]\n", r"particles\[0\]: must be a mapping", 2),
    ("block-and-random", scene(particle="{block: {}, random: {}}"), r"particles\[0\]\.random: unknown key", 2),
    ("world-list", "world: [1, 2]\nparticles: []\n", r"world: must be a mapping", 2),
    ("material-string", "material: x\nparticles: []\n", r"material: must be a mapping", 2),
    ("planes-mapping", scene(extra="planes: {a: 1}"), r"planes: must be a list", 2),
    ("plane-list", scene(extra="planes: [[0, 0, 1]]"), r"planes\[0\]: must be a mapping", 2),
    ("control-sphere-list", scene(extra="control_sphere: [1]"), r"control_sphere: must be a mapping", 2),
    ("collisions-int", scene(extra="collisions: 5"), r"collisions: must be a mapping", 2),
    ("collisions-particles-int", scene(extra="collisions: {particles: 5}"), r"collisions\.particles: must be true or false", 2),
    ("unknown-top-key", scene(extra="colour: red"), r"colour: unknown key", 2),
    ("int-top-key", scene(extra="1: 2"), r"1: unknown key", 2),
    ("null-top-key", scene(extra="~: 2"), r"unknown key", 2),
    ("solver-int", scene(world="solver: 5"), r"world\.solver: must be one of", 2),
    ("device-gpu9", scene(world="device: gpu9"), r"world\.device: must be", 2),
    ("device-huge-index", scene(world="device: 'cuda:" + "9" * 5000 + "'"), r"world\.device: must be", 2),
    ("grid-list", scene(world="grid: [sorted]"), r"world\.grid: must be one of", 2),
    ("precision-float16", scene(world="precision: float16"), r"world\.precision: must be one of", 2),
    ("unknown-world-key", scene(world="colour: red"), r"world\.colour: unknown key", 2),

    # ---- world numbers -------------------------------------------------------------------------
    ("dt-1e300", scene(world="dt: 1e300"), r"world\.dt: must be <= 0\.1 s, got 1e\+300", 2),
    ("dt-negative", scene(world="dt: -1"), r"world\.dt: must be >= 1e-07 s", 2),
    ("dt-zero", scene(world="dt: 0"), r"world\.dt: must be >= 1e-07 s", 2),
    ("dt-denormal", scene(world="dt: 1e-310"), r"world\.dt: must be >= 1e-07 s", 2),
    ("dt-nan", scene(world="dt: .nan"), r"world\.dt: must be finite", 2),
    ("dt-inf", scene(world="dt: .inf"), r"world\.dt: must be finite", 2),
    ("dt-quoted-exponent", scene(world="dt: '1e-4'"), r"world\.dt: must be a number, got str", 2),
    ("dt-quoted-decimal", scene(world="dt: '0.05'"), r"world\.dt: must be a number, got str", 2),
    ("dt-bool", scene(world="dt: true"), r"world\.dt: must be a number, got bool", 2),
    ("dt-list", scene(world="dt: [1e-4]"), r"world\.dt: must be a number, got list", 2),
    ("dt-null", scene(world="dt: null"), r"world\.dt: must be a number", 2),
    ("gravity-1e300", scene(world="gravity: [0, 0, 1e300]"), r"world\.gravity\[2\]: must be <= 1000", 2),
    ("gravity-minus-1e4", scene(world="gravity: [0, 0, -1e4]"), r"world\.gravity\[2\]: must be >= -1000", 2),
    ("gravity-two", scene(world="gravity: [0, 0]"), r"world\.gravity: must be a list of 3", 2),
    ("gravity-string", scene(world="gravity: down"), r"world\.gravity: must be a list of 3", 2),
    ("gravity-nan", scene(world="gravity: [0, 0, .nan]"), r"world\.gravity\[2\]: must be finite", 2),
    ("gravity-scalar", scene(world="gravity: 9.81"), r"world\.gravity: must be a list of 3", 2),
    ("substeps-zero", scene(world="substeps: 0"), r"world\.substeps: must be >= 1", 2),
    ("substeps-1e6", scene(world="substeps: 1000000"), r"world\.substeps: must be <= 10000", 2),
    ("substeps-1e30", scene(world="substeps: " + "1" + "0" * 30), r"world\.substeps: must be <= 10000", 2),
    ("substeps-word", scene(world="substeps: many"), r"world\.substeps: must be 'auto' or an integer", 2),
    ("substeps-float", scene(world="substeps: 2.5"), r"world\.substeps: must be 'auto' or an integer", 2),
    ("seed-negative", scene(world="seed: -1"), r"world\.seed: must be >= 0", 2),
    ("seed-2-32", scene(world="seed: 4294967296"), r"world\.seed: must be <= 4294967295", 2),
    ("seed-1e100", scene(world="seed: 1" + "0" * 100), r"world\.seed: must be <= 4294967295", 2),
    ("seed-float", scene(world="seed: 1.5"), r"world\.seed: must be an integer", 2),
    ("max-sep-zero", scene(world="max_separation_speed: 0"), r"world\.max_separation_speed: must be > 0", 2),
    ("max-sep-1e300", scene(world="max_separation_speed: 1e300"), r"world\.max_separation_speed: must be <= 1000", 2),
    ("max-sep-word", scene(world="max_separation_speed: fast"), r"world\.max_separation_speed: must be a number", 2),

    # ---- slots grid ----------------------------------------------------------------------------
    ("slots-dims-1e5", scene(world="neighbours: slots, slots_grid: {dims: 100000}"), r"world\.slots_grid: .*more than", 2),
    ("slots-dims-1e12", scene(world="neighbours: slots, slots_grid: {dims: [1, 1, 1000000000000]}"),
     r"world\.slots_grid: .*more than", 2),
    ("slots-dims-two", scene(world="slots_grid: {dims: [64, 64]}"), r"world\.slots_grid\.dims: must be", 2),
    ("slots-dims-zero", scene(world="slots_grid: {dims: 0}"), r"world\.slots_grid\.dims\[0\]: must be >= 1", 2),
    ("slots-dims-word", scene(world="slots_grid: {dims: big}"), r"world\.slots_grid\.dims: must be", 2),
    ("slots-per-cell-1e9", scene(world="slots_grid: {slots_per_cell: 1000000000}"), r"world\.slots_grid: .*more than", 2),
    ("slots-per-cell-zero", scene(world="slots_grid: {slots_per_cell: 0}"), r"world\.slots_grid\.slots_per_cell: must be >= 1", 2),
    ("slots-cell-zero", scene(world="slots_grid: {cell_size: 0}"), r"world\.slots_grid\.cell_size: must be > 0", 2),
    ("slots-cell-1e300", scene(world="slots_grid: {cell_size: 1e300}"), r"world\.slots_grid\.cell_size: must be <=", 2),
    ("slots-lower-1e39", scene(world="slots_grid: {lower: [1e39, 0, 0]}"), r"world\.slots_grid\.lower\[0\]: must be <=", 2),
    ("slots-list", scene(world="slots_grid: [1]"), r"world\.slots_grid: must be a mapping", 2),
    ("slots-cell-below-diameter",
     scene(world="neighbours: slots, slots_grid: {cell_size: 0.001}",
           particles=f"[{SPHERE}, {{position: [0.5, 0, 1], radius: 0.05}}]"),
     r"world\.slots_grid\.cell_size: must be >= the largest diameter", 2),

    # ---- material ------------------------------------------------------------------------------
    ("restitution-1.5", scene(material="restitution: 1.5"), r"material\.restitution: must be <= 1", 2),
    ("restitution-negative", scene(material="restitution: -0.1"), r"material\.restitution: must be >= 0", 2),
    ("friction-1e300", scene(material="friction: 1e300"), r"material\.friction: must be <= 10", 2),
    ("friction-11", scene(material="friction: 11"), r"material\.friction: must be <= 10", 2),
    ("friction-negative", scene(material="friction: -1"), r"material\.friction: must be >= 0", 2),
    ("stiffness-1e300", scene(material="stiffness: 1e300"), r"material\.stiffness: must be <= 1e\+10", 2),
    ("stiffness-zero", scene(material="stiffness: 0"), r"material\.stiffness: must be > 0", 2),
    ("stiffness-negative", scene(material="stiffness: -5"), r"material\.stiffness: must be > 0", 2),
    ("density-zero", scene(material="density: 0"), r"material\.density: must be > 0", 2),
    ("density-1e300", scene(material="density: 1e300"), r"material\.density: must be <= 100000", 2),
    ("density-1e-300", scene(material="density: 1e-300"), r"particles\[0\]: mass .* must be >= 1e-09 kg", 2),
    ("restitution-quoted", scene(material="restitution: '0.5'"), r"material\.restitution: must be a number", 2),
    ("unknown-material-key", scene(material="colour: red"), r"material\.colour: unknown key", 2),

    # ---- single spheres ------------------------------------------------------------------------
    ("radius-1e-300", scene(particle="{position: [0, 0, 1], radius: 1e-300}"),
     r"particles\[0\]\.radius: must be >= 1e-05 m, got 1e-300", 2),
    ("radius-zero", scene(particle="{position: [0, 0, 1], radius: 0}"), r"particles\[0\]\.radius: must be >= 1e-05", 2),
    ("radius-negative", scene(particle="{position: [0, 0, 1], radius: -1}"), r"particles\[0\]\.radius: must be >= 1e-05", 2),
    ("radius-1e300", scene(particle="{position: [0, 0, 1], radius: 1e300}"), r"particles\[0\]\.radius: must be <= 1000", 2),
    ("radius-word", scene(particle="{position: [0, 0, 1], radius: big}"), r"particles\[0\]\.radius: must be a number", 2),
    ("radius-missing", scene(particle="{position: [0, 0, 1]}"), r"particles\[0\]\.radius: required key is missing", 2),
    ("position-missing", scene(particle="{radius: 0.05}"), r"particles\[0\]\.position: required key is missing", 2),
    ("position-1e39", scene(particle="{position: [1e39, 0, 0], radius: 0.05}"), r"particles\[0\]\.position\[0\]: must be <= 10000", 2),
    ("position-two", scene(particle="{position: [0, 0], radius: 0.05}"), r"particles\[0\]\.position: must be a list of 3", 2),
    ("position-nan", scene(particle="{position: [.nan, 0, 1], radius: 0.05}"), r"particles\[0\]\.position\[0\]: must be finite", 2),
    ("position-word", scene(particle="{position: here, radius: 0.05}"), r"particles\[0\]\.position: must be a list of 3", 2),
    ("velocity-1e300", scene(particle="{position: [0, 0, 1], radius: 0.05, velocity: [1e300, 0, 0]}"),
     r"particles\[0\]\.velocity: speed must be <= 10000", 2),
    ("velocity-norm", scene(particle="{position: [0, 0, 1], radius: 0.05, velocity: [6000, 6000, 6000]}"),
     r"particles\[0\]\.velocity: speed must be <= 10000 m/s, got 10392", 2),
    ("velocity-inf", scene(particle="{position: [0, 0, 1], radius: 0.05, velocity: [.inf, 0, 0]}"),
     r"particles\[0\]\.velocity\[0\]: must be finite", 2),
    ("angular-1e7", scene(particle="{position: [0, 0, 1], radius: 0.05, angular_velocity: [1e7, 0, 0]}"),
     r"particles\[0\]\.angular_velocity: angular speed must be <= 1e\+06", 2),
    ("orientation-zero", scene(particle="{position: [0, 0, 1], radius: 0.05, orientation: [0, 0, 0, 0]}"),
     r"particles\[0\]\.orientation: must be a non-zero quaternion", 2),
    ("orientation-three", scene(particle="{position: [0, 0, 1], radius: 0.05, orientation: [0, 0, 1]}"),
     r"particles\[0\]\.orientation: must be a list of 4", 2),
    ("mass-1e-300", scene(particle="{position: [0, 0, 1], radius: 0.05, mass: 1e-300}"),
     r"particles\[0\]\.mass: must be >= 1e-09 kg, got 1e-300", 2),
    ("mass-zero", scene(particle="{position: [0, 0, 1], radius: 0.05, mass: 0}"), r"particles\[0\]\.mass: must be >= 1e-09", 2),
    ("mass-1e300", scene(particle="{position: [0, 0, 1], radius: 0.05, mass: 1e300}"), r"particles\[0\]\.mass: must be <= 1e\+09", 2),
    ("mass-negative", scene(particle="{position: [0, 0, 1], radius: 0.05, mass: -1}"), r"particles\[0\]\.mass: must be >= 1e-09", 2),
    ("sphere-unknown-key", scene(particle="{position: [0, 0, 1], radius: 0.05, colour: red}"),
     r"particles\[0\]\.colour: unknown key", 2),
    ("second-sphere-bad", scene(particles=f"[{SPHERE}, {{position: [1, 0, 1], radius: 1e-300}}]"),
     r"particles\[1\]\.radius: must be >= 1e-05", 2),
    ("tiny-radius-derived-mass", scene(particle="{position: [0, 0, 1], radius: 1e-5}"),
     r"particles\[0\]: mass .*from material\.density.* must be >= 1e-09 kg", 2),

    # ---- block generators ----------------------------------------------------------------------
    ("spacing-1e-300", scene(particle=block(spacing="1e-300")), r"particles\[0\]\.block\.spacing: must be >= 1e-05", 2),
    ("spacing-zero", scene(particle=block(spacing="0")), r"particles\[0\]\.block\.spacing: must be >= 1e-05", 2),
    ("spacing-negative", scene(particle=block(spacing="-1")), r"particles\[0\]\.block\.spacing: must be >= 1e-05", 2),
    ("block-1e27", scene(particle=block(lower="[-1e4, -1e4, -1e4]", upper="[1e4, 1e4, 1e4]", radius="1e-5",
                                        spacing="1e-5", mass="1e-3")),
     r"particles\[0\]\.block: .* particles, more than 268,435,456", 2),
    ("block-1e12", scene(particle=block(lower="[-10, -10, -10]", upper="[10, 10, 10]", radius="0.001")),
     r"particles\[0\]\.block: .* particles, more than 268,435,456", 2),
    ("block-10M-memory", scene(particle=block(upper="[2.16, 2.16, 2.16]", radius="0.005", spacing="0.01"),
                               extra="collisions: {particles: false}"),
     r"particles\[0\]\.block: 10,077,696 particles need .* GiB, more than the .* available", 2),
    ("jitter-2", scene(particle=block(jitter="2")), r"particles\[0\]\.block\.jitter: must be <= 1", 2),
    ("jitter-negative", scene(particle=block(jitter="-1")), r"particles\[0\]\.block\.jitter: must be >= 0", 2),
    ("jitter-1e300", scene(particle=block(jitter="1e300")), r"particles\[0\]\.block\.jitter: must be <= 1", 2),
    ("block-upside-down", scene(particle=block(upper="[0.2, 0.2, -1]")), r"particles\[0\]\.block\.upper\[2\]: must be >= lower", 2),
    ("block-lower-two", scene(particle=block(lower="[0, 0]")), r"particles\[0\]\.block\.lower: must be a list of 3", 2),
    ("block-radius-missing", scene(particle=block(radius=None)), r"particles\[0\]\.block\.radius: required key is missing", 2),
    ("block-mass-1e-300", scene(particle=block(mass="1e-300")), r"particles\[0\]\.block\.mass: must be >= 1e-09", 2),
    ("block-velocity-1e300", scene(particle=block(velocity="[1e300, 0, 0]")), r"particles\[0\]\.block\.velocity: speed", 2),
    ("block-unknown-count", scene(particle=block(count="5")), r"particles\[0\]\.block\.count: unknown key", 2),
    ("block-lower-1e39", scene(particle=block(lower="[-1e39, 0, 0]")), r"particles\[0\]\.block\.lower\[0\]: must be >= -10000", 2),
    ("block-list", scene(particle="{block: [1, 2]}"), r"particles\[0\]\.block: must be a mapping", 2),

    # ---- random generators ---------------------------------------------------------------------
    ("count-float", scene(particle=rand(count="1e12")), r"particles\[0\]\.random\.count: must be an integer", 2),
    ("count-1e12", scene(particle=rand(count="1000000000000")), r"particles\[0\]\.random\.count: must be <= 268435456", 2),
    ("count-negative", scene(particle=rand(count="-1")), r"particles\[0\]\.random\.count: must be >= 0", 2),
    ("count-word", scene(particle=rand(count="many")), r"particles\[0\]\.random\.count: must be an integer", 2),
    ("count-10M-memory", scene(particle=rand(count="10000000"), extra="collisions: {particles: false}"),
     r"particles\[0\]\.random\.count: 10,000,000 particles need .* GiB, more than the .* available", 2),
    ("random-upside-down", scene(particle=rand(lower="[1, 0, 0]", upper="[0, 1, 1]")),
     r"particles\[0\]\.random\.upper\[0\]: must be >= lower", 2),
    ("random-radius-zero", scene(particle=rand(radius="0")), r"particles\[0\]\.random\.radius: must be >= 1e-05", 2),
    ("random-upper-1e39", scene(particle=rand(upper="[1e39, 1, 1]")), r"particles\[0\]\.random\.upper\[0\]: must be <= 10000", 2),
    ("random-count-missing", scene(particle=rand(count=None)), r"particles\[0\]\.random\.count: required key is missing", 2),
    ("two-randoms-over-max", scene(particles=f"[{rand(count='150000000')}, {rand(count='150000000')}]"),
     r"particles: 300,000,000 particles in all, more than 268,435,456", 2),

    # ---- mesh bodies: one line, no warning beside it ---------------------------------------------
    ("mesh-body-doubled-triangle", _mesh_body("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n"),
     r"bodies\[0\]\.mesh\.file: .*m\.obj encloses no volume", 2),
    ("mesh-body-nan-vertex", _mesh_body(_TETRAHEDRON.replace("v 0 0.1 0", "v nan 0.1 0")),
     r"bodies\[0\]\.mesh\.file: .*m\.obj: vertex 2 is not finite", 2),
    ("mesh-body-sphere-wider", _mesh_body(_TETRAHEDRON, 0.2), r"bodies\[0\]\.mesh\.sphere_radius: 0\.2 m is larger than the shape", 2),
    ("mesh-body-directory", _mesh_path(_mesh_directory), r"bodies\[0\]\.mesh\.file: .*m\.stl is a directory", 2),
    ("mesh-collider-dev-null", _mesh_path(lambda d: "/dev/null", "collider"),
     r"colliders\[0\]\.shape\.mesh\.file: /dev/null is not a regular file", 2),
    ("mesh-body-symlink-loop", _mesh_path(_mesh_symlink_loop), r"bodies\[0\]\.mesh\.file: .*a\.stl is a symlink loop", 2),
    ("mesh-body-truncated-stl", _mesh_path(_mesh_bytes("m.stl", _cube_stl()[:654])),
     r"bodies\[0\]\.mesh\.file: .*m\.stl is not a valid STL: a truncated binary STL, 654 bytes where the 12 "
     r"triangles its header counts need 684", 2),
    ("mesh-collider-garbage-stl", _mesh_path(_mesh_bytes("m.stl", bytes(range(256)) * 2), "collider"),
     r"colliders\[0\]\.shape\.mesh\.file: .*m\.stl is not an STL", 2),
    ("mesh-body-dangling-obj-index", _mesh_path(_mesh_bytes("m.obj", _TETRAHEDRON.replace("f 3 1 4", "f 3 1 7").encode())),
     r"bodies\[0\]\.mesh\.file: .*m\.obj: face 4 \(line 8\) refers to vertex 7; the file has 4 vertices", 2),
    ("bodies-random-no-extent", "world: {device: cpu}\nbodies: [{box: {size: [0.1, 0.1, 0.1], sphere_radius: 0.01}, "
     "count: 3, random: {lower: [0, 0, 1], upper: [0, 0, 1]}}]\n", r"bodies\[0\]\.random: lower == upper", 2),

    # ---- planes --------------------------------------------------------------------------------
    ("plane-zero-normal", scene(extra="planes: [{normal: [0, 0, 0]}]"), r"planes\[0\]\.normal: must not be zero-length", 2),
    ("plane-normal-missing", scene(extra="planes: [{offset: 1}]"), r"planes\[0\]\.normal: required key is missing", 2),
    ("plane-normal-four", scene(extra="planes: [{normal: [0, 0, 1, 0]}]"), r"planes\[0\]\.normal: must be a list of 3", 2),
    ("plane-offset-1e39", scene(extra="planes: [{normal: [0, 0, 1], offset: 1e39}]"), r"planes\[0\]\.offset: must be <= 10000", 2),
    ("plane-offset-word", scene(extra="planes: [{normal: [0, 0, 1], offset: x}]"), r"planes\[0\]\.offset: must be a number", 2),
    ("plane-tiny-normal-offset", scene(extra="planes: [{normal: [1e-300, 0, 0], offset: 1}]"),
     r"planes\[0\]\.offset: offset/\|normal\| must be <= 10000", 2),
    ("plane-normal-inf", scene(extra="planes: [{normal: [.inf, 0, 0]}]"), r"planes\[0\]\.normal\[0\]: must be finite", 2),
    ("plane-unknown-key", scene(extra="planes: [{normal: [0, 0, 1], colour: red}]"), r"planes\[0\]\.colour: unknown key", 2),

    # ---- control sphere ------------------------------------------------------------------------
    ("ball-radius-zero", scene(extra="control_sphere: {position: [0, 0, 1], radius: 0}"), r"control_sphere\.radius: must be >= 1e-05", 2),
    ("ball-radius-1e-300", scene(extra="control_sphere: {position: [0, 0, 1], radius: 1e-300}"), r"control_sphere\.radius: must be >= 1e-05", 2),
    ("ball-position-1e39", scene(extra="control_sphere: {position: [1e39, 0, 0], radius: 0.1}"),
     r"control_sphere\.position\[0\]: must be <= 10000", 2),
    ("ball-velocity-1e300", scene(extra="control_sphere: {position: [0, 0, 1], radius: 0.1, velocity: [1e300, 0, 0]}"),
     r"control_sphere\.velocity: speed must be <= 10000", 2),
    ("ball-unknown-key", scene(extra="control_sphere: {position: [0, 0, 1], radius: 0.1, mass: 1}"), r"control_sphere\.mass: unknown key", 2),
    ("ball-position-missing", scene(extra="control_sphere: {radius: 0.1}"), r"control_sphere\.position: required key is missing", 2),

    # ---- accepted one by one, refused by the physics of the whole ------------------------------
    ("substeps-beyond-cap", scene(world="dt: 0.1", material="stiffness: 1e10",
                                  particle="{position: [0, 0, 1], radius: 0.05, mass: 1e-9}"),
     r"world\.dt: .* needs .* substeps", 2),
    ("explicit-substeps-unstable", scene(world="dt: 0.1, substeps: 1"), r"world\.dt: dt/substeps .* exceeds the stable limit", 2),
    ("all-extremes-at-once", scene(world="dt: 1e300, gravity: [0, 0, 1e300]", material="stiffness: 1e300",
                                   particle="{position: [1e39, 0, 0], radius: 1e-300, mass: 1e-300}"),
     r"world\.gravity\[2\]: must be <= 1000", 2),
]

# Scenes that must run (exit 0): if the runner or the limits were wrong, these would fail. They
# share one kernel variant (dem, planes, no pairs, no friction) so a cold kernel cache compiles once.
_CONTROL_TAIL = "material: {friction: 0.0}\nplanes: [{normal: [0, 0, 1], offset: 0.0}]\ncollisions: {particles: false}\n"
GOOD = [
    ("bounce-config", lambda d: str(REPO / "config" / "bounce.yaml")),
    ("unquoted-exponents", "world: {dt: 1E-4, device: cpu}\n"
     "particles: [{position: [0, 0, 1], radius: .5e-1, mass: 1e-1}]\n" + _CONTROL_TAIL.replace("0.0}\nplanes", "0.0, stiffness: 1e5}\nplanes")),
    ("utf8-bom", "\ufeffworld: {device: cpu}\nparticles: [{position: [0, 0, 1], radius: 0.05}]\n" + _CONTROL_TAIL),
    ("anchors-and-aliases", "world: {device: cpu}\nparticles:\n  - {position: [0, 0, 1], radius: &r 0.05}\n"
     "  - {position: [0.5, 0, 1], radius: *r}\n" + _CONTROL_TAIL),
    ("extreme-but-legal", "world: {device: cpu, dt: 0.01, gravity: [0, 0, -1000]}\n"
     "particles: [{position: [10000, -10000, 1], radius: 1e-4, mass: 1e-6, velocity: [0, 0, -9999]},\n"
     "            {position: [0, 0, 1], radius: 1000, mass: 1e9, orientation: [1e300, 1e300, 0, 0]}]\n"
     "material: {friction: 0.0, stiffness: 1e3}\n"
     "planes: [{normal: [1e-300, 0, 1e-300], offset: 0}, {normal: [0, 1e300, 1e300]}]\n"
     "collisions: {particles: false}\n"),
    ("generators", "world: {device: cpu, seed: 4294967295}\n"
     "particles:\n  - block: {lower: [0, 0, 0], upper: [0.2, 0.2, 0.2], radius: 0.02, spacing: 0.01, jitter: 1}\n"
     "  - random: {count: 10, lower: [0, 0, 1], upper: [1, 1, 2], radius: 0.02}\n" + _CONTROL_TAIL),
]
