"""Every contact's material in a scene with more than one: a table whose row is the particle's
material and whose column is what it touches (another particle's material, the planes, each
collider), so the step looks a contact's law up with one read.

How two materials combine, where material_pairs says nothing:
- restitution, friction and rolling friction: the mean of the two;
- hertz_mindlin: E* and G* of the two bodies in series, 1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b
  and 1/G* = 2 (2 - nu_a)(1 + nu_a)/E_a + the same of b (Mindlin; as LIGGGHTS and DEM-Engine);
- linear: the two springs in series, each body half the contact: k = 2 k_a k_b / (k_a + k_b),
  and k_t likewise (one material gives its own k and k_t back).
A plane, and a collider that names no material, is rigid and takes the particle's material (E* =
E/(1 - nu^2), k as the particle's) with the collider's own restitution, friction and rolling
friction where it gives them. A collider's own rolling friction needs the table (the one-material
step reads mu_r as a scalar).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .scene import Scene

# Fields of one table entry, besides its damping ratio and bounce table (settings.py adds those)
FIELDS = ("e", "mu", "mu_roll", "k", "kt_ratio", "e_star", "g_star")


@dataclass(frozen=True)
class ContactMaterial:
    """The law of one kind of contact."""
    e: float  # restitution
    mu: float  # sliding friction
    mu_roll: float  # rolling friction (EPSD)
    k: float  # linear: normal stiffness (N/m)
    kt_ratio: float  # linear: k_t / k_n
    e_star: float  # hertz_mindlin: effective Young's and shear moduli
    g_star: float
    wall: bool  # the other side does not move in response (a plane, a collider)


def _compliance(m) -> tuple[float, float]:
    """(1/E*, 1/G*) contributions of one elastic body of material m."""
    E, nu = m.youngs_modulus, m.poisson_ratio
    return (1.0 - nu * nu) / E, 2.0 * (2.0 - nu) * (1.0 + nu) / E


def _series(a: float, b: float) -> float:
    return 2.0 * a * b / (a + b)


def combine(a, b, rule=None) -> ContactMaterial:
    """Material a against material b (scene Material objects); ``b`` None: a rigid wall."""
    ca = _compliance(a)
    if b is None:
        e, mu, mu_r = a.restitution, a.friction, a.rolling_friction
        k, kt_ratio = a.stiffness, a.tangential_stiffness_ratio
        e_star, g_star = 1.0 / ca[0], 1.0 / ca[1]
    else:
        cb = _compliance(b)
        e = 0.5 * (a.restitution + b.restitution)
        mu = 0.5 * (a.friction + b.friction)
        mu_r = 0.5 * (a.rolling_friction + b.rolling_friction)
        k = _series(a.stiffness, b.stiffness)
        kt_ratio = _series(a.tangential_stiffness_ratio * a.stiffness,
                           b.tangential_stiffness_ratio * b.stiffness) / k
        e_star, g_star = 1.0 / (ca[0] + cb[0]), 1.0 / (ca[1] + cb[1])
    if rule is not None:
        e = e if math.isnan(rule.restitution) else rule.restitution
        mu = mu if math.isnan(rule.friction) else rule.friction
        mu_r = mu_r if math.isnan(rule.rolling_friction) else rule.rolling_friction
    return ContactMaterial(e, mu, mu_r, k, kt_ratio, e_star, g_star, wall=b is None)


def contact_materials(scene: Scene, colliders, restitution: float, friction: float) -> list[ContactMaterial]:
    """The table, row-major: row a (particle material a), columns materials 0..M-1, then the
    planes (column M), then each collider. ``restitution`` and ``friction`` are the default
    material's as the world runs now (the node may change them)."""
    mats = [scene.material(i) for i in range(1 + len(scene.materials))]
    mats[0] = replace(mats[0], restitution=restitution, friction=friction)
    rules = {(r.a, r.b): r for r in scene.material_pairs}
    out = []
    for a, ma in enumerate(mats):
        for b, mb in enumerate(mats):
            out.append(combine(ma, mb, rules.get((min(a, b), max(a, b)))))
        out.append(combine(ma, None))
        for c in colliders:
            if c.material >= 0:
                cm = combine(ma, mats[c.material], rules.get((min(a, c.material), max(a, c.material))))
            else:
                cm = combine(ma, None)
            if math.isfinite(c.restitution):
                cm = replace(cm, e=float(c.restitution))
            if math.isfinite(c.friction):
                cm = replace(cm, mu=float(c.friction))
            if math.isfinite(c.rolling_friction):
                cm = replace(cm, mu_roll=float(c.rolling_friction))
            out.append(replace(cm, wall=True))
    return out


def rolling_resistance(scene: Scene) -> bool:
    """Whether any contact of the scene resists rolling (a material's, a pair's or a collider's
    coefficient)."""
    return (scene.rolling_friction > 0 or any(m.rolling_friction > 0 for m in scene.materials)
            or any(r.rolling_friction > 0 for r in scene.material_pairs)  # NaN: the pair says nothing
            or any(c.rolling_friction > 0 for c in scene.colliders))


def needs_table(scene: Scene) -> bool:
    """Whether contacts look their law up in a table: more than one material, a pair rule, or a
    collider whose own rolling friction differs from the grains' (under the dem solver: the
    impulse solver has no rolling law)."""
    return bool(scene.materials or scene.material_pairs
                or (scene.solver == "dem" and any(math.isfinite(c.rolling_friction)
                                                  and c.rolling_friction != scene.rolling_friction
                                                  for c in scene.colliders)))


def columns(scene: Scene, colliders) -> int:
    """Entries in one row of the table."""
    return 1 + len(scene.materials) + 1 + len(colliders)
