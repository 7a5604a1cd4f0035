"""Rigid-body kernels: integrate each body from the contact forces its spheres gathered, and place
its spheres for the next substep.

A body is a rigid set of spheres (Harada, GPU Gems 3 ch. 29). The step kernel treats a body
sphere like a particle when it looks for contacts, but instead of integrating it, adds the
sphere's force and its torque about the body's centre of mass into ``force``/``torque``
(atomics). ``integrate_bodies`` then moves each body and ``place_body_spheres`` writes the
spheres' positions and velocities (v + w x r) into the next state buffer.

Bodies are integrated in their principal frame (the World rotates the scene's body frame into
it once at load), so the inertia is three numbers. The state holds the angular momentum L
(world frame) rather than omega, so without torque L is kept exactly and omega follows from
it. The rotation is a kick (L += torque dt) followed by the free rigid-body flight over dt, split into exact rotations
about the principal axes in the symmetric order x/2 y/2 z y/2 x/2 (Dullweber, Leimkuhler and
McLachlan 1997). Each part rotates exactly, so the angular momentum is kept to round-off and the
energy error stays bounded (the splitting is symplectic): a naive w += I^-1 tau dt in the world
frame misses the gyroscopic term and drifts. A body with equal moments rotates exactly about w.
"""
import functools
from typing import Any

import warp as wp

from .limits import RUNAWAY_SPEED
from .kernel_args import scalar_type
from .kernels.flags import COUNT_MASK, RELEASE_BIT
from .kernels.status import FAULT_NON_FINITE, FAULT_RUNAWAY


@wp.func
def held_to_cap(v_new: Any, lw: Any, q: Any, moments: Any, reach: Any, v_old: Any, w_old: Any,
                v_cap: Any):
    """A released body's (v_new, lw), scaled so that its fastest point (a sphere's centre:
    |v| + |w| reach) ends no faster than v_cap or than it already was, as a released grain's
    speed is held. Each sphere's release is limited for its share of the body's mass, but the
    shares that touched last step need not be the ones touching now (at load, after a teleport),
    and the spheres' pushes add up in the body: only the body can cap what they sum to."""
    top = wp.max(wp.length(v_old) + wp.length(w_old) * reach, v_cap)
    fastest = wp.length(v_new) + wp.length(wp.cw_div(wp.quat_rotate_inv(q, lw), moments)) * reach
    scale = type(v_cap)(1.0)
    if fastest > top:
        scale = top / fastest
    return v_new * scale, lw * scale


