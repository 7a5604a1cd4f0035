"""The ``colliders:`` list of a scene file: shaped bodies that particles and rigid bodies collide
with but that never move in response, validated into ColliderSpec.

Each item has a name (its pose topic is ``colliders/<name>/pose``), one shape in its own frame
(``sphere``, ``box``, ``capsule``, ``cylinder``, the last two along local z, or a triangle
``mesh`` read from a file), a pose, a mode (``static``: fixed; ``kinematic``: posed from outside)
and optionally its own restitution and friction. Errors name the key path and the reason, as
everywhere in a scene file. Imports no Warp (trimesh only when a mesh is read).

The scene's ``control_sphere:`` is read here too and becomes an ordinary collider: a kinematic
sphere named ``control_sphere``, first in the list, so nothing downstream treats it apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import limits
from .mesh_file import MeshError, read_mesh
from .materials import material_index
from .readers import (choice, fail, file_name, frozen, mapping, quaternion, quote, ranged, topic_name, vector,
                      velocity)

KINDS = ("sphere", "box", "capsule", "cylinder", "mesh")
MODES = ("static", "kinematic")


@dataclass(frozen=True, eq=False)  # eq=False: arrays inside; specs compare (and hash) by identity
class ColliderSpec:
    name: str
    kind: str  # "sphere" | "box" | "capsule" | "cylinder" | "mesh"
    # sphere {"radius"}; box {"size": (3,) full edge lengths}; capsule {"radius", "length"} (length:
    # of the straight part between the cap centres, along local z); cylinder {"radius", "length"}
    # (full length along local z); mesh {"file": absolute path str, "scale": float}
    params: dict
    position: np.ndarray  # (3,) of the shape's origin, world frame
    orientation: np.ndarray  # (4,) unit quaternion x y z w
    mode: str  # "static" | "kinematic"
    restitution: float  # NaN: the scene's material.restitution
    friction: float  # NaN: the scene's material.friction
    vertices: np.ndarray | None = None  # mesh: (V, 3) float64 in the collider frame, scaled
    triangles: np.ndarray | None = None  # mesh: (T, 3) int32; closed meshes wound outward
    closed: bool = True  # mesh: has an inside (watertight, every part wound one way around a volume); analytic: True
    velocity: np.ndarray = field(default_factory=lambda: frozen(np.zeros(3)))  # (3,) initial, world frame
    # its named material (scene.materials index, 0 the default); -1: none, a rigid surface that
    # takes the touching particle's material (with the restitution, friction and rolling friction
    # given inline)
    material: int = -1
    rolling_friction: float = math.nan  # NaN: the touching particle's mu_r


_ITEM = {"name", "shape", "position", "orientation", "mode", "material"}
_SHAPES = {  # allowed keys, required keys
    "sphere": ({"radius"}, {"radius"}),
    "box": ({"size"}, {"size"}),
    "capsule": ({"radius", "length"}, {"radius", "length"}),
    "cylinder": ({"radius", "length"}, {"radius", "length"}),
    "mesh": ({"file", "scale"}, {"file"}),
}
_IDENTITY = [0.0, 0.0, 0.0, 1.0]
CONTROL_SPHERE = "control_sphere"  # the collider the control_sphere: key becomes, and its key


def parse_control_sphere(b: Any, path: str = CONTROL_SPHERE) -> dict | None:
    """The ``control_sphere:`` key as {"position": (3,), "velocity": (3,), "radius": float}, or
    None when the scene has none."""
    if b is None:
        return None
    b = mapping(b, path, {"position", "radius", "velocity"}, {"position", "radius"})
    return {"position": vector(b["position"], f"{path}.position", limits.COORDINATE),
            "velocity": velocity(b.get("velocity", [0, 0, 0]), f"{path}.velocity"),
            "radius": ranged(b["radius"], f"{path}.radius", limits.RADIUS)}


def control_sphere_collider(ball: dict) -> ColliderSpec:
    """The control sphere as a collider: kinematic, posed from outside, in the scene's material."""
    return ColliderSpec(name=CONTROL_SPHERE, kind="sphere", params={"radius": ball["radius"]},
                        position=frozen(ball["position"]), orientation=frozen(_IDENTITY), mode="kinematic",
                        restitution=math.nan, friction=math.nan, velocity=frozen(ball["velocity"]))


def parse_colliders(items: Any, path: str, base_dir: Path, *,
                    control_sphere: dict | None = None, materials: tuple = ()) -> tuple[ColliderSpec, ...]:
    """The scene's colliders: its ``control_sphere`` (from parse_control_sphere) first if it has
    one, then the ``colliders:`` list in file order (empty when absent or empty).

    ``base_dir`` is the directory relative mesh files are found in, ``materials`` the scene's
    named materials (``material: NAME``). No listed collider may take the control sphere's name
    while the scene has one.
    """
    out, seen = [], {}
    if control_sphere is not None:
        out.append(control_sphere_collider(control_sphere))
        seen[CONTROL_SPHERE] = f"the scene's {CONTROL_SPHERE}:"
    if items is None:
        return tuple(out)
    if not isinstance(items, list):
        fail(path, f"must be a list, got {type(items).__name__}")
    if len(items) > limits.MAX_COLLIDERS:  # the listed ones: the control sphere comes on top
        fail(path, f"{len(items):,} colliders, more than {limits.MAX_COLLIDERS}")
    for i, item in enumerate(items):
        spec = _collider(item, f"{path}[{i}]", Path(base_dir), seen, materials)
        seen[spec.name] = f"{path}[{i}]"
        out.append(spec)
    return tuple(out)


