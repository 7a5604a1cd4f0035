"""The step kernel's argument groups as Warp structs, one set per precision: what the colliders,
the rigid bodies, the slots grid and the neighbour list hand the kernel travels as one argument
each, so a new group of arrays does not grow every signature."""
import functools
from dataclasses import dataclass

import warp as wp

# Each collider's wrench sums are spread over this many lanes (a particle adds to lane i mod
# WRENCH_LANES; a read adds the lanes up): a floor under a whole bed takes an atomic add from
# every grain on it each step, and on one address those queue one behind the other.
WRENCH_LANES = 32


def scalar_type(precision: str):
    return wp.float64 if precision == "float64" else wp.float32


@dataclass(frozen=True)
class ArgStructs:
    colliders: type
    bodies: type
    slots: type
    neighbours: type
    particles: type
    outputs: type
    law: type
    particle: type
    sums: type
    pairs: type
    history: type
    material: type


@functools.lru_cache(maxsize=None)
def arg_structs(precision: str) -> ArgStructs:
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    vec4 = wp.types.vector(4, scalar)
    quat = wp.types.quaternion(scalar)

    @wp.struct
    class Material:
        """The law of one contact: a material table entry (material_table.py), or the scene's."""
        zeta: scalar  # damping ratio (of the normal model: contact_law.py)
        e: scalar  # restitution
        mu: scalar  # sliding friction
        mu_roll: scalar  # rolling friction (EPSD)
        k: scalar  # linear: normal stiffness (N/m)
        kt_ratio: scalar  # linear: tangential / normal stiffness
        e_star: scalar  # hertz_mindlin: effective Young's and shear moduli E*, G*
        g_star: scalar
        boff: int  # its bounce table's offset (linear law)

    @wp.struct
    class ColliderArgs:
        count: int
        kind: wp.array(dtype=wp.int32)  # COLLIDER_KINDS index
        size: wp.array(dtype=vec3)  # sphere (r); box (half edges); capsule, cylinder (r, half length)
        bound: wp.array(dtype=scalar)  # bounding-sphere radius about the origin
        extent: wp.array(dtype=vec3)  # half edges of the world-axis box about x that holds it
        mesh: wp.array(dtype=wp.uint64)  # wp.Mesh id (mesh kind)
        closed: wp.array(dtype=wp.int32)  # the mesh has an inside
        x: wp.array(dtype=vec3)  # pose and velocities, world frame
        q: wp.array(dtype=quat)
        v: wp.array(dtype=vec3)
        w: wp.array(dtype=vec3)
        driven: wp.array(dtype=wp.int32)  # kinematic
        e: wp.array(dtype=scalar)  # its contacts' restitution, damping ratio, bounce table offset
        zeta: wp.array(dtype=scalar)
        boff: wp.array(dtype=wp.int32)
        mu: wp.array(dtype=scalar)  # its friction, -1: the particle's
        impulse: wp.array2d(dtype=wp.vec3d)  # what the particles pushed it with (sums, per lane)
        moment: wp.array2d(dtype=wp.vec3d)

    @wp.struct
    class BodyArgs:
        first_sphere: int  # particles from here on are the bodies' spheres
        sphere_body: wp.array(dtype=wp.int32)
        x: wp.array(dtype=vec3)  # centres of mass: the torque arm
        force: wp.array(dtype=vec3)  # gathered per substep
        torque: wp.array(dtype=vec3)
        touching: wp.array(dtype=wp.int32)  # spheres in contact this substep, | RELEASE_BIT: being released

    @wp.struct
    class SlotArgs:
        count: wp.array(dtype=wp.int32)
        items: wp.array(dtype=wp.int32)
        lower: vec3
        inv_cell: scalar
        dims: wp.vec3i
        per_cell: int

    @wp.struct
    class NeighbourArgs:
        count: wp.array(dtype=wp.int32)  # candidates of each particle; > capacity: walk the grid
        items: wp.array2d(dtype=wp.int32)  # [k, particle]: capacity entries a particle
        capacity: int
        head: wp.array(dtype=wp.int32)  # neighbours/buckets.py: the grid the list was built from
        next_of: wp.array(dtype=wp.int32)
        inv_cell: scalar
        mask: wp.array(dtype=wp.vec3i)  # each axis' mask of the grid's table
        x_built: wp.array(dtype=vec3)  # where the list saw each particle
        half_skin: scalar

    @wp.struct
    class ParticleArgs:
        """The buffer a step reads (state and per-particle constants), as neighbours see it."""
        x: wp.array(dtype=vec3)
        v: wp.array(dtype=vec3)
        w: wp.array(dtype=vec3)
        q: wp.array(dtype=quat)
        ncontact: wp.array(dtype=wp.int32)  # contacts last step | RELEASE_BIT
        clock: wp.array(dtype=wp.int32)  # steps done
        radius: wp.array(dtype=scalar)
        inv_mass: wp.array(dtype=scalar)
        inv_inertia: wp.array(dtype=scalar)
        inv_mass_t: wp.array(dtype=scalar)  # tangential inverse mass at a contact point
        material: wp.array(dtype=wp.int32)  # its material (the table's row), with a material table

    @wp.struct
    class StepOutputs:
        """The buffer a step writes, and what it reports."""
        x: wp.array(dtype=vec3)
        v: wp.array(dtype=vec3)
        w: wp.array(dtype=vec3)
        q: wp.array(dtype=quat)
        ncontact: wp.array(dtype=wp.int32)
        clock: wp.array(dtype=wp.int32)
        stale: wp.array(dtype=wp.int32)  # the neighbour list must be rebuilt before the next step
        penetration: wp.array(dtype=scalar)  # each particle's deepest overlap
        bad: wp.array(dtype=wp.int32)  # the first fault: step, particle, kind
        travel: wp.array(dtype=scalar)  # the longest step a particle made

    @wp.struct
    class ContactLaw:
        """The scene's contact law and step: scalars that may change between launches."""
        k: scalar  # linear: normal stiffness (N/m)
        kt_ratio: scalar  # linear: tangential / normal stiffness
        e_pair: scalar  # hertz_mindlin: effective Young's modulus E* of two grains
        e_wall: scalar  # ... of a grain on a rigid plane or collider
        g_pair: scalar  # hertz_mindlin: effective shear modulus G* of two grains
        g_wall: scalar
        mu_roll: scalar  # rolling friction coefficient (EPSD)
        zeta: scalar  # damping ratio (of the normal model: contact_law.py)
        e: scalar  # restitution
        mu: scalar  # friction coefficient
        gravity: vec3
        dt: scalar
        v_cap: scalar  # the speed an overlap no approach explains is released at
        v_rest: scalar  # approach speeds below this are resting contacts
        bounce: wp.array(dtype=scalar)  # the hard core's bounce tables (contact_law.py)
        table: wp.array(dtype=Material)  # material_table.py: row (particle's material) x column
        columns: int  # entries a row: materials, then the planes, then each collider
        plane_column: int
        grain: vec4  # every particle's radius, inverse mass, inverse inertia, tangential inverse
        #  mass, where all have the same (Variant.uniform; else unused)

    @wp.struct
    class Particle:
        """What one thread knows of its own particle while it sums its contacts."""
        i: int
        x: vec3
        v: vec3
        w: vec3
        r: scalar
        inv_mass: scalar
        inv_mass_t: scalar
        inv_inertia: scalar
        roll_inertia: scalar  # with rolling resistance: I + m r^2, about its contact point
        row: int  # its material's first entry in the material table
        share: scalar  # its contacts last step: the limits are split over them
        releasing: int  # being released from an overlap no approach explains
        body: int  # its rigid body, -1 for a loose particle
        held: int  # bit s: the contact with list entry s touched last step

    @wp.struct
    class ContactSums:
        """A particle's running sums over its contacts."""
        f: vec3  # dem: force; impulse: momentum change
        tau: vec3
        pen: scalar  # deepest overlap
        count: int
        flags: int  # DEEP / HELD over all contacts
        used: int  # bit k: history slot k holds a contact of this step
        listed: int  # bit s: the contact with list entry s touches this step

    @wp.struct
    class PairRecord:
        """Test hook: every contact pair found (see World.contact_pairs)."""
        pairs: wp.array(dtype=wp.vec2i)
        count: wp.array(dtype=wp.int32)

    @wp.struct
    class HistoryArgs:
        """Each particle's contact history (contact_history.py): slot k of particle i is entry
        [k, i] (neighbouring threads read neighbouring entries); a listed contact's is at its
        list entry s, [s, i]."""
        key: wp.array2d(dtype=wp.int32)  # the partner: its slot, or a plane's / collider's code; -1 free
        held: wp.array(dtype=wp.int32)  # bit k: keyed slot k holds a contact (its key is not free)
        spring: wp.array2d(dtype=vec3)  # tangential spring displacement (m)
        roll: wp.array2d(dtype=vec3)  # rolling resistance moment (N m)
        pair_spring: wp.array2d(dtype=vec3)  # [list entry, particle]: a listed contact's spring
        pair_roll: wp.array2d(dtype=vec3)
        pair_held: wp.array(dtype=wp.int32)  # bit s: list entry s touched at the last step
        slots: int
        update: int  # 0: read only (a dry run)
        full: wp.array(dtype=wp.int32)  # contacts that found no free slot

    return ArgStructs(ColliderArgs, BodyArgs, SlotArgs, NeighbourArgs, ParticleArgs, StepOutputs,
                      ContactLaw, Particle, ContactSums, PairRecord, HistoryArgs, Material)


def fill(struct_type, **values):
    """A struct instance with these fields set."""
    s = struct_type()
    for name, value in values.items():
        setattr(s, name, value)
    return s
