"""The ``material:``, ``materials:`` and ``material_pairs:`` keys of a scene file.

``material:`` is the default material; ``materials:`` names more, each a mapping of the same keys
(what one leaves out is the default material's); ``material_pairs:`` overrides the restitution,
friction and rolling friction of a contact between two of them. Particle items, bodies and
colliders pick one with ``material: NAME``. Imports no Warp.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Any

from .. import limits
from .readers import choice, fail, mapping, quote, ranged

# material.model: the linear spring-dashpot (k_n, k_t = ratio x k_n) or Hertz-Mindlin (from E and nu)
CONTACT_MODELS = ("linear", "hertz_mindlin")
# The material keys only one contact model reads: a key of the other model is refused
MODEL_KEYS = {"linear": ("stiffness", "tangential_stiffness_ratio"),
              "hertz_mindlin": ("youngs_modulus", "poisson_ratio")}
MATERIAL_KEYS = {"model", "restitution", "friction", "stiffness", "tangential_stiffness_ratio",
                 "youngs_modulus", "poisson_ratio", "rolling_friction", "density"}
PAIR_KEYS = ("restitution", "friction", "rolling_friction")
DEFAULT = "default"  # the name material_pairs give the default material
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}")
_RULES = {"restitution": limits.RESTITUTION, "friction": limits.FRICTION,
          "stiffness": limits.STIFFNESS, "density": limits.DENSITY,
          "tangential_stiffness_ratio": limits.TANGENTIAL_STIFFNESS_RATIO,
          "youngs_modulus": limits.YOUNGS_MODULUS, "poisson_ratio": limits.POISSON_RATIO,
          "rolling_friction": limits.ROLLING_FRICTION}
_DEFAULTS = {"model": "linear", "restitution": 0.5, "friction": 0.3, "stiffness": 1.0e5,
             "density": 1000.0, "tangential_stiffness_ratio": 2.0 / 7.0, "youngs_modulus": 5.0e7,
             "poisson_ratio": 0.3, "rolling_friction": 0.0}


@dataclass(frozen=True)
class Material:
    name: str
    model: str  # CONTACT_MODELS
    restitution: float
    friction: float
    rolling_friction: float  # EPSD coefficient; 0: none
    stiffness: float  # N/m (linear)
    tangential_stiffness_ratio: float  # k_t / k_n (linear)
    youngs_modulus: float  # Pa (hertz_mindlin)
    poisson_ratio: float
    density: float


@dataclass(frozen=True)
class PairRule:
    """material_pairs[]: what a contact between materials ``a`` and ``b`` (indices, a <= b) uses
    instead of the two materials' means; NaN where the rule says nothing."""
    a: int
    b: int
    restitution: float
    friction: float
    rolling_friction: float


def is_material_name(name: str) -> bool:
    """A name materials: may give (a body's inline friction makes one named by its key path)."""
    return bool(_NAME.fullmatch(name)) and name != DEFAULT


def parse_material(mat: Any, path: str, base: Material | None = None, name: str = DEFAULT) -> Material:
    """One material mapping; the keys it leaves out are ``base``'s (the built-in defaults for
    the default material). A key of the contact model not chosen is refused."""
    mat = mapping(mat if mat is not None else {}, path, MATERIAL_KEYS)
    start = dict(_DEFAULTS) if base is None else {k: getattr(base, k) for k in _DEFAULTS}
    model = choice(mat.get("model", start["model"]), f"{path}.model", CONTACT_MODELS)
    other = CONTACT_MODELS[1 - CONTACT_MODELS.index(model)]
    for key in MODEL_KEYS[other]:
        if key in mat:
            if model == "hertz_mindlin":
                which = f"{path}.model is" if "model" in mat or base is None else "its model is the default material's,"
                why = (f"{which} hertz_mindlin (its stiffness comes from youngs_modulus and "
                       "poisson_ratio): remove the key, or write model: linear")
            elif "model" in mat:
                why = f"{path}.model is linear: remove the key, or write model: hertz_mindlin"
            elif base is not None:
                why = "its model is the default material's, linear: add model: hertz_mindlin"
            else:
                why = f"{path}.model is not given and the default is linear: add model: hertz_mindlin"
            fail(f"{path}.{key}", f"is a {other} key, but {why}")
    values = {k: ranged(mat[k], f"{path}.{k}", rule) if k in mat else start[k] for k, rule in _RULES.items()}
    return Material(name=name, model=model, **values)