def _collider(item: Any, path: str, base_dir: Path, seen: dict[str, str], materials: tuple) -> ColliderSpec:
    item = mapping(item, path, _ITEM, {"name", "shape", "position"})
    name = topic_name(item["name"], f"{path}.name", seen, "the topic colliders/<name>/pose")
    kind, params, mesh = _shape(item["shape"], f"{path}.shape", base_dir)
    position = vector(item["position"], f"{path}.position", limits.COORDINATE)
    orientation = quaternion(item.get("orientation", _IDENTITY), f"{path}.orientation")
    mode = choice(item.get("mode", "static"), f"{path}.mode", MODES)
    material, restitution, friction, rolling = _material(item.get("material"), f"{path}.material", materials)
    vertices, triangles, closed = mesh if mesh else (None, None, True)
    return ColliderSpec(name, kind, params, frozen(position), frozen(orientation), mode,
                        restitution, friction, vertices, triangles, closed, material=material,
                        rolling_friction=rolling)


def _shape(g: Any, path: str, base_dir: Path):
    """(kind, params, mesh or None): exactly one shape key, its parameters checked."""
    if not isinstance(g, dict):
        fail(path, f"must be a mapping with one of {', '.join(KINDS)}, got {type(g).__name__}")
    kinds = [k for k in KINDS if k in g]
    mapping(g, path, set(KINDS))
    if len(kinds) != 1:
        fail(path, f"needs exactly one shape ({', '.join(KINDS)}), got {', '.join(kinds) if kinds else 'none'}")
    kind = kinds[0]
    kpath = f"{path}.{kind}"
    allowed, required = _SHAPES[kind]
    p = mapping(g[kind], kpath, allowed, required)
    if kind == "sphere":
        return kind, {"radius": ranged(p["radius"], f"{kpath}.radius", limits.RADIUS)}, None
    if kind == "box":
        return kind, {"size": frozen(vector(p["size"], f"{kpath}.size", limits.COLLIDER_SIZE))}, None
    if kind in ("capsule", "cylinder"):
        return kind, {"radius": ranged(p["radius"], f"{kpath}.radius", limits.RADIUS),
                      "length": ranged(p["length"], f"{kpath}.length", limits.COLLIDER_SIZE)}, None
    file = file_name(p["file"], f"{kpath}.file")
    scale = ranged(p.get("scale", 1.0), f"{kpath}.scale", limits.MESH_SCALE)
    resolved = (base_dir / file).expanduser().absolute()
    return kind, {"file": str(resolved), "scale": scale}, load_collider_mesh(resolved, scale, kpath)


def load_collider_mesh(file: Path, scale: float, path: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """(vertices (V, 3) float64 scaled, triangles (T, 3) int32, closed) of the mesh in ``file``.

    Open meshes are accepted (they act as two-sided surfaces); a closed one has an inside, so its
    triangles are wound outward, part by part (a face or a part the file winds inward is turned).
    A watertight mesh without an inside (one-sided, or a closed part holding no volume, such as a
    triangle and its reverse) is open. Refusals name ``path.file`` (or ``path.scale``) and the reason.
    """
    try:
        mesh = read_mesh(file, scale)
    except MeshError as exc:
        fail(f"{path}.{exc.key}", exc.reason)
    return frozen(mesh.vertices), frozen(mesh.faces, np.int32), mesh.closed


def _material(mat: Any, path: str, materials: tuple) -> tuple[int, float, float, float]:
    """(material index or -1, restitution, friction, rolling friction; NaN: not given) of a
    collider's ``material:``: a name of the scene's materials, or an inline {restitution?,
    friction?, rolling_friction?} over the touching particle's material."""
    if mat is None:
        return -1, math.nan, math.nan, math.nan
    if isinstance(mat, str):
        return material_index(mat, path, materials), math.nan, math.nan, math.nan
    if not isinstance(mat, dict):
        fail(path, f"must be a material's name or a mapping of restitution, friction and rolling_friction, "
                   f"got {quote(mat)}")
    mat = mapping(mat, path, {"restitution", "friction", "rolling_friction"})
    restitution = (ranged(mat["restitution"], f"{path}.restitution", limits.RESTITUTION)
                   if "restitution" in mat else math.nan)
    friction = ranged(mat["friction"], f"{path}.friction", limits.FRICTION) if "friction" in mat else math.nan
    rolling = (ranged(mat["rolling_friction"], f"{path}.rolling_friction", limits.ROLLING_FRICTION)
               if "rolling_friction" in mat else math.nan)
    return -1, restitution, friction, rolling
