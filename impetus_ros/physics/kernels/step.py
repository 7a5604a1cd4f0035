"""The fused step kernel: every contact of a particle, then its integration, in one launch.

One variant is generated per scene (``Variant``): passes a scene does not need are removed at
code generation with ``wp.static``, so a scene without planes runs no plane code, without friction
no tangential/torque code, and so on. Each launch reads one buffer (``src``) and writes the other
(``dst``), so every particle sees its neighbours at the start of the step and momentum is
conserved. The kernel reads as: gather own state; planes; neighbours (the Verlet list, or the
seed's slots grid); colliders; hand a body's sphere's sums to its body, or integrate.
"""

import functools
from dataclasses import dataclass

import warp as wp

from ..neighbours.buckets import EMPTY, make_bucket_funcs
from ..kernel_args import WRENCH_LANES, arg_structs, scalar_type
from ..collider_calls import make_near_collider
from ..limits import RUNAWAY_SPEED
from .contact import HARD_CORE_FRACTION, make_contact_funcs
from .history import make_history_funcs
from .flags import COUNT_MASK, RELEASE_BIT
from .seed import make_slots_walk
from .shapes import make_collider_distance
from .status import FAULT_NON_FINITE, FAULT_RUNAWAY

# CUDA: the fused kernel of a scene with friction and colliders needs ~150 registers a thread,
# which leaves room for one 256-thread block per SM; capped in blocks of 128 it runs faster (the
# World picks the cap for its launch: register_cap.py). The CPU ignores both.
MAX_REGISTERS = 96
BLOCK_DIM = 128
# CUDA: the contact laws' divisions and square roots in CUDA's fast form (a few ulp, denormals
# flushed) make the kernel much cheaper than in IEEE form. The CPU ignores it. Its sine and
# cosine lose digits near zero, so the rotation below does not use them for small angles.
FAST_MATH = True
# float32: below this half-angle a step's rotation uses its Taylor series (error under 1e-9 of
# it; fast math leaves float64's sine and cosine as they are)
SMALL_HALF_ANGLE = 0.25


@dataclass(frozen=True)
class Variant:
    solver: str  # "dem" | "impulse"
    precision: str  # "float32" | "float64"
    planes: bool
    colliders: tuple  # the collider kinds present (shapes.COLLIDER_KINDS names), in that order
    particles: bool
    friction: bool
    neighbours: str  # "verlet_list" | "slots" | "none" (without particle contacts)
    record_pairs: bool = False  # test hook: also list every contact pair found
    bodies: bool = False  # particles from first_sphere on are rigid bodies' spheres
    materials: bool = False  # contacts look their law up in a table (material_table.needs_table)
    hertz: bool = False  # dem: Hertz-Mindlin normal and tangential laws (else linear)
    rolling: bool = False  # dem: rolling resistance
    uniform: bool = False  # every particle has the same radius and masses: read from the law

    @property
    def history(self) -> bool:
        """Contacts keep a tangential spring (and a rolling moment) from step to step."""
        return self.solver == "dem" and (self.friction or self.rolling)

    @property
    def name(self) -> str:
        parts = [p for p, on in (("planes", self.planes),
                                 *((f"{k}_colliders", True) for k in self.colliders),
                                 ("particles", self.particles), ("friction", self.friction),
                                 ("rolling", self.rolling), ("hertz", self.hertz),
                                 ("materials", self.materials), ("bodies", self.bodies)) if on]
        return f"{self.solver}_step[{'+'.join(parts) or 'free'}]"


@functools.lru_cache(maxsize=None)
def make_half_turn(precision: str):
    scalar = scalar_type(precision)
    SERIES = precision == "float32"

    @wp.func
    def half_turn(h: scalar):
        """(sin h, cos h): to float precision below SMALL_HALF_ANGLE in any math mode (fast
        math's float32 sine has an absolute error, ~1e-6, not a relative one); above it as the
        device's sine and cosine give them."""
        if wp.static(SERIES) and h < scalar(SMALL_HALF_ANGLE):
            h2 = h * h
            one = scalar(1.0)
            sn = h * (one - h2 / scalar(6.0) * (one - h2 / scalar(20.0) * (one - h2 / scalar(42.0))))
            cs = one - h2 / scalar(2.0) * (one - h2 / scalar(12.0) * (one - h2 / scalar(30.0)))
            return sn, cs
        return wp.sin(h), wp.cos(h)

    return half_turn


