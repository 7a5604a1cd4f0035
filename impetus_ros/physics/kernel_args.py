"""The step kernel's argument groups as Warp structs, one set per precision: what the colliders,
the rigid bodies, the slots grid and the neighbour list hand the kernel travels as one argument
each, so a new group of arrays does not grow every signature."""
import functools
from dataclasses import dataclass

import warp as wp


def scalar_type(precision: str):
    return wp.float64 if precision == "float64" else wp.float32


@dataclass(frozen=True)
class ArgStructs:
    colliders: type
    bodies: type
    slots: type
    neighbours: type


@functools.lru_cache(maxsize=None)
def arg_structs(precision: str) -> ArgStructs:
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    quat = wp.types.quaternion(scalar)

    @wp.struct
    class ColliderArgs:
        count: int
        kind: wp.array(dtype=wp.int32)  # COLLIDER_KINDS index
        size: wp.array(dtype=vec3)  # sphere (r); box (half edges); capsule, cylinder (r, half length)
        bound: wp.array(dtype=scalar)  # bounding-sphere radius about the origin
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
        impulse: wp.array(dtype=wp.vec3d)  # what the particles pushed it with (sums)
        moment: wp.array(dtype=wp.vec3d)

    @wp.struct
    class BodyArgs:
        first_sphere: int  # particles from here on are the bodies' spheres
        sphere_body: wp.array(dtype=wp.int32)
        x: wp.array(dtype=vec3)  # centres of mass: the torque arm
        force: wp.array(dtype=vec3)  # gathered per substep
        torque: wp.array(dtype=vec3)
        touching: wp.array(dtype=wp.int32)  # spheres in contact, this substep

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
        items: wp.array(dtype=wp.int32)  # capacity entries a particle
        capacity: int
        head: wp.array(dtype=wp.int32)  # bucket_grid.py: the grid the list was built from
        next_of: wp.array(dtype=wp.int32)
        inv_cell: scalar
        mask: int
        x_built: wp.array(dtype=vec3)  # where the list saw each particle
        half_skin: scalar

    return ArgStructs(ColliderArgs, BodyArgs, SlotArgs, NeighbourArgs)


def fill(struct_type, **values):
    """A struct instance with these fields set."""
    s = struct_type()
    for name, value in values.items():
        setattr(s, name, value)
    return s
