"""Contact laws: the force (dem) or impulse (impulse solver) one contact puts on a particle, for a
pair of particles and for a body that does not respond (a plane, a collider).

dem: the normal law is linear (a spring of stiffness k) or Hertz's (4/3 E* sqrt(R*) delta^3/2),
each with a dashpot whose ratio gives the material's restitution exactly (contact_law.py) and a
clamp that never lets it pull. Friction is a tangential spring kept in the contact's history
(Cundall-Strack, Mindlin's stiffness 8 G* sqrt(R* delta) for hertz_mindlin, ratio * k for linear),
rolling resistance a rotational one (EPSD); both live in history.py.

Contact normals point from the other body towards particle i. Both sides of a pair compute the
same contact from the same start-of-step state, so the force i<-j is exactly minus j<-i.
"""

import functools
from types import SimpleNamespace

import warp as wp

from ..contact_law import BOUNCE_TABLE_SIZE
from ..kernel_args import arg_structs, scalar_type
from .flags import COUNT_MASK, DEEP, HELD, RELEASE_BIT, RELEASE_END
from .history import make_history_funcs
from .seed import impulse_normal

# dem: overlaps never grow past this fraction of the smaller radius (see contact_response).
HARD_CORE_FRACTION = 0.5
# dem: an overlap this far past the hard core was not made by an impact (the hard core stops
# those at delta_max): the particle is released at the speed cap (see contact_response).
DEEP_FRACTION = 1.25
# EPSD rolling dashpot, as a fraction of the rolling spring's critical damping (Ai et al. 2011)
ROLLING_DAMPING = 0.3
# EPSD rolling stiffness k_r = ROLLING_STIFFNESS * mu_r^2 R*^2 k_n (Ai et al. 2011, eq. 17)
ROLLING_STIFFNESS = 2.25


