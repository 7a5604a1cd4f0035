"""Generated step kernels: one fused contact + integrate kernel per scene variant.

A variant is (solver, precision, planes?, the collider shapes present, particle contacts?,
friction?, grid, rigid bodies?, own materials?).
Passes a scene does not need are removed at code generation with ``wp.static``, so a scene
without planes runs no plane code, without friction no tangential/torque code, and so on.

Each kernel reads state_in and writes state_out (double buffering), so every particle sees its
neighbours at the start of the step: the pair force i<-j is exactly minus j<-i and momentum is
conserved. Contact normals point from the other body towards particle i.
"""

import functools
from dataclasses import dataclass

import warp as wp

from .bucket_grid import EMPTY, make_bucket_funcs
from .contact_law import BOUNCE_TABLE_SIZE
from .kernel_args import arg_structs
from .kernel_args import scalar_type as scalar_type
from .limits import RUNAWAY_SPEED

INT_MAX = 2147483647
# dem: overlaps never grow past this fraction of the smaller radius (see contact_response).
HARD_CORE_FRACTION = 0.5
# impulse: fraction of an overlap the separating velocity removes per step (Baumgarte bias)
BAUMGARTE = 0.2
# dem: an overlap this far past the hard core was not made by an impact (the hard core stops
# those at delta_max): the particle is released at the speed cap (see contact_response).
DEEP_FRACTION = 1.25
RELEASE_END = 0.03
# ncontact holds a particle's contact count from the last step and, in RELEASE_BIT, whether it is
# being released: one gather per neighbour instead of two
RELEASE_BIT = wp.constant(1 << 30)
COUNT_MASK = wp.constant((1 << 30) - 1)
DEEP = wp.constant(1)  # contact flags returned by contact_response
HELD = wp.constant(2)
# collider shapes (colliders.py): the kind codes and the names of the passes
COLLIDER_KINDS = ("sphere", "box", "capsule", "cylinder", "mesh")
SPHERE_KIND, BOX_KIND, CAPSULE_KIND, CYLINDER_KIND, MESH_KIND = (wp.constant(i) for i in range(5))
# bad[2] says what went wrong first: a runaway speed, or non-finite state
FAULT_RUNAWAY = wp.constant(1)
FAULT_NON_FINITE = wp.constant(2)


@dataclass(frozen=True)
class Variant:
    solver: str  # "dem" | "impulse"
    precision: str  # "float32" | "float64"
    planes: bool
    colliders: tuple  # the collider kinds present (COLLIDER_KINDS names), in that order
    particles: bool
    friction: bool
    grid: str  # "sorted" | "slots" (ignored without particle contacts)
    record_pairs: bool = False  # test hook: also list every contact pair found
    bodies: bool = False  # particles from first_sphere on are rigid bodies' spheres
    materials: bool = False  # some particles have their own friction coefficient
    neighbours: str = "walk"  # sorted grid: "walk" its 27 cells, or "list" (neighbour_list.py)

    @property
    def name(self) -> str:
        parts = [p for p, on in (("planes", self.planes),
                                 *((f"{k}_colliders", True) for k in self.colliders),
                                 ("particles", self.particles), ("friction", self.friction),
                                 ("bodies", self.bodies)) if on]
        return f"{self.solver}_step[{'+'.join(parts) or 'free'}]"


# CUDA: the fused kernel of a scene with friction and colliders needs ~150 registers a thread,
# which leaves room for one 256-thread block per SM (12.5% occupancy; the H100 ran it 1.5x
# slower than capped at 96 registers in blocks of 128). Spills stay few; the CPU ignores both.
MAX_REGISTERS = 96
BLOCK_DIM = 128


