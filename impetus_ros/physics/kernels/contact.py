"""Contact laws: the force (dem) or impulse (impulse solver) one contact puts on a particle, for a
pair of particles and for a body that does not respond (a plane, a collider).

Contact normals point from the other body towards particle i. Both sides of a pair compute the
same contact from the same start-of-step state, so the force i<-j is exactly minus j<-i.
"""

import functools
from types import SimpleNamespace

import warp as wp

from ..contact_law import BOUNCE_TABLE_SIZE
from ..kernel_args import arg_structs, scalar_type
from .flags import COUNT_MASK, DEEP, HELD, RELEASE_BIT, RELEASE_END
from .seed import impulse_normal

# dem: overlaps never grow past this fraction of the smaller radius (see contact_response).
HARD_CORE_FRACTION = 0.5
# dem: an overlap this far past the hard core was not made by an impact (the hard core stops
# those at delta_max): the particle is released at the speed cap (see contact_response).
DEEP_FRACTION = 1.25


@functools.lru_cache(maxsize=None)
def make_contact_funcs(precision: str, dem: bool, friction: bool, materials: bool):
    """The contact functions of one solver (dem or impulse), with or without friction and
    per-particle friction coefficients (what is off is not compiled)."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    DEM, FRICTION, MATERIALS = dem, friction, materials and friction
    zero = scalar(0.0)
    one = scalar(1.0)
    HARD_CORE = scalar(HARD_CORE_FRACTION)
    structs = arg_structs(precision)
    ParticleArgs, ContactLaw, Particle = structs.particles, structs.law, structs.particle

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
    def contact_response(n: vec3, delta: scalar, delta_max: scalar, vrel: vec3, vcp: vec3,
                         m_eff: scalar, mt_eff: scalar, share: scalar, releasing: int,
                         law: ContactLaw, zeta: scalar, e: scalar, mu: scalar, boff: int):
        """Force (dem) or velocity impulse per unit mass-share (impulse) on i, normal and tangential.

        Returns (normal part, tangential part, flags) with the parts as vectors acting on i, in
        force units for dem and impulse units (N s) for impulse; flags (dem) tell the caller
        about this contact's overlap: DEEP (past what any impact can make: it must be released
        at the speed cap) and HELD (the spring alone still stores more than v_cap's energy).
        ``zeta``, ``e``, ``mu``: this contact's material; ``boff``: its bounce table's offset.
        """
        k = law.k
        dt = law.dt
        v_cap = law.v_cap
        v_rest = law.v_rest
        bounce = law.bounce
        vn = wp.dot(vrel, n)  # > 0: separating
        fn = zero
        flags = int(0)
        if wp.static(DEM):
            fn = k * delta - scalar(2.0) * zeta * wp.sqrt(k * m_eff) * vn
            stored = k * delta * delta / m_eff  # speed^2 the spring would give back undamped
            if releasing != 0:
                # An overlap no approach explains (an initial overlap, a crushed pile): push
                # apart no faster than v_cap, and never let it grow. Both limits are split over
                # the contacts the particle had last step, so many overlaps together do not push
                # at many times v_cap. The release ends once the spring holds less than
                # RELEASE_END * v_cap of speed, so what it gives back after adds under 1%.
                fn = wp.min(fn, (v_cap - vn) * m_eff / (dt * share))
                target = wp.min((delta - delta_max) / dt, v_cap)
                fn = wp.max(fn, (target - vn) * m_eff / (dt * share))
            else:
                # A hard core for impacts too fast for the spring: if this step would carry the
                # overlap past delta_max, bounce off it now, at the speed after which the spring
                # and dashpot let the contact go at e times the speed it came in with
                # (contact_law.bounce_table: exact for the clamped linear law, tabulated in
                # t = a / (a + omega d)), so restitution holds at any impact speed.
                vn_next = vn + fn * dt / (m_eff * share)
                if delta - vn_next * dt > delta_max and vn < zero:
                    a = -vn
                    wd = wp.sqrt(stored)
                    # the table of this contact's restitution starts at boff
                    pos = a / (a + wd) * scalar(BOUNCE_TABLE_SIZE - 1)
                    kb = wp.min(int(pos), BOUNCE_TABLE_SIZE - 2)
                    fr = pos - scalar(kb)
                    u = (bounce[boff + kb] * (one - fr) + bounce[boff + kb + 1] * fr) * (a + wd)
                    fn = wp.max(fn, (u - vn) * m_eff / (dt * share))
            fn = wp.max(fn, zero)  # never pull
            if stored > scalar(RELEASE_END * RELEASE_END) * v_cap * v_cap:
                flags = flags | HELD
        else:  # the seed's impulse solver (seed.py)
            fn, flags = impulse_normal(vn, delta, m_eff, share, e, dt, v_cap, v_rest)
        if delta > scalar(DEEP_FRACTION) * delta_max:
            flags = flags | DEEP
        if releasing == 0:
            flags = flags & DEEP  # HELD only counts for a contact that is being released
        ft = vec3(zero, zero, zero)
        if wp.static(FRICTION):
            vt = vcp - n * wp.dot(vcp, n)
            s = wp.length(vt)
            if s > scalar(1.0e-12):
                # Coulomb limit, or exactly what stops the slip this step (stick) if smaller.
                stop = s * mt_eff / share
                if wp.static(DEM):
                    stop = stop / dt
                ft = vt * (-wp.min(mu * fn, stop) / s)
        return n * fn, ft, flags

    @wp.func
    def pair_contact(me: Particle, j: int, src: ParticleArgs, law: ContactLaw):
        """Contact of particle ``me`` with particle j: (force or impulse, torque, overlap, flags).
        With per-body materials the pair's friction is the mean of i's and j's (``friction[j]``,
        or the material's where it is -1)."""
        i = me.i
        xi = me.x
        ri = me.r
        d = xi - src.x[j]
        dist = wp.length(d)
        rj = src.radius[j]
        delta = ri + rj - dist
        fz = vec3(zero, zero, zero)
        if delta <= zero:
            return fz, fz, delta, int(0)
        n = coincident_normal(i, j)
        if dist > scalar(1.0e-9) * (ri + rj):
            n = d / dist
        jm = src.inv_mass[j]
        vj = src.v[j]
        if wp.static(not DEM):
            vj = vj + law.gravity * law.dt
        vrel = me.v - vj
        # Friction acts at the middle of the overlap: the same point seen from both sides, so
        # the torques on i and j are about one point and angular momentum is kept.
        ai = ri - scalar(0.5) * delta
        vcp = vrel + wp.cross(me.w, n * (-ai)) - wp.cross(src.w[j], n * (rj - scalar(0.5) * delta))
        m_eff = one / (me.inv_mass + jm)
        mt_eff = one / (me.inv_mass_t + src.inv_mass_t[j])
        nci = src.ncontact[i]
        ncj = src.ncontact[j]
        share = scalar(wp.max(wp.max(nci & COUNT_MASK, ncj & COUNT_MASK), 1))
        releasing = int(0)  # both sides see the same: momentum is conserved
        if ((nci | ncj) & RELEASE_BIT) != 0:
            releasing = int(1)
        mu_c = law.mu
        if wp.static(MATERIALS):
            mu_j = src.friction[j]
            if mu_j < zero:
                mu_j = law.mu
            mu_c = scalar(0.5) * (me.mu + mu_j)
        fn, ft, flags = contact_response(n, delta, HARD_CORE * wp.min(ri, rj), vrel, vcp, m_eff,
                                         mt_eff, share, releasing, law, law.zeta, law.e, mu_c, 0)
        return fn + ft, wp.cross(n * (-ai), ft), delta, flags

    @wp.func
    def fixed_body_contact(me: Particle, n: vec3, delta: scalar, vrel: vec3, law: ContactLaw,
                           zeta: scalar, e: scalar, mu: scalar, boff: int):
        """Contact with a body that does not move in response (a plane, a collider): (force or
        impulse, torque, flags) on the particle. ``vrel``: relative to the body's surface."""
        ri = me.r
        vcp = vrel + wp.cross(me.w, n * (-ri))
        if wp.static(DEM):
            # Stick means no slip at the end of the step, after this step's gravity (on an
            # incline its tangential part would otherwise creep in every step).
            vcp = vcp + law.gravity * law.dt
        fn, ft, flags = contact_response(n, delta, HARD_CORE * ri, vrel, vcp, one / me.inv_mass,
                                         one / me.inv_mass_t, me.share, me.releasing, law, zeta, e,
                                         mu, boff)
        return fn + ft, wp.cross(n * (-ri), ft), flags

    return SimpleNamespace(pair_contact=pair_contact, fixed_body_contact=fixed_body_contact)