@functools.lru_cache(maxsize=None)
def make_body_kernels(precision: str):
    """(integrate_bodies, place_body_spheres) for this precision."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    quat = wp.types.quaternion(scalar)
    zero = scalar(0.0)
    half = scalar(0.5)

    @wp.func
    def turn(q: quat, lb: vec3, moments: vec3, axis: int, h: scalar):
        """Free flight about one principal axis for h: the body turns by L_axis/I_axis * h about
        it (right-multiplied: a body-frame rotation); the body-frame components of the fixed
        world-frame L turn the other way."""
        angle = lb[axis] / moments[axis] * h
        e = vec3(zero, zero, zero)
        e[axis] = scalar(1.0)
        r = wp.quat_from_axis_angle(e, angle)
        return q * r, wp.quat_rotate_inv(r, lb)

    @wp.kernel(module="unique")
    def integrate_bodies(
        x: wp.array(dtype=vec3), q: wp.array(dtype=quat), v: wp.array(dtype=vec3),
        w: wp.array(dtype=vec3), momentum: wp.array(dtype=vec3), inv_mass: wp.array(dtype=scalar),
        moments: wp.array(dtype=vec3), isotropic: wp.array(dtype=wp.int32),
        reach: wp.array(dtype=scalar), first_sphere: wp.array(dtype=wp.int32),
        force: wp.array(dtype=vec3), torque: wp.array(dtype=vec3),
        touching_now: wp.array(dtype=wp.int32), touching: wp.array(dtype=wp.int32),
        axes_inv: wp.array(dtype=quat), q_scene: wp.array(dtype=quat),
        gravity: vec3, dt: scalar, v_cap: scalar, clock: wp.array(dtype=wp.int32),
        bad: wp.array(dtype=wp.int32), travel: wp.array(dtype=scalar),
    ):
        b = wp.tid()
        f = force[b]
        tau = torque[b]
        force[b] = vec3(zero, zero, zero)  # gathered afresh every substep
        torque[b] = vec3(zero, zero, zero)
        gathered = touching_now[b]  # spheres in contact | RELEASE_BIT if one is being released
        touching[b] = gathered & COUNT_MASK
        touching_now[b] = 0
        qb = q[b]
        ip = moments[b]
        v_new = v[b] + (f * inv_mass[b] + gravity) * dt
        lw = momentum[b] + tau * dt  # kick
        if (gathered & RELEASE_BIT) != 0:
            v_new, lw = held_to_cap(v_new, lw, qb, ip, reach[b], v[b], w[b], v_cap)
        q_new = qb
        w_new = vec3(zero, zero, zero)
        if isotropic[b] != 0:
            w_new = wp.cw_div(lw, ip)
            speed = wp.length(w_new)
            if speed * dt > scalar(1.0e-12):
                # exact rotation for constant omega over the step, as for a loose particle
                a = half * speed * dt
                axis = w_new * (wp.sin(a) / speed)
                q_new = wp.normalize(quat(axis[0], axis[1], axis[2], wp.cos(a)) * qb)
        else:
            lb = wp.quat_rotate_inv(qb, lw)
            q_new, lb = turn(q_new, lb, ip, 0, half * dt)
            q_new, lb = turn(q_new, lb, ip, 1, half * dt)
            q_new, lb = turn(q_new, lb, ip, 2, dt)
            q_new, lb = turn(q_new, lb, ip, 1, half * dt)
            q_new, lb = turn(q_new, lb, ip, 0, half * dt)
            q_new = wp.normalize(q_new)
            w_new = wp.quat_rotate(q_new, wp.cw_div(lb, ip))
        x_new = x[b] + v_new * dt
        fault = int(0)
        if not (wp.isfinite(x_new) and wp.isfinite(v_new) and wp.isfinite(w_new)):
            fault = FAULT_NON_FINITE
        elif wp.length(v_new) > scalar(RUNAWAY_SPEED):
            fault = FAULT_RUNAWAY
        if fault != 0:  # named by the body's first sphere (the World turns it back into the body)
            step_index = clock[0]
            first = wp.atomic_min(bad, 0, step_index)
            if step_index <= first:
                wp.atomic_min(bad, 1, first_sphere[b])
                wp.atomic_max(bad, 2, fault)
        x[b] = x_new
        q[b] = q_new
        v[b] = v_new
        w[b] = w_new
        momentum[b] = lw
        q_scene[b] = q_new * axes_inv[b]  # the scene's body frame, for output
        # the fastest sphere centre's step length: what the speed-based substeps follow
        wp.atomic_max(travel, 0, (wp.length(v_new) + wp.length(w_new) * reach[b]) * dt)

    @wp.kernel(module="unique")
    def place_body_spheres(
        x: wp.array(dtype=vec3), q: wp.array(dtype=quat), v: wp.array(dtype=vec3),
        w: wp.array(dtype=vec3), sphere_body: wp.array(dtype=wp.int32),
        offset: wp.array(dtype=vec3), first: int, inv_mass: wp.array(dtype=scalar),
        touching: wp.array(dtype=wp.int32), spin: wp.array(dtype=scalar),
        x_out: wp.array(dtype=vec3), v_out: wp.array(dtype=vec3), w_out: wp.array(dtype=vec3),
        q_out: wp.array(dtype=quat), inv_mass_out: wp.array(dtype=scalar),
        inv_mass_t: wp.array(dtype=scalar),
    ):
        s = wp.tid()
        b = sphere_body[s]
        qb = q[b]
        arm = wp.quat_rotate(qb, offset[s])
        wb = w[b]
        i = first + s
        x_out[i] = x[b] + arm
        v_out[i] = v[b] + wp.cross(wb, arm)  # the rigid velocity field at the sphere's centre
        w_out[i] = wb
        q_out[i] = qb
        # The spheres that touched last step share the body's mass: each contact is damped (and
        # its hard core bounces) for its share of the load, so a flat impact keeps the
        # restitution; and friction's stick limit, plus the turn about the sphere's own centre,
        # together stops the body's slip in one step.
        im = scalar(wp.max(touching[b], 1)) * inv_mass[b]
        inv_mass_out[i] = im
        inv_mass_t[i] = im + spin[s]

    return integrate_bodies, place_body_spheres
