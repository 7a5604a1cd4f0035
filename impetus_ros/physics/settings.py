"""The settings a running world may change (dt, restitution, friction, gravity), checked together,
and the contact law's constants they imply (damping, bounce tables)."""
from __future__ import annotations

import numpy as np
import warp as wp

from . import limits
from .contact_law import (BOUNCE_TABLE_SIZE, bounce_table, damping_for_restitution,
                          hertz_damping_for_restitution, hertz_impact_stiffness, hertz_moduli)
from .kernel_args import arg_structs
from .material_table import ContactMaterial, columns, contact_materials, needs_table

# A sphere's tangential (and rolling) modes at a contact point are faster than its normal one by
# these factors on the stiffness: 1/m + r^2/I = 3.5/m (friction); EPSD's k_r = 2.25 mu_r^2 r^2 k
# on the sphere's own inertia I = 0.4 m r^2 (rolling resistance: a sphere on a wall, the fastest)
TANGENTIAL_MODE = 3.5
ROLLING_MODE = 2.25 / 0.4


class Settings:
    """Scene-wide contact material and step settings. The step kernel reads the bounce tables from
    ``bounce`` and, in a scene that needs one (material_table.needs_table), every contact's law from ``table``
    (fixed device arrays, so recorded launches keep them), the rest as scalars."""

    def __init__(self, scene, colliders, precision_np, device: str):
        self.scene = scene
        self.dt = float(scene.dt)
        self.gravity = np.array(scene.gravity, dtype=np.float64)
        self.restitution = scene.restitution
        self.friction = scene.friction
        self.stiffness = scene.stiffness
        self.contact_model = scene.contact_model
        self.kt_ratio = scene.tangential_stiffness_ratio
        self.rolling_friction = scene.rolling_friction
        self.youngs_modulus, self.poisson_ratio = scene.youngs_modulus, scene.poisson_ratio
        self.moduli = hertz_moduli(scene.youngs_modulus, scene.poisson_ratio)
        self.v_cap = scene.max_separation_speed
        self._np = precision_np
        self._zeta_for = None
        self._colliders = colliders
        # the hard core's bounce tables: the scene's restitution first, then one per collider with
        # its own, or one per entry of the material table
        own_e = [c.restitution for c in colliders.specs if np.isfinite(c.restitution)]
        scalar = wp.float64 if precision_np == np.float64 else wp.float32
        self.columns = 0
        self.table = None  # no table: the kernel's scalars say it all
        if needs_table(scene):
            self.columns = columns(scene, colliders.specs)
            self._struct = arg_structs("float64" if precision_np == np.float64 else "float32").material
            self.table = wp.zeros(self.columns * (1 + len(scene.materials)), dtype=self._struct, device=device)
            own_e = own_e + [None] * self.table.shape[0]
        self.bounce = wp.zeros((1 + len(own_e)) * BOUNCE_TABLE_SIZE, dtype=scalar, device=device)
        self.apply_materials()

    @property
    def hertz(self) -> bool:
        return self.contact_model == "hertz_mindlin"

    def damping_for(self, e: float) -> float:
        return hertz_damping_for_restitution(e) if self.hertz else damping_for_restitution(e)

    def zeta(self, restitution: float | None = None) -> float:
        """Damping ratio of the contact law for a restitution (the scene's by default)."""
        e = self.restitution if restitution is None else restitution
        if e != self.restitution:
            return self.damping_for(e)
        # damping_for_restitution bisects: cache it per restitution value (set_material changes it)
        if self._zeta_for != e:
            self._zeta_value, self._zeta_for = self.damping_for(e), e
        return self._zeta_value

    def apply_materials(self):
        """Bounce tables, damping and friction of every collider contact, from the scene's material
        and the colliders' own (at load and whenever restitution or friction change)."""
        tables, offset_of = [bounce_table(self.restitution)], {}
        e, zeta, mu, boff = [], [], [], []
        for c in self._colliders.specs:
            ec = float(c.restitution) if np.isfinite(c.restitution) else self.restitution
            if ec != self.restitution and ec not in offset_of:
                offset_of[ec] = len(tables) * BOUNCE_TABLE_SIZE
                tables.append(bounce_table(ec))
            e.append(ec)
            zeta.append(self.zeta(ec))
            mu.append(float(c.friction) if np.isfinite(c.friction) else -1.0)
            boff.append(offset_of.get(ec, 0))
        if self.table is not None:
            self._fill_table(tables, offset_of)
        flat = np.concatenate(tables)
        self.bounce[: len(flat)].assign(flat.astype(self._np))
        self._colliders.set_materials(np.array(e), np.array(zeta), np.array(mu), np.array(boff))

    def contact_materials(self, restitution: float | None = None) -> list[ContactMaterial]:
        """The material table's entries as the world runs now, or at this default restitution
        (material_table.py)."""
        e = self.restitution if restitution is None else restitution
        return contact_materials(self.scene, self._colliders.specs, e, self.friction)

    def _fill_table(self, tables: list, offset_of: dict):
        entries = self.contact_materials()
        rows = np.zeros(len(entries), dtype=self._struct.numpy_dtype())
        for i, cm in enumerate(entries):
            if cm.e != self.restitution and cm.e not in offset_of:
                offset_of[cm.e] = len(tables) * BOUNCE_TABLE_SIZE
                tables.append(bounce_table(cm.e))
            rows[i] = (self.zeta(cm.e), cm.e, cm.mu, cm.mu_roll, cm.k, cm.kt_ratio, cm.e_star, cm.g_star,
                       offset_of.get(cm.e, 0))
        self.table.assign(rows)

    def laws(self, restitution: float | None = None) -> list[ContactMaterial]:
        """Every kind of contact the scene has, now or at this default restitution: the table's
        entries, or the one material against a particle and against a wall."""
        if self.table is not None:
            return self.contact_materials(restitution)
        m = self.moduli
        e = self.restitution if restitution is None else restitution
        return [ContactMaterial(e, self.friction, self.rolling_friction, self.stiffness,
                                self.kt_ratio, m["e_wall" if wall else "e_pair"], m["g_wall" if wall else "g_pair"],
                                wall) for wall in (False, True)]

    def stiffest(self, law: ContactMaterial, m_eff: float, r_eff: float) -> float:
        """The stiffness whose linear oscillator is as fast as the fastest mode of a contact of
        this law, effective mass and radius (normal, tangential, rolling): what the stable step
        follows. Hertz's stiffness grows with the overlap: it is taken at the deepest overlap of
        an impact at max_separation_speed (faster impacts meet the hard core)."""
        if self.hertz:
            kn = hertz_impact_stiffness(law.e_star, r_eff, m_eff, self.v_cap)
            kt_ratio = 4.0 * law.g_star / law.e_star
        else:
            kn, kt_ratio = law.k, law.kt_ratio
        # A pair's tangential mass is half its normal one, like its normal mass: same factors.
        # Friction counts even while it is 0 (it may be turned on); linear's default 2/7 is 1.
        modes = [1.0, round(kt_ratio * TANGENTIAL_MODE, 12), ROLLING_MODE * law.mu_roll ** 2]
        return kn * max(modes)

    @staticmethod
    def checked(dt, restitution, friction, gravity, current: "Settings") -> tuple:
        """(dt, restitution, friction, gravity) with None meaning "as now"; ValueError with the
        reason for a value outside its limits."""
        new_dt = current.dt if dt is None else limits.DT.check(dt, "dt")
        e = current.restitution if restitution is None else limits.RESTITUTION.check(restitution, "restitution")
        mu = current.friction if friction is None else limits.FRICTION.check(friction, "friction")
        g = current.gravity
        if gravity is not None:
            g = np.asarray(gravity, dtype=np.float64).reshape(-1)
            if g.shape != (3,):
                raise ValueError(f"gravity must be 3 values, got {g.size}")
            for i, c in enumerate(g):
                limits.GRAVITY_COMPONENT.check(float(c), f"gravity[{i}]")
        return float(new_dt), float(e), float(mu), g

    def update(self, dt: float, restitution: float, friction: float, gravity: np.ndarray):
        changed = restitution != self.restitution or (self.table is not None and friction != self.friction)
        self.dt, self.restitution, self.friction, self.gravity = dt, restitution, friction, gravity.copy()
        if changed:
            self.apply_materials()

    def key(self, dt_sub: float) -> tuple:
        """What the step kernel's scalar arguments depend on (a recorded graph holds them)."""
        return (self.stiffness, self.zeta(), self.restitution, self.friction,
                tuple(self.gravity.tolist()), dt_sub, self.v_cap, self.contact_model, self.kt_ratio,
                self.rolling_friction)