def parse_materials(raw: Any, default: Material) -> tuple[Material, ...]:
    """``materials:`` (a mapping of name to material) in file order. One contact model for the
    whole scene: a material of the other model is refused (its contacts would need another step)."""
    if raw is None:
        return ()
    if not isinstance(raw, dict):
        fail("materials", f"must be a mapping of names to materials, got {type(raw).__name__}")
    out = []
    for name, mat in raw.items():
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            fail("materials", f"a material name must be a word of letters, digits, _ or - "
                              f"(at most 64, not starting with a digit), got {quote(name)}")
        path = f"materials.{name}"
        if name == DEFAULT:
            fail(path, "'default' is the name of material: (the default material): pick another name")
        m = parse_material(mat, path, base=default, name=name)
        if m.model != default.model:
            fail(f"{path}.model", f"is {m.model}, but material.model is {default.model}: every "
                                  f"material of a scene uses one contact model")
        out.append(m)
    return tuple(out)


def material_index(ref: Any, path: str, materials: tuple[Material, ...]) -> int:
    """The index of a ``material: NAME`` reference (0: the default material, i + 1: materials[i])."""
    if not isinstance(ref, str):
        fail(path, f"must be the name of a material, got {quote(ref)}")
    if ref == DEFAULT:
        return 0
    for i, m in enumerate(materials):
        if m.name == ref:
            return i + 1
    known = ", ".join([DEFAULT] + [m.name for m in materials])
    fail(path, f"no material named {quote(ref)} (this scene has: {known})")


def derived(materials: list, base: int, friction: float, default: Material, path: str) -> int:
    """The index of material ``base`` with its friction replaced (a body's inline
    ``material: {friction: F}``), appending it to ``materials`` (the named ones) once."""
    start = default if base == 0 else materials[base - 1]
    if math.isnan(friction) or friction == start.friction:
        return base
    want = replace(start, name=path, friction=friction)
    for i, m in enumerate(materials):
        if replace(m, name=path) == want:
            return i + 1
    materials.append(want)
    return len(materials)


def parse_pairs(raw: Any, materials: tuple[Material, ...]) -> tuple[PairRule, ...]:
    """``material_pairs:``: a list of {materials: [A, B], restitution?, friction?, rolling_friction?}."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        fail("material_pairs", f"must be a list, got {type(raw).__name__}")
    rules, seen = [], {}
    for i, item in enumerate(raw):
        path = f"material_pairs[{i}]"
        item = mapping(item, path, {"materials", *PAIR_KEYS}, {"materials"})
        names = item["materials"]
        if not isinstance(names, list) or len(names) != 2:
            fail(f"{path}.materials", f"must be a list of two material names, got {quote(names)}")
        a, b = sorted(material_index(n, f"{path}.materials[{k}]", materials) for k, n in enumerate(names))
        if (a, b) in seen:
            fail(f"{path}.materials", f"the pair {names[0]}, {names[1]} is already given by "
                                      f"material_pairs[{seen[(a, b)]}]")
        seen[(a, b)] = i
        if not any(k in item for k in PAIR_KEYS):
            fail(path, f"says nothing about the pair: give one of {', '.join(PAIR_KEYS)}")
        values = {k: ranged(item[k], f"{path}.{k}", _RULES[k]) if k in item else math.nan for k in PAIR_KEYS}
        rules.append(PairRule(a, b, **values))
    return tuple(rules)