@functools.lru_cache(maxsize=None)
def make_step_kernel(var: Variant, max_registers: int | None = MAX_REGISTERS, fast_math: bool = FAST_MATH,
                     colliders_out_of_line: bool = True):
    """The step kernel of a scene variant; ``colliders_out_of_line``: its collider contacts and
    hard stop called as functions of their own (collider_calls.py), else inlined."""
    scalar = scalar_type(var.precision)
    vec3 = wp.types.vector(3, scalar)
    vec4 = wp.types.vector(4, scalar)
    quat = wp.types.quaternion(scalar)
    DEM = var.solver == "dem"
    PLANES, PAIRS = var.planes, var.particles
    COLLIDERS = len(var.colliders) > 0
    LIST = var.neighbours == "verlet_list"
    RECORD = var.record_pairs
    BODIES = var.bodies
    MATERIALS = var.materials
    zero = scalar(0.0)
    HARD_CORE = scalar(HARD_CORE_FRACTION)
    structs = arg_structs(var.precision)
    ColliderArgs, BodyArgs, SlotArgs, NeighbourArgs = (structs.colliders, structs.bodies,
                                                        structs.slots, structs.neighbours)
    ParticleArgs, StepOutputs, ContactLaw = structs.particles, structs.outputs, structs.law
    Particle, ContactSums, PairRecord = structs.particle, structs.sums, structs.pairs
    HistoryArgs = structs.history
    HISTORY = var.history
    cell_of, _, bucket_around = make_bucket_funcs(var.precision)[:3]
    contact = make_contact_funcs(var.precision, DEM, var.friction, var.materials, var.hertz, var.rolling,
                                 var.uniform)
    pair_contact, fixed_body_contact = contact.pair_contact, contact.fixed_body_contact
    grain_radius, grain_masses = contact.grain_radius, contact.grain_masses
    material, rolling_inertia = contact.material, contact.rolling_inertia
    forget_open, held_slots = make_history_funcs(var.precision)[3:5]
    collider_distance = make_collider_distance(var.precision, var.colliders)
    half_turn = make_half_turn(var.precision)
    near_collider = make_near_collider(var.precision)
    COLLIDER_INLINE = False if colliders_out_of_line else None  # None: as the compiler sees fit

    @wp.func
    def same_body(j: int, bi: int, bod: BodyArgs):
        """True when j is a sphere of i's own body (bi; -1 for a loose particle): a body's
        spheres never touch each other. Always False (compiled away) without bodies."""
        if wp.static(BODIES):
            if bi >= 0 and j >= bod.first_sphere:
                return bod.sphere_body[j - bod.first_sphere] == bi
        return False

    @wp.func
    def add_neighbour(me: Particle, j: int, src: ParticleArgs, law: ContactLaw, hist: HistoryArgs,
                      sums: ContactSums, rec: PairRecord, entry: int, kept_spring: vec3, kept_roll: vec3):
        """Add candidate neighbour j's contact (if touching) to particle ``me``'s sums (``entry``:
        j's entry in me's list, -1 for a candidate from a grid; ``kept_*``: the history that
        entry holds)."""
        fp, tp, delta, fl, used = pair_contact(me, j, src, law, hist, sums.used, entry, kept_spring, kept_roll)
        out = sums
        out.used = used
        if delta > zero:
            if wp.static(RECORD):
                # from both sides: a contact only one of the two sees would break momentum
                slot = wp.atomic_add(rec.count, 0, 1)
                if slot < rec.pairs.shape[0]:
                    rec.pairs[slot] = wp.vec2i(me.i, j)
            out.f = sums.f + fp
            out.tau = sums.tau + tp
            out.pen = wp.max(sums.pen, delta)
            out.count = sums.count + 1
            out.flags = sums.flags | fl
            if entry >= 0:
                out.listed = sums.listed | (1 << entry)
        return out

    @wp.func
    def add_fixed(sums: ContactSums, fb: vec3, tb: vec3, delta: scalar, fl: int):
        """Add a plane's or collider's contact to the sums."""
        out = sums
        out.flags = sums.flags | fl
        out.f = sums.f + fb
        out.tau = sums.tau + tb
        out.pen = wp.max(sums.pen, delta)
        out.count = sums.count + 1
        return out

    @wp.func
    def own_particle(i: int, src: ParticleArgs, law: ContactLaw, bod: BodyArgs):
        """Particle i as its thread sees it for the whole step."""
        me = Particle()
        me.i = i
        me.x = src.x[i]
        me.v = src.v[i]
        me.w = src.w[i]
        me.r = grain_radius(src, law, i)
        im, ii, im_t = grain_masses(src, law, i)
        me.inv_mass = im
        me.inv_inertia = ii
        me.inv_mass_t = im_t  # the contact point's tangential inverse mass
        me.roll_inertia = scalar(0.0)
        if wp.static(DEM and var.rolling):  # each of its contacts' rolling inertia needs it
            me.roll_inertia = rolling_inertia(me.inv_mass, me.inv_inertia, me.r)
        me.row = int(0)
        if wp.static(MATERIALS):  # i's row of the material table
            me.row = src.material[i] * law.columns
        if wp.static(not DEM):
            me.v = me.v + law.gravity * law.dt  # impulses act on the velocity after this step's gravity
        nc_i = src.ncontact[i]
        me.share = scalar(wp.max(nc_i & COUNT_MASK, 1))
        me.releasing = int(0)
        if (nc_i & RELEASE_BIT) != 0:
            me.releasing = int(1)
        me.held = int(0)  # (the step reads it where the list holds histories)
        me.body = int(-1)  # i's body, if i is a body's sphere
        if wp.static(BODIES):
            if i >= bod.first_sphere:
                me.body = bod.sphere_body[i - bod.first_sphere]
        return me

    @wp.func
    def plane_key(p: int):
        """History key of plane p (particles are keyed by their slot, >= 0)."""
        return -2 - p

    @wp.func
    def collider_key(c: int, num_planes: int):
        return -2 - num_planes - c

    @wp.func
    def push_collider(col: ColliderArgs, c: int, i: int, push: vec3, arm: vec3, hist: HistoryArgs):
        """Add what particle i pushes collider c with (an impulse over this step) and its moment
        about the collider's origin (``arm``: the contact point from it) to c's float64 sums, in
        i's lane; a dry run (hist.update 0) takes no time, so it pushes nothing."""
        if hist.update != 0:
            pd = wp.vec3d(wp.float64(push[0]), wp.float64(push[1]), wp.float64(push[2]))
            ad = wp.vec3d(wp.float64(arm[0]), wp.float64(arm[1]), wp.float64(arm[2]))
            lane = i & (WRENCH_LANES - 1)
            wp.atomic_add(col.impulse, c, lane, pd)
            wp.atomic_add(col.moment, c, lane, wp.cross(ad, pd))

    @wp.func
    def collider_surface(xi: vec3, ri: scalar, col: ColliderArgs, c: int):
        """(distance from collider c's surface, its outward normal) at xi."""
        qc = col.q[c]
        d, nl = collider_distance(col.kind[c], wp.quat_rotate_inv(qc, xi - col.x[c]), col.size[c],
                                  col.mesh[c], col.closed[c], col.bound[c] * scalar(2.0) + ri,
                                  scalar(1.0e-3) * ri)
        return d, wp.quat_rotate(qc, nl)

    @wp.func(inline=COLLIDER_INLINE)
    def collider_contacts(me: Particle, col: ColliderArgs, law: ContactLaw, hist: HistoryArgs,
                          num_planes: int, sums: ContactSums):
        """Add particle ``me``'s collider contacts to its sums and push the colliders back:
        (sums, the kinematic collider it overlaps most or -1)."""
        out = sums
        kin_c = int(-1)
        kin_delta = zero
        xi = me.x
        ri = me.r
        for c in range(col.count):
            if near_collider(xi, ri, col, c):
                d, n = collider_surface(xi, ri, col, c)
                if d < ri:
                    delta = ri - d
                    arm = xi - n * ri - col.x[c]  # the contact point, from the collider's origin
                    v_surface = col.v[c] + wp.cross(col.w[c], arm)
                    if wp.static(MATERIALS):
                        mat = law.table[me.row + law.plane_column + 1 + c]
                    else:
                        mu_c = law.mu
                        if col.mu[c] >= zero:
                            mu_c = col.mu[c]
                        mat = material(law, col.zeta[c], col.e[c], mu_c, col.boff[c], law.e_wall, law.g_wall)
                    # An overlap no approach explains (at load, after a teleport) is released at
                    # v_cap like any other; a kinematic collider that overruns the particle
                    # meanwhile is held off by the hard stop.
                    fb, tb, fl, used = fixed_body_contact(
                        me, n, delta, me.v - v_surface, col.w[c], law, mat,
                        collider_key(c, num_planes), hist, out.used)
                    out.used = used
                    if col.driven[c] != 0 and delta > kin_delta:
                        kin_c = c
                        kin_delta = delta
                    out = add_fixed(out, fb, tb, delta, fl)
                    push = -fb  # on the collider, as an impulse over this step
                    if wp.static(DEM):
                        push = push * law.dt
                    push_collider(col, c, me.i, push, arm, hist)
        return out, kin_c

    @wp.func(inline=COLLIDER_INLINE)
    def hard_stop(me: Particle, c: int, v_new: vec3, col: ColliderArgs, hist: HistoryArgs, dt: scalar):
        """A kinematic collider is unstoppable: whatever the neighbours push back with, particle
        ``me`` may not end this step deeper in collider c than the hard core, or than it already
        was (else a fast sweep would squeeze grains through it). At most this gives it the
        collider's own normal speed, never more; it is the collider's push too. Its new velocity."""
        xi = me.x
        ri = me.r
        d, n = collider_surface(xi, ri, col, c)
        delta = ri - d
        arm = xi - n * ri - col.x[c]
        v_surface = col.v[c] + wp.cross(col.w[c], arm)
        closing = wp.dot(v_surface - v_new, n)
        over = delta + closing * dt - wp.max(delta, HARD_CORE * ri)
        out = v_new
        if over > zero:
            dv = over / dt
            out = v_new + n * dv
            push_collider(col, c, me.i, n * (-dv / me.inv_mass), arm, hist)
        return out

    @wp.func
    def plane_contacts(me: Particle, planes: wp.array(dtype=vec4), num_planes: int,
                       law: ContactLaw, hist: HistoryArgs, sums: ContactSums):
        out = sums
        for p in range(num_planes):
            pl = planes[p]
            n = vec3(pl[0], pl[1], pl[2])
            delta = me.r - (wp.dot(n, me.x) + pl[3])
            if delta > zero:
                if wp.static(MATERIALS):
                    mat = law.table[me.row + law.plane_column]
                else:
                    mat = material(law, law.zeta, law.e, law.mu, 0, law.e_wall, law.g_wall)
                fb, tb, fl, used = fixed_body_contact(me, n, delta, me.v, vec3(zero, zero, zero), law,
                                                      mat, plane_key(p), hist, out.used)
                out = add_fixed(out, fb, tb, delta, fl)
                out.used = used
        return out

    @wp.func
    def kept_history(me: Particle, s: int, hist: HistoryArgs):
        """(spring, rolling moment) list entry s of particle ``me`` holds from the last step
        (zero where it held no contact)."""
        spring = vec3(zero, zero, zero)
        roll = vec3(zero, zero, zero)
        if wp.static(HISTORY):
            if ((me.held >> s) & 1) != 0:
                spring = hist.pair_spring[s, me.i]
                if wp.static(var.rolling):
                    roll = hist.pair_roll[s, me.i]
        return spring, roll

    @wp.func
    def verlet_neighbours(me: Particle, src: ParticleArgs, law: ContactLaw, hist: HistoryArgs,
                          nbr: NeighbourArgs, slots: SlotArgs, bod: BodyArgs, sums: ContactSums,
                          rec: PairRecord):
        """Every touching neighbour, from the Verlet list (or, for a particle with more
        candidates than it holds, from the buckets it was built from)."""
        out = sums
        i = me.i
        listed = nbr.count[i]
        if listed <= nbr.capacity:  # the list holds no pair of one body's spheres
            last = nbr.capacity - 1
            j = nbr.items[0, i]
            for s in range(listed):
                # the next partner's index before this contact's stores: the compiler may not
                # move a load past stores it cannot prove do not alias it (the read waits less)
                j_next = nbr.items[wp.min(s + 1, last), i]
                # the entry's history is read here, before the partner's position decides whether
                # they touch: its load (from DRAM, no other thread reads it) then overlaps that one
                spring, roll = kept_history(me, s, hist)
                out = add_neighbour(me, j, src, law, hist, out, rec, s, spring, roll)
                j = j_next
        else:  # more than the list holds: walk the buckets the list was built from
            home = cell_of(me.x, nbr.inv_cell)
            mask = nbr.mask[0]
            for nb in range(27):  # a flat loop: 27 inlined copies of the contact code otherwise
                j = nbr.head[bucket_around(home, nb, mask)]
                while j != EMPTY:
                    if j != i and not same_body(j, me.body, bod):
                        out = add_neighbour(me, j, src, law, hist, out, rec, -1, vec3(zero, zero, zero),
                                            vec3(zero, zero, zero))
                    j = nbr.next_of[j]
        return out

    neighbour_contacts = verlet_neighbours if LIST else make_slots_walk(var.precision, add_neighbour, same_body)

    # one thread a particle, launched for exactly the particles: no grid-stride loop
    @wp.kernel(module="unique", grid_stride=False, module_options={"fast_math": bool(fast_math)},
               **({"cuda_max_registers": max_registers} if max_registers else {}))
    def step(src: ParticleArgs, dst: StepOutputs, law: ContactLaw, planes: wp.array(dtype=vec4),
             num_planes: int, col: ColliderArgs, nbr: NeighbourArgs, slots: SlotArgs, bod: BodyArgs,
             rec: PairRecord, hist: HistoryArgs, tick: int):
        tid = wp.tid()
        if tid == 0:
            # The steps done, counted on the device with the state (so a recorded graph of steps
            # needs no step number from the host): the source's count names a fault's step;
            # the last substep of a step adds one.
            dst.clock[0] = src.clock[0] + tick
        i = tid  # with the list the state itself is in cell order (cell_order.py): coherent reads
        me = own_particle(i, src, law, bod)
        xi = me.x
        ri = me.r
        im = me.inv_mass
        sums = ContactSums()
        sums.f = vec3(zero, zero, zero)
        sums.tau = vec3(zero, zero, zero)
        sums.pen = zero
        sums.count = int(0)
        sums.flags = int(0)
        sums.used = int(0)
        sums.listed = int(0)
        if wp.static(HISTORY):
            sums.used = held_slots(hist, i)
            if wp.static(LIST and PAIRS):
                me.held = hist.pair_held[i]
        if wp.static(PLANES):
            sums = plane_contacts(me, planes, num_planes, law, hist, sums)
        if wp.static(PAIRS):
            sums = neighbour_contacts(me, src, law, hist, nbr, slots, bod, sums, rec)

        # The colliders after the pairs: their contacts and the hard stop (collider_contacts,
        # hard_stop: inlined or out of line, as collider_calls.py picks for the scene). Out of
        # line, a cheap test first spares the particles near none the call.
        kin_c = int(-1)  # the kinematic collider i overlaps most, for the hard stop below
        if wp.static(COLLIDERS):
            near = int(1)
            if wp.static(colliders_out_of_line):
                near = int(0)
                for c in range(col.count):
                    if near_collider(xi, ri, col, c):
                        near = int(1)
                        break
            if near != 0:
                sums, kin_c = collider_contacts(me, col, law, hist, num_planes, sums)

        if wp.static(HISTORY):
            forget_open(hist, i, sums.used)
            if wp.static(LIST and PAIRS):
                if hist.update != 0:
                    hist.pair_held[i] = sums.listed
        f = sums.f
        tau = sums.tau
        # Released while a released contact of i (its own release, or its neighbour's) holds
        # more than RELEASE_END of v_cap; newly released when an overlap is deeper than an
        # impact can make. A neighbour's release spreads to i so i too is held to v_cap.
        released = int(0)
        if sums.flags != 0:
            released = int(1)

        if wp.static(BODIES):
            if me.body >= 0:
                # A body's sphere: its force and its torque about the body's centre of mass go
                # to the body (integrate_bodies moves it, place_body_spheres writes the sphere).
                bi = me.body
                wp.atomic_add(bod.force, bi, f)
                wp.atomic_add(bod.torque, bi, wp.cross(xi - bod.x[bi], f) + tau)
                if sums.count > 0:
                    wp.atomic_add(bod.touching, bi, 1)  # spheres in contact: their friction share
                if released != 0:  # the whole body is then held to v_cap (integrate_bodies)
                    wp.atomic_or(bod.touching, bi, RELEASE_BIT)
                dst.ncontact[i] = sums.count | (released * RELEASE_BIT)
                dst.penetration[i] = sums.pen
                return

        dt = law.dt
        vi = me.v
        wi = me.w
        ii = me.inv_inertia
        # Symplectic Euler: velocities first, then positions with the new velocities.
        if wp.static(DEM):
            v_new = vi + (f * im + law.gravity) * dt
            w_new = wi + tau * (ii * dt)
        else:
            v_new = vi + f * im
            w_new = wi + tau * ii
        if released != 0:
            # Being released from an overlap no approach explains: it may slow down (a wall, a
            # neighbour), but not speed up past v_cap or what it already had. The pair limits
            # alone bound only relative speeds, which add up across the layers of a cluster.
            top = wp.max(wp.length(src.v[i]), law.v_cap)
            speed_new = wp.length(v_new)
            if speed_new > top:
                v_new = v_new * (top / speed_new)
        if wp.static(COLLIDERS):
            if kin_c >= 0:
                v_new = hard_stop(me, kin_c, v_new, col, hist, dt)
        x_new = xi + v_new * dt
        q_new = src.q[i]
        speed = wp.length(w_new)
        if speed * dt > scalar(1.0e-12):
            # Exact rotation for constant omega over the step (the inertia of a sphere is isotropic).
            sn, cs = half_turn(scalar(0.5) * speed * dt)
            axis = w_new * (sn / speed)
            q_new = wp.normalize(quat(axis[0], axis[1], axis[2], cs) * q_new)
        fault = int(0)
        if not (wp.isfinite(x_new) and wp.isfinite(v_new) and wp.isfinite(w_new)):
            fault = FAULT_NON_FINITE
        elif wp.length(v_new) > scalar(RUNAWAY_SPEED):
            fault = FAULT_RUNAWAY
        if fault != 0:
            # The first bad step wins; only particles bad at that step may name the particle.
            step_index = src.clock[0]
            first = wp.atomic_min(dst.bad, 0, step_index)
            if step_index <= first:
                wp.atomic_min(dst.bad, 1, i)
                wp.atomic_max(dst.bad, 2, fault)
        dst.x[i] = x_new
        dst.v[i] = v_new
        dst.w[i] = w_new
        dst.q[i] = q_new
        dst.ncontact[i] = sums.count | (released * RELEASE_BIT)  # one int: a neighbour reads both
        dst.penetration[i] = sums.pen
        wp.atomic_max(dst.travel, 0, wp.length(v_new) * dt)  # fastest particle's step length
        if wp.static(LIST):  # moved half the skin since the list was built: rebuild it first
            if not wp.static(BODIES) or i < bod.first_sphere:  # (bodies place their own spheres)
                if wp.length(x_new - nbr.x_built[i]) > nbr.half_skin:
                    dst.stale[0] = 1  # every writer writes the same: no race matters

    return step