@functools.lru_cache(maxsize=None)
def make_step_kernel(var: Variant, max_registers: int | None = MAX_REGISTERS):
    scalar = scalar_type(var.precision)
    vec3 = wp.types.vector(3, scalar)
    vec4 = wp.types.vector(4, scalar)
    quat = wp.types.quaternion(scalar)
    DEM = var.solver == "dem"
    PLANES, PAIRS, FRICTION = var.planes, var.particles, var.friction
    COLLIDERS = len(var.colliders) > 0
    C_SPHERE, C_BOX, C_CAPSULE, C_CYLINDER, C_MESH = (k in var.colliders for k in COLLIDER_KINDS)
    SORTED = var.grid == "sorted"
    LIST = SORTED and var.neighbours == "list"
    RECORD = var.record_pairs
    BODIES = var.bodies
    MATERIALS = var.materials and var.friction
    zero = scalar(0.0)
    one = scalar(1.0)
    HARD_CORE = scalar(HARD_CORE_FRACTION)
    structs = arg_structs(var.precision)
    ColliderArgs, BodyArgs, SlotArgs = structs.colliders, structs.bodies, structs.slots
    NeighbourArgs = structs.neighbours
    cell_of, _, bucket_around = make_bucket_funcs(var.precision)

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
                         m_eff: scalar, mt_eff: scalar, share: scalar, releasing: int, k: scalar,
                         zeta: scalar, e: scalar, mu: scalar, dt: scalar, v_cap: scalar,
                         v_rest: scalar, bounce: wp.array(dtype=scalar), boff: int):
        """Force (dem) or velocity impulse per unit mass-share (impulse) on i, normal and tangential.

        Returns (normal part, tangential part, flags) with the parts as vectors acting on i, in
        force units for dem and impulse units (N s) for impulse; flags (dem) tell the caller
        about this contact's overlap: DEEP (past what any impact can make: it must be released
        at the speed cap) and HELD (the spring alone still stores more than v_cap's energy).
        """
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
        else:
            # Leave at -e * vn (restitution, at any impact speed), and at least at a fraction of
            # the overlap per step (Baumgarte bias): without it a single Jacobi pass cannot carry
            # a pile's weight and every layer sinks into the one below. Only the bias, which
            # releases overlaps, is capped at v_cap.
            ee = e
            if -vn < v_rest:  # resting contact: no bounce from gravity's own velocity
                ee = zero
            bias = scalar(BAUMGARTE) * delta / dt
            target = wp.max(-ee * vn, wp.min(bias, v_cap))
            if target > vn:
                fn = (target - vn) * m_eff / share
            if bias > scalar(RELEASE_END) * v_cap:
                flags = flags | HELD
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
    def pair_contact(i: int, j: int, xi: vec3, vi: vec3, wi: vec3, ri: scalar, im: scalar,
                     imt_i: scalar, x: wp.array(dtype=vec3), v: wp.array(dtype=vec3),
                     w: wp.array(dtype=vec3), radius: wp.array(dtype=scalar),
                     inv_mass: wp.array(dtype=scalar), inv_mass_t: wp.array(dtype=scalar),
                     ncontact: wp.array(dtype=wp.int32), k: scalar, zeta: scalar, e: scalar,
                     mu: scalar, gravity: vec3, dt: scalar, v_cap: scalar, v_rest: scalar,
                     bounce: wp.array(dtype=scalar), friction: wp.array(dtype=scalar), mu_i: scalar):
        """Contact of particle i with particle j: (force or impulse, torque, overlap, flags).
        With per-body materials the pair's friction is the mean of i's (mu_i) and j's
        (``friction[j]``, or the scene's ``mu`` where it is -1)."""
        d = xi - x[j]
        dist = wp.length(d)
        rj = radius[j]
        delta = ri + rj - dist
        fz = vec3(zero, zero, zero)
        if delta <= zero:
            return fz, fz, delta, int(0)
        n = coincident_normal(i, j)
        if dist > scalar(1.0e-9) * (ri + rj):
            n = d / dist
        jm = inv_mass[j]
        vj = v[j]
        if wp.static(not DEM):
            vj = vj + gravity * dt
        vrel = vi - vj
        # Friction acts at the middle of the overlap: the same point seen from both sides, so
        # the torques on i and j are about one point and angular momentum is kept.
        ai = ri - scalar(0.5) * delta
        vcp = vrel + wp.cross(wi, n * (-ai)) - wp.cross(w[j], n * (rj - scalar(0.5) * delta))
        m_eff = one / (im + jm)
        mt_eff = one / (imt_i + inv_mass_t[j])
        nci = ncontact[i]
        ncj = ncontact[j]
        share = scalar(wp.max(wp.max(nci & COUNT_MASK, ncj & COUNT_MASK), 1))
        releasing = int(0)  # both sides see the same: momentum is conserved
        if ((nci | ncj) & RELEASE_BIT) != 0:
            releasing = int(1)
        mu_c = mu
        if wp.static(MATERIALS):
            mu_j = friction[j]
            if mu_j < zero:
                mu_j = mu
            mu_c = scalar(0.5) * (mu_i + mu_j)
        fn, ft, flags = contact_response(n, delta, HARD_CORE * wp.min(ri, rj), vrel, vcp, m_eff,
                                         mt_eff, share, releasing, k, zeta, e, mu_c, dt, v_cap,
                                         v_rest, bounce, 0)
        return fn + ft, wp.cross(n * (-ai), ft), delta, flags

    @wp.func
    def fixed_body_contact(n: vec3, delta: scalar, vrel: vec3, wi: vec3, ri: scalar, im: scalar,
                           imt_i: scalar, share: scalar, releasing: int, k: scalar, zeta: scalar,
                           e: scalar, mu: scalar, gravity: vec3, dt: scalar, v_cap: scalar,
                           v_rest: scalar, bounce: wp.array(dtype=scalar), boff: int):
        """Contact with a body that does not move in response (a plane, a collider): (force or
        impulse, torque, flags) on the particle. ``vrel``: relative to the body's surface."""
        vcp = vrel + wp.cross(wi, n * (-ri))
        if wp.static(DEM):
            # Stick means no slip at the end of the step, after this step's gravity (on an
            # incline its tangential part would otherwise creep in every step).
            vcp = vcp + gravity * dt
        fn, ft, flags = contact_response(n, delta, HARD_CORE * ri, vrel, vcp, one / im,
                                         one / imt_i, share, releasing, k, zeta, e,
                                         mu, dt, v_cap, v_rest, bounce, boff)
        return fn + ft, wp.cross(n * (-ri), ft), flags

    @wp.func
    def collider_distance(kind: int, p: vec3, size: vec3, mesh: wp.uint64, closed: int,
                          reach: scalar, tol: scalar):
        """Signed distance from the collider's surface to p (collider frame; < 0 inside) and the
        outward unit normal there. Only the kinds the scene has are compiled in."""
        d = scalar(1.0e30)
        nl = vec3(zero, zero, one)
        if wp.static(C_SPHERE or C_CAPSULE):
            # A sphere is a capsule whose segment has no length (its size is (r, 0, 0)): the
            # distance to the nearest point of the segment, less the radius.
            if kind == SPHERE_KIND or kind == CAPSULE_KIND:
                c = vec3(zero, zero, wp.clamp(p[2], -size[1], size[1]))
                dv = p - c
                dl = wp.length(dv)
                d = dl - size[0]
                if dl > scalar(1.0e-12):
                    nl = dv / dl
        if wp.static(C_BOX):
            if kind == BOX_KIND:
                q = vec3(wp.abs(p[0]) - size[0], wp.abs(p[1]) - size[1], wp.abs(p[2]) - size[2])
                out = vec3(wp.max(q[0], zero), wp.max(q[1], zero), wp.max(q[2], zero))
                lo = wp.length(out)
                if lo > zero:
                    d = lo
                    nl = vec3(wp.sign(p[0]) * out[0], wp.sign(p[1]) * out[1], wp.sign(p[2]) * out[2]) / lo
                else:  # inside: out through the nearest face
                    a = int(0)
                    if q[1] > q[a]:
                        a = 1
                    if q[2] > q[a]:
                        a = 2
                    d = q[a]
                    nl = vec3(zero, zero, zero)
                    nl[a] = one
                    if p[a] < zero:
                        nl[a] = -one
        if wp.static(C_CYLINDER):
            if kind == CYLINDER_KIND:
                rho = wp.sqrt(p[0] * p[0] + p[1] * p[1])
                u = vec3(one, zero, zero)
                if rho > scalar(1.0e-12):
                    u = vec3(p[0] / rho, p[1] / rho, zero)
                dr = rho - size[0]
                dz = wp.abs(p[2]) - size[1]
                axial = vec3(zero, zero, wp.sign(p[2]))
                if dr > zero and dz > zero:  # beyond the rim
                    d = wp.sqrt(dr * dr + dz * dz)
                    nl = (u * dr + axial * dz) / d
                elif dr > dz:
                    d = dr
                    nl = u
                else:
                    d = dz
                    nl = axial
        if wp.static(C_MESH):
            if kind == MESH_KIND:
                pf = wp.vec3(float(p[0]), float(p[1]), float(p[2]))
                if closed != 0:  # a closed mesh has an inside: pushed out through the nearest face
                    hit = wp.mesh_query_point_sign_normal(mesh, pf, float(reach))
                else:  # an open one is a two-sided surface
                    hit = wp.mesh_query_point_no_sign(mesh, pf, float(reach))
                if hit.result:
                    cp = wp.mesh_eval_position(mesh, hit.face, hit.u, hit.v)
                    dv = pf - cp
                    dl = wp.length(dv)
                    fn = wp.mesh_eval_face_normal(mesh, hit.face)
                    # Within tol of the surface p - cp is round-off, not a direction: take the
                    # face's normal there.
                    near = dl < float(tol)
                    nf = fn
                    if closed != 0:
                        d = scalar(dl * hit.sign)
                        if not near:
                            nf = dv * (hit.sign / dl)
                    else:
                        d = scalar(dl)
                        if not near:
                            nf = dv / dl
                        elif wp.dot(fn, dv) < 0.0:
                            nf = -fn
                    nl = vec3(scalar(nf[0]), scalar(nf[1]), scalar(nf[2]))
        return d, nl

    @wp.func
    def same_body(j: int, bi: int, bod: BodyArgs):
        """True when j is a sphere of i's own body (bi; -1 for a loose particle): a body's
        spheres never touch each other. Always False (compiled away) without bodies."""
        if wp.static(BODIES):
            if bi >= 0 and j >= bod.first_sphere:
                return bod.sphere_body[j - bod.first_sphere] == bi
        return False

    @wp.func
    def record_pair(i: int, j: int, pairs: wp.array(dtype=wp.vec2i),
                    pair_count: wp.array(dtype=wp.int32)):
        # from both sides: a contact only one of the two sees would break momentum
        slot = wp.atomic_add(pair_count, 0, 1)
        if slot < pairs.shape[0]:
            pairs[slot] = wp.vec2i(i, j)

    @wp.func
    def add_neighbour(i: int, j: int, xi: vec3, vi: vec3, wi: vec3, ri: scalar, im: scalar,
                      imt_i: scalar, x: wp.array(dtype=vec3), v: wp.array(dtype=vec3),
                      w: wp.array(dtype=vec3), radius: wp.array(dtype=scalar),
                      inv_mass: wp.array(dtype=scalar), inv_mass_t: wp.array(dtype=scalar),
                      ncontact: wp.array(dtype=wp.int32), k: scalar, zeta: scalar, e: scalar,
                      mu: scalar, gravity: vec3, dt: scalar, v_cap: scalar, v_rest: scalar,
                      bounce: wp.array(dtype=scalar), friction: wp.array(dtype=scalar), mu_i: scalar,
                      pairs: wp.array(dtype=wp.vec2i), pair_count: wp.array(dtype=wp.int32),
                      f: vec3, tau: vec3, pen: scalar, count: int, flags: int):
        """Add candidate neighbour j's contact (if touching) to particle i's running sums."""
        fp, tp, delta, fl = pair_contact(i, j, xi, vi, wi, ri, im, imt_i, x, v, w, radius, inv_mass,
                                         inv_mass_t, ncontact, k, zeta, e, mu, gravity,
                                         dt, v_cap, v_rest, bounce, friction, mu_i)
        if delta > zero:
            if wp.static(RECORD):
                record_pair(i, j, pairs, pair_count)
            return f + fp, tau + tp, wp.max(pen, delta), count + 1, flags | fl
        return f, tau, pen, count, flags

    @wp.kernel(module="unique", **({"cuda_max_registers": max_registers} if max_registers else {}))
    def step(
        x: wp.array(dtype=vec3), v: wp.array(dtype=vec3), w: wp.array(dtype=vec3),
        q: wp.array(dtype=quat), ncontact: wp.array(dtype=wp.int32),
        radius: wp.array(dtype=scalar), inv_mass: wp.array(dtype=scalar),
        inv_inertia: wp.array(dtype=scalar), inv_mass_t: wp.array(dtype=scalar),
        planes: wp.array(dtype=vec4), num_planes: int,
        col: ColliderArgs, grid: wp.uint64, r_max: scalar, slots: SlotArgs, nbr: NeighbourArgs,
        k: scalar, zeta: scalar, e: scalar, mu: scalar, gravity: vec3, dt: scalar,
        v_cap: scalar, v_rest: scalar, bounce: wp.array(dtype=scalar), clock: wp.array(dtype=wp.int32),
        bod: BodyArgs, friction: wp.array(dtype=scalar),
        x_out: wp.array(dtype=vec3), v_out: wp.array(dtype=vec3), w_out: wp.array(dtype=vec3),
        q_out: wp.array(dtype=quat), ncontact_out: wp.array(dtype=wp.int32),
        penetration: wp.array(dtype=scalar), bad: wp.array(dtype=wp.int32),
        travel: wp.array(dtype=scalar),
        pairs: wp.array(dtype=wp.vec2i), pair_count: wp.array(dtype=wp.int32),
        stale_out: wp.array(dtype=wp.int32), clock_out: wp.array(dtype=wp.int32), tick: int,
    ):
        tid = wp.tid()
        if tid == 0:
            # The steps done, counted on the device with the state (so a recorded graph of steps
            # needs no step number from the host): the source's count names a fault's step;
            # the last substep of a step adds one.
            clock_out[0] = clock[0] + tick
        i = tid
        if wp.static(PAIRS and SORTED and not LIST):
            i = wp.hash_grid_point_id(grid, tid)  # walk particles in cell order: coherent reads
        # (with the list the state itself is in cell order: cell_order.py)
        xi = x[i]
        vi = v[i]
        wi = w[i]
        ri = radius[i]
        im = inv_mass[i]
        ii = inv_inertia[i]
        imt = inv_mass_t[i]  # the contact point's tangential inverse mass
        mu_i = mu  # i's friction coefficient: the scene's, or its body's own
        if wp.static(MATERIALS):
            if friction[i] >= zero:
                mu_i = friction[i]
        if wp.static(not DEM):
            vi = vi + gravity * dt  # impulses act on the velocity after this step's gravity
        f = vec3(zero, zero, zero)  # dem: force; impulse: momentum change
        tau = vec3(zero, zero, zero)
        pen = zero
        count = int(0)
        flags = int(0)  # DEEP / HELD over all of i's contacts
        nc_i = ncontact[i]
        share_i = scalar(wp.max(nc_i & COUNT_MASK, 1))
        release_i = int(0)
        if (nc_i & RELEASE_BIT) != 0:
            release_i = int(1)
        bi = int(-1)  # i's body, if i is a body's sphere
        if wp.static(BODIES):
            if i >= bod.first_sphere:
                bi = bod.sphere_body[i - bod.first_sphere]

        if wp.static(PLANES):
            for p in range(num_planes):
                pl = planes[p]
                n = vec3(pl[0], pl[1], pl[2])
                delta = ri - (wp.dot(n, xi) + pl[3])
                if delta > zero:
                    fb, tb, fl = fixed_body_contact(n, delta, vi, wi, ri, im, imt, share_i,
                                                    release_i, k, zeta, e, mu_i, gravity, dt, v_cap,
                                                    v_rest, bounce, 0)
                    flags = flags | fl
                    f = f + fb
                    tau = tau + tb
                    pen = wp.max(pen, delta)
                    count += 1

        if wp.static(PAIRS):
            if wp.static(SORTED):
                if wp.static(LIST):
                    listed = nbr.count[i]
                    if listed <= nbr.capacity:  # the list holds no pair of one body's spheres
                        for s in range(listed):
                            f, tau, pen, count, flags = add_neighbour(
                                i, nbr.items[i * nbr.capacity + s], xi, vi, wi, ri, im, imt, x, v,
                                w, radius, inv_mass, inv_mass_t, ncontact, k, zeta, e, mu,
                                gravity, dt, v_cap, v_rest, bounce, friction, mu_i, pairs,
                                pair_count, f, tau, pen, count, flags)
                    else:  # more than the list holds: walk the buckets the list was built from
                        home = cell_of(xi, nbr.inv_cell)
                        for nb in range(27):  # a flat loop, as below: no 27 inlined copies
                            j = nbr.head[bucket_around(home, nb, nbr.mask)]
                            while j != EMPTY:
                                if j != i and not same_body(j, bi, bod):
                                    f, tau, pen, count, flags = add_neighbour(
                                        i, j, xi, vi, wi, ri, im, imt, x, v, w, radius, inv_mass,
                                        inv_mass_t, ncontact, k, zeta, e, mu, gravity, dt, v_cap,
                                        v_rest, bounce, friction, mu_i, pairs, pair_count, f, tau,
                                        pen, count, flags)
                                j = nbr.next_of[j]
                else:
                    # the grid holds points of the world's precision (grids.py)
                    query = wp.hash_grid_query(grid, xi, (ri + r_max) * scalar(1.0001))
                    for j in query:
                        if j != i and not same_body(j, bi, bod):
                            f, tau, pen, count, flags = add_neighbour(
                                i, j, xi, vi, wi, ri, im, imt, x, v, w, radius, inv_mass,
                                inv_mass_t, ncontact, k, zeta, e, mu, gravity, dt, v_cap, v_rest,
                                bounce, friction, mu_i, pairs, pair_count, f, tau, pen, count,
                                flags)
            else:
                rel = (xi - slots.lower) * slots.inv_cell
                cx = int(wp.floor(rel[0]))
                cy = int(wp.floor(rel[1]))
                cz = int(wp.floor(rel[2]))
                # One flat loop over the 27 cells (27 > Warp's unroll limit, so it stays a loop:
                # three nested 3-loops would be unrolled into 27 inlined copies of the contact code).
                for c in range(27):
                    gx = cx + c % 3 - 1
                    gy = cy + (c // 3) % 3 - 1
                    gz = cz + c // 9 - 1
                    if (gx >= 0 and gy >= 0 and gz >= 0 and gx < slots.dims[0]
                            and gy < slots.dims[1] and gz < slots.dims[2]):
                        cell = (gz * slots.dims[1] + gy) * slots.dims[0] + gx
                        filled = wp.min(slots.count[cell], slots.per_cell)
                        for s in range(filled):
                            j = slots.items[cell * slots.per_cell + s]
                            if j != i and not same_body(j, bi, bod):
                                f, tau, pen, count, flags = add_neighbour(
                                    i, j, xi, vi, wi, ri, im, imt, x, v, w, radius, inv_mass,
                                    inv_mass_t, ncontact, k, zeta, e, mu, gravity, dt,
                                    v_cap, v_rest, bounce, friction, mu_i, pairs, pair_count, f,
                                    tau, pen, count, flags)

        # The colliders after the pairs: what the hard stop below needs from them (kin_*) is then
        # live only from here on, not through the neighbour walk (registers: occupancy).
        kin_c = int(-1)  # the kinematic collider i overlaps most, for the hard stop below
        kin_delta = zero
        kin_n = vec3(zero, zero, zero)
        kin_vs = vec3(zero, zero, zero)
        kin_arm = vec3(zero, zero, zero)
        if wp.static(COLLIDERS):
            for c in range(col.count):
                xc = col.x[c]
                rel = xi - xc
                if wp.length(rel) < col.bound[c] + ri:  # inside its bounding sphere: look closer
                    qc = col.q[c]
                    d, nl = collider_distance(col.kind[c], wp.quat_rotate_inv(qc, rel), col.size[c],
                                              col.mesh[c], col.closed[c], col.bound[c] * scalar(2.0) + ri,
                                              scalar(1.0e-3) * ri)
                    if d < ri:
                        n = wp.quat_rotate(qc, nl)
                        delta = ri - d
                        arm = xi - n * ri - xc  # the contact point, from the collider's origin
                        v_surface = col.v[c] + wp.cross(col.w[c], arm)
                        kinematic = col.driven[c]
                        mu_c = mu_i
                        if col.mu[c] >= zero:
                            mu_c = col.mu[c]
                        # An overlap no approach explains (at load, after a teleport) is released
                        # at v_cap like any other; a kinematic collider that overruns the particle
                        # meanwhile is held off by the hard stop below.
                        fb, tb, fl = fixed_body_contact(n, delta, vi - v_surface, wi, ri, im, imt,
                                                        share_i, release_i, k,
                                                        col.zeta[c], col.e[c], mu_c, gravity, dt,
                                                        v_cap, v_rest, bounce, col.boff[c])
                        flags = flags | fl
                        if kinematic != 0:
                            if delta > kin_delta:
                                kin_c = c
                                kin_delta = delta
                                kin_n = n
                                kin_vs = v_surface
                                kin_arm = arm
                        f = f + fb
                        tau = tau + tb
                        pen = wp.max(pen, delta)
                        count += 1
                        # what the particle pushes the collider with, as an impulse over this step,
                        # and its moment about the collider's origin (float64 sums: averaged later)
                        push = -fb
                        if wp.static(DEM):
                            push = push * dt
                        pd = wp.vec3d(wp.float64(push[0]), wp.float64(push[1]), wp.float64(push[2]))
                        ad = wp.vec3d(wp.float64(arm[0]), wp.float64(arm[1]), wp.float64(arm[2]))
                        wp.atomic_add(col.impulse, c, pd)
                        wp.atomic_add(col.moment, c, wp.cross(ad, pd))

        # Released while a released contact of i (its own release, or its neighbour's) holds
        # more than RELEASE_END of v_cap; newly released when an overlap is deeper than an
        # impact can make. A neighbour's release spreads to i so i too is held to v_cap.
        released = int(0)
        if flags != 0:
            released = int(1)

        if wp.static(BODIES):
            if bi >= 0:
                # A body's sphere: its force and its torque about the body's centre of mass go
                # to the body (integrate_bodies moves it, place_body_spheres writes the sphere).
                wp.atomic_add(bod.force, bi, f)
                wp.atomic_add(bod.torque, bi, wp.cross(xi - bod.x[bi], f) + tau)
                if count > 0:
                    wp.atomic_add(bod.touching, bi, 1)  # spheres in contact: their friction share
                ncontact_out[i] = count | (released * RELEASE_BIT)
                penetration[i] = pen
                return

        # Symplectic Euler: velocities first, then positions with the new velocities.
        if wp.static(DEM):
            v_new = vi + (f * im + gravity) * dt
            w_new = wi + tau * (ii * dt)
        else:
            v_new = vi + f * im
            w_new = wi + tau * ii
        if released != 0:
            # Being released from an overlap no approach explains: it may slow down (a wall, a
            # neighbour), but not speed up past v_cap or what it already had. The pair limits
            # alone bound only relative speeds, which add up across the layers of a cluster.
            top = wp.max(wp.length(v[i]), v_cap)
            speed_new = wp.length(v_new)
            if speed_new > top:
                v_new = v_new * (top / speed_new)
        if wp.static(COLLIDERS):
            if kin_c >= 0:
                # A kinematic collider is unstoppable: whatever the neighbours push back with, i
                # may not end this step deeper in it than the hard core, or than it already was
                # (else a fast sweep would squeeze grains through it). At most this gives i the
                # collider's own normal speed, never more; it is the collider's push too.
                closing = wp.dot(kin_vs - v_new, kin_n)
                over = kin_delta + closing * dt - wp.max(kin_delta, HARD_CORE * ri)
                if over > zero:
                    dv = over / dt
                    v_new = v_new + kin_n * dv
                    push = kin_n * (-dv / im)
                    pd = wp.vec3d(wp.float64(push[0]), wp.float64(push[1]), wp.float64(push[2]))
                    ad = wp.vec3d(wp.float64(kin_arm[0]), wp.float64(kin_arm[1]), wp.float64(kin_arm[2]))
                    wp.atomic_add(col.impulse, kin_c, pd)
                    wp.atomic_add(col.moment, kin_c, wp.cross(ad, pd))
        x_new = xi + v_new * dt
        q_new = q[i]
        speed = wp.length(w_new)
        if speed * dt > scalar(1.0e-12):
            # Exact rotation for constant omega over the step (the inertia of a sphere is isotropic).
            half = scalar(0.5) * speed * dt
            axis = w_new * (wp.sin(half) / speed)
            q_new = wp.normalize(quat(axis[0], axis[1], axis[2], wp.cos(half)) * q_new)
        fault = int(0)
        if not (wp.isfinite(x_new) and wp.isfinite(v_new) and wp.isfinite(w_new)):
            fault = FAULT_NON_FINITE
        elif wp.length(v_new) > scalar(RUNAWAY_SPEED):
            fault = FAULT_RUNAWAY
        if fault != 0:
            # The first bad step wins; only particles bad at that step may name the particle.
            step_index = clock[0]
            first = wp.atomic_min(bad, 0, step_index)
            if step_index <= first:
                wp.atomic_min(bad, 1, i)
                wp.atomic_max(bad, 2, fault)
        x_out[i] = x_new
        v_out[i] = v_new
        w_out[i] = w_new
        q_out[i] = q_new
        ncontact_out[i] = count | (released * RELEASE_BIT)  # one int: a neighbour reads both
        penetration[i] = pen
        wp.atomic_max(travel, 0, wp.length(v_new) * dt)  # fastest particle's step length
        if wp.static(LIST):  # moved half the skin since the list was built: rebuild it first
            if not wp.static(BODIES) or i < bod.first_sphere:  # (bodies place their own spheres)
                if wp.length(x_new - nbr.x_built[i]) > nbr.half_skin:
                    stale_out[0] = 1  # every writer writes the same: no race matters

    return step


@functools.lru_cache(maxsize=None)
def make_status_kernel(precision: str):
    """The step call's outcome in one small array, so the host reads it with one copy (one
    synchronisation a call): the first fault (step, particle, kind), the fastest travel of a
    substep, the particles a slots grid dropped, the neighbour list's rebuilds so far."""
    scalar = scalar_type(precision)

    @wp.kernel(module="unique")
    def gather_status(bad: wp.array(dtype=wp.int32), travel: wp.array(dtype=scalar),
                      dropped: wp.array(dtype=wp.int32), builds: wp.array(dtype=wp.int32),
                      out: wp.array(dtype=wp.float64)):
        out[0] = wp.float64(bad[0])
        out[1] = wp.float64(bad[1])
        out[2] = wp.float64(bad[2])
        out[3] = wp.float64(travel[0])
        out[4] = wp.float64(dropped[0])
        out[5] = wp.float64(builds[0])

    return gather_status


@functools.lru_cache(maxsize=None)
def make_slots_build_kernel(precision: str):
    """The seed's grid: each particle takes a slot in its cell with an atomic; overflow is counted."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)

    @wp.kernel(module="unique")
    def fill_slots(x: wp.array(dtype=vec3), lower: vec3, inv_cell: scalar, dims: wp.vec3i,
                   slots_per_cell: int, slot_count: wp.array(dtype=wp.int32),
                   slot_items: wp.array(dtype=wp.int32), dropped: wp.array(dtype=wp.int32)):
        i = wp.tid()
        rel = (x[i] - lower) * inv_cell
        cx = int(wp.floor(rel[0]))
        cy = int(wp.floor(rel[1]))
        cz = int(wp.floor(rel[2]))
        if cx < 0 or cy < 0 or cz < 0 or cx >= dims[0] or cy >= dims[1] or cz >= dims[2]:
            wp.atomic_add(dropped, 0, 1)  # outside the fixed domain: nobody can find it
            return
        cell = (cz * dims[1] + cy) * dims[0] + cx
        slot = wp.atomic_add(slot_count, cell, 1)
        if slot < slots_per_cell:
            slot_items[cell * slots_per_cell + slot] = i
        else:
            wp.atomic_add(dropped, 0, 1)

    return fill_slots