@functools.lru_cache(maxsize=None)
def make_contact_funcs(precision: str, dem: bool, friction: bool, materials: bool,
                       hertz: bool = False, rolling: bool = False, uniform: bool = False):
    """The contact functions of one solver (dem or impulse), with or without friction, rolling
    resistance and a material table (material_table.needs_table), with the linear
    or the Hertz normal law (what is off is not compiled); ``uniform``: every particle's radius
    and masses are the law's ``grain`` (model.ParticleConstants.uniform_row)."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    DEM, FRICTION, MATERIALS, UNIFORM = dem, friction, materials, uniform
    HERTZ = dem and hertz
    ROLLING = dem and rolling
    HISTORY = dem and (friction or rolling)
    zero = scalar(0.0)
    one = scalar(1.0)
    HARD_CORE = scalar(HARD_CORE_FRACTION)
    structs = arg_structs(precision)
    ParticleArgs, ContactLaw, Particle = structs.particles, structs.law, structs.particle
    HistoryArgs, Material = structs.history, structs.material
    history_slot, tangential_force, rolling_moment = make_history_funcs(precision)[:3]
    no_spring = make_history_funcs(precision)[5]

    @wp.struct
    class Touch:
        """One contact as particle i sees it."""
        n: vec3  # from the other body towards i
        delta: scalar  # overlap
        delta_max: scalar  # the hard core
        vrel: vec3  # i's centre relative to the other's
        vcp: vec3  # i's contact point relative to the other's
        w_rel: vec3  # i's angular velocity relative to the other's
        m_eff: scalar
        mt_eff: scalar  # tangential effective mass at the contact point
        r_eff: scalar  # R*
        i_roll: scalar  # the rolling inertia (EPSD)
        key: int  # the partner, for the history

    @wp.func
    def coincident_normal(i: int, j: int):
        # Centres on top of each other have no direction: pick one from the pair's indices, the
        # same for both (with opposite signs), so the push is finite and momentum-conserving.
        lo = wp.min(i, j)
        hi = wp.max(i, j)
        state = wp.rand_init(lo * 7919 + 17, hi)
        d = wp.sample_unit_sphere_surface(state)
        s = scalar(1.0)
        if i < j:
            s = scalar(-1.0)
        return vec3(scalar(d[0]), scalar(d[1]), scalar(d[2])) * s

    @wp.func
    def normal_stiffness(c: Touch, mat: Material, contact_radius: scalar):
        """(secant, tangent) stiffness of the normal law at this overlap: F_el = secant * delta,
        the dashpot and the substeps follow the tangent. ``contact_radius``: sqrt(R* delta), the
        Hertz contact's (unused by the linear law)."""
        if wp.static(HERTZ):
            secant = scalar(4.0 / 3.0) * mat.e_star * contact_radius
            return secant, scalar(1.5) * secant
        return mat.k, mat.k

    @wp.func
    def material(law: ContactLaw, zeta: scalar, e: scalar, mu: scalar, boff: int, e_star: scalar,
                 g_star: scalar):
        """The scene's one material (no table), with this contact's damping, restitution,
        friction, bounce table and moduli."""
        m = Material()
        m.zeta = zeta
        m.e = e
        m.mu = mu
        m.mu_roll = law.mu_roll
        m.k = law.k
        m.kt_ratio = law.kt_ratio
        m.e_star = e_star
        m.g_star = g_star
        m.boff = boff
        return m

    @wp.func
    def contact_response(c: Touch, mat: Material, share: scalar, releasing: int, law: ContactLaw,
                         h: HistoryArgs, i: int, used: int, entry: int, held: int, kept_spring: vec3,
                         kept_roll: vec3):
        """Force (dem) or velocity impulse per unit mass-share (impulse) on i: (normal part,
        tangential part, rolling moment, flags, used history slots). ``entry``: the partner's
        list entry (its history is there; bit ``entry`` of ``held``: it touched last step, and
        ``kept_spring``, ``kept_roll`` are what that entry holds), -1: the history is keyed.
        Parts act on i, in force
        units for dem and impulse units (N s) for impulse; flags (dem) tell the caller about the
        overlap: DEEP (past what any impact can make: it must be released at the speed cap) and
        HELD (the spring alone still stores more than v_cap's energy)."""
        n = c.n
        delta = c.delta
        m_eff = c.m_eff
        dt = law.dt
        v_cap = law.v_cap
        vn = wp.dot(c.vrel, n)  # > 0: separating
        fn = zero
        flags = int(0)
        contact_radius = zero
        if wp.static(HERTZ):
            contact_radius = wp.sqrt(c.r_eff * delta)
        kn, sn = normal_stiffness(c, mat, contact_radius)
        if wp.static(DEM):
            fn = kn * delta - scalar(2.0) * mat.zeta * wp.sqrt(sn * m_eff) * vn
            # speed^2 the spring would give back undamped (Hertz: 2/5 of F delta, not 1/2)
            stored = kn * delta * delta / m_eff
            if wp.static(HERTZ):
                stored = scalar(0.8) * stored
            if releasing != 0:
                # An overlap no approach explains (an initial overlap, a crushed pile): push
                # apart no faster than v_cap, and never let it grow. Both limits are split over
                # the contacts the particle had last step, so many overlaps together do not push
                # at many times v_cap. The release ends once the spring holds less than
                # RELEASE_END * v_cap of speed, so what it gives back after adds under 1%.
                fn = wp.min(fn, (v_cap - vn) * m_eff / (dt * share))
                target = wp.min((delta - c.delta_max) / dt, v_cap)
                fn = wp.max(fn, (target - vn) * m_eff / (dt * share))
            else:
                # A hard core for impacts too fast for the spring: if this step would carry the
                # overlap past delta_max, bounce off it now, at the speed after which the spring
                # and dashpot let the contact go at e times the speed it came in with
                # (contact_law.bounce_table: exact for the clamped linear law, tabulated in
                # t = a / (a + omega d)), so restitution holds at any impact speed. Hertz's
                # spring is far stiffer at the hard core than where impacts turn: e a there.
                vn_next = vn + fn * dt / (m_eff * share)
                if delta - vn_next * dt > c.delta_max and vn < zero:
                    a = -vn
                    u = mat.e * a
                    if wp.static(not HERTZ):
                        wd = wp.sqrt(stored)
                        # the table of this contact's restitution starts at boff
                        pos = a / (a + wd) * scalar(BOUNCE_TABLE_SIZE - 1)
                        kb = wp.min(int(pos), BOUNCE_TABLE_SIZE - 2)
                        fr = pos - scalar(kb)
                        u = (law.bounce[mat.boff + kb] * (one - fr)
                             + law.bounce[mat.boff + kb + 1] * fr) * (a + wd)
                    fn = wp.max(fn, (u - vn) * m_eff / (dt * share))
            fn = wp.max(fn, zero)  # never pull
            if stored > scalar(RELEASE_END * RELEASE_END) * v_cap * v_cap:
                flags = flags | HELD
        else:  # the seed's impulse solver (seed.py)
            fn, flags = impulse_normal(vn, delta, m_eff, share, mat.e, dt, v_cap, law.v_rest)
        if delta > scalar(DEEP_FRACTION) * c.delta_max:
            flags = flags | DEEP
        if releasing == 0:
            flags = flags & DEEP  # HELD only counts for a contact that is being released
        ft = vec3(zero, zero, zero)
        mr = vec3(zero, zero, zero)
        if wp.static(HISTORY):
            listed = entry >= 0
            slot = entry
            found = False
            if listed:
                found = ((held >> entry) & 1) != 0
            else:
                slot, found, used = history_slot(h, i, c.key, used)
            if wp.static(FRICTION):
                vt = c.vcp - n * wp.dot(c.vcp, n)
                kt = mat.kt_ratio * mat.k
                if wp.static(HERTZ):
                    kt = scalar(8.0) * mat.g_star * contact_radius
                # the normal law's damping ratio, of the contact point's own tangential mode
                # (its mass counts the rotation: 2/7 m for a sphere on a wall)
                ct = scalar(2.0) * mat.zeta * wp.sqrt(kt * c.mt_eff)
                ft = tangential_force(h, i, slot, found, listed, kept_spring, n, vt, kt, ct,
                                      mat.mu * fn, dt)
            else:
                no_spring(h, i, slot, listed)
            if wp.static(ROLLING):
                kr = scalar(ROLLING_STIFFNESS) * mat.mu_roll * mat.mu_roll * c.r_eff * c.r_eff * sn
                cr = scalar(2.0 * ROLLING_DAMPING) * wp.sqrt(c.i_roll * kr)
                mr = rolling_moment(h, i, slot, found, listed, kept_roll, n, c.w_rel, kr, cr,
                                    mat.mu_roll * c.r_eff * fn, dt)
        elif wp.static(FRICTION and not DEM):
            vt = c.vcp - n * wp.dot(c.vcp, n)
            s = wp.length(vt)
            if s > scalar(1.0e-12):
                # Coulomb limit, or exactly what stops the slip this step (stick) if smaller.
                stop = s * c.mt_eff / share
                ft = vt * (-wp.min(mat.mu * fn, stop) / s)
        return n * fn, ft, mr, flags, used

    @wp.func
    def rolling_inertia(inv_mass: scalar, inv_inertia: scalar, r: scalar):
        """A sphere's inertia about its contact point, I + m r^2 (EPSD's I_r of one side)."""
        return one / inv_inertia + r * r / inv_mass

    @wp.func
    def grain_radius(src: ParticleArgs, law: ContactLaw, j: int):
        """Particle j's radius. Where every particle has the same radius and masses
        (``uniform``), they come with the launch's arguments and no neighbour reads its row."""
        if wp.static(UNIFORM):
            return law.grain[0]
        return src.radius[j]

    @wp.func
    def grain_masses(src: ParticleArgs, law: ContactLaw, j: int):
        """(inverse mass, inverse inertia, tangential inverse mass) of particle j."""
        if wp.static(UNIFORM):
            return law.grain[1], law.grain[2], law.grain[3]
        return src.inv_mass[j], src.inv_inertia[j], src.inv_mass_t[j]

    @wp.func
    def pair_contact(me: Particle, j: int, src: ParticleArgs, law: ContactLaw, h: HistoryArgs,
                     used: int, entry: int, kept_spring: vec3, kept_roll: vec3):
        """Contact of particle ``me`` with particle j: (force or impulse, torque, overlap, flags,
        used history slots), in the scene's material or (with a material table) the pair's;
        ``entry``: j's entry in me's neighbour list (-1: not from the list), ``kept_*``: the
        history held there (contact_response)."""
        i = me.i
        xi = me.x
        ri = me.r
        d = xi - src.x[j]
        dist = wp.length(d)
        rj = grain_radius(src, law, j)
        delta = ri + rj - dist
        fz = vec3(zero, zero, zero)
        if delta <= zero:
            return fz, fz, delta, int(0), used
        c = Touch()
        if dist > scalar(1.0e-9) * (ri + rj):
            c.n = d / dist
        else:  # (a branch, not a select: the random normal's work is then done only here)
            c.n = coincident_normal(i, j)
        n = c.n
        jm, ji, jm_t = grain_masses(src, law, j)
        vj = src.v[j]
        if wp.static(not DEM):
            vj = vj + law.gravity * law.dt
        c.vrel = me.v - vj
        # Friction acts at the middle of the overlap: the same point seen from both sides, so
        # the torques on i and j are about one point and angular momentum is kept.
        ai = ri - scalar(0.5) * delta
        wj = src.w[j]
        c.vcp = c.vrel + wp.cross(me.w, n * (-ai)) - wp.cross(wj, n * (rj - scalar(0.5) * delta))
        c.w_rel = me.w - wj
        c.delta = delta
        c.delta_max = HARD_CORE * wp.min(ri, rj)
        c.m_eff = one / (me.inv_mass + jm)
        c.mt_eff = one / (me.inv_mass_t + jm_t)
        c.r_eff = ri * rj / (ri + rj)
        c.key = j
        if wp.static(ROLLING):
            c.i_roll = one / (one / me.roll_inertia + one / rolling_inertia(jm, ji, rj))
        nci = src.ncontact[i]
        ncj = src.ncontact[j]
        share = scalar(wp.max(wp.max(nci & COUNT_MASK, ncj & COUNT_MASK), 1))
        releasing = int(0)  # both sides see the same: momentum is conserved
        if ((nci | ncj) & RELEASE_BIT) != 0:
            releasing = int(1)
        if wp.static(MATERIALS):
            mat = law.table[me.row + src.material[j]]
        else:
            mat = material(law, law.zeta, law.e, law.mu, 0, law.e_pair, law.g_pair)
        fn, ft, mr, flags, used = contact_response(c, mat, share, releasing, law, h, i, used, entry, me.held,
                                                   kept_spring, kept_roll)
        return fn + ft, wp.cross(n * (-ai), ft) + mr, delta, flags, used

    @wp.func
    def fixed_body_contact(me: Particle, n: vec3, delta: scalar, vrel: vec3, w_body: vec3,
                           law: ContactLaw, mat: Material, key: int, h: HistoryArgs, used: int):
        """Contact with a body that does not move in response (a plane, a collider): (force or
        impulse, torque, flags, used history slots) on the particle. ``vrel``: relative to the
        body's surface; ``w_body``: the body's angular velocity; ``key``: its history key."""
        ri = me.r
        c = Touch()
        c.n = n
        c.delta = delta
        c.delta_max = HARD_CORE * ri
        c.vrel = vrel
        c.vcp = vrel + wp.cross(me.w, n * (-ri))
        c.w_rel = me.w - w_body
        c.m_eff = one / me.inv_mass
        c.mt_eff = one / me.inv_mass_t
        c.r_eff = ri
        c.key = key
        if wp.static(ROLLING):
            c.i_roll = me.roll_inertia
        fn, ft, mr, flags, used = contact_response(c, mat, me.share, me.releasing, law, h, me.i, used, -1, 0,
                                                   vec3(zero, zero, zero), vec3(zero, zero, zero))
        return fn + ft, wp.cross(n * (-ri), ft) + mr, flags, used

    return SimpleNamespace(pair_contact=pair_contact, fixed_body_contact=fixed_body_contact,
                           grain_radius=grain_radius, grain_masses=grain_masses,
                           material=material, rolling_inertia=rolling_inertia, HISTORY=HISTORY)
