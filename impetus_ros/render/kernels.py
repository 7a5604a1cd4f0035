"""Ray casting in Warp, one thread per pixel (valid on the CPU and on CUDA).

A primary ray finds the nearest sphere by walking a coarse occupancy grid over the spheres' box
and, through each occupied cell, marching in steps of one HashGrid cell: at each step a HashGrid
query around the step's midpoint, with the largest radius plus half a step as reach, returns every
sphere that can touch that piece of the ray; the march stops at the first step whose nearest hit
lies inside it (a sphere hit later could not have been missed by an earlier step). Solids (the
boxes, capped cylinders and spheres of rigid bodies and colliders) are intersected exactly in their
own frames, every one by every ray. Triangle meshes (mesh colliders) are wp.Mesh BVHs in world
coordinates, each queried with wp.mesh_query_ray. Spheres, solids, meshes, the control ball and
the floor are lit by one directional light (Lambert + ambient + a small highlight) and a shadow ray
through the same tests; walls are translucent and composited over what lies behind them.
"""
from __future__ import annotations

import warp as wp

INF = wp.constant(1.0e30)
AMBIENT = wp.constant(0.28)
DIFFUSE = wp.constant(0.72)
SPECULAR = wp.constant(0.30)
SHININESS = wp.constant(48.0)
WALL_ALPHA = wp.constant(0.10)
WALL_EDGE_ALPHA = wp.constant(0.55)
WALL_COLOR = wp.constant(wp.vec3(0.82, 0.86, 0.92))
SKY_ZENITH = wp.constant(wp.vec3(0.33, 0.45, 0.64))
SKY_HORIZON = wp.constant(wp.vec3(0.80, 0.83, 0.88))

BACKGROUND = wp.constant(0)
PARTICLE = wp.constant(1)
BALL = wp.constant(2)
FLOOR = wp.constant(3)
SOLID = wp.constant(4)
MESH = wp.constant(5)

SOLID_BOX = wp.constant(0)       # scene.Solid.KINDS order; half = half edge lengths
SOLID_CYLINDER = wp.constant(1)  # half = (radius, radius, half length), axis = local z
SOLID_SPHERE = wp.constant(2)    # half = the semi-axes (one radius thrice for a sphere)


@wp.struct
class Hit:
    t: float
    index: int


@wp.func
def intersect_sphere(o: wp.vec3, d: wp.vec3, c: wp.vec3, r: float, t_min: float) -> float:
    """Distance along the unit ray to where it enters the sphere, INF when it does not (or enters
    before t_min)."""
    oc = o - c
    b = wp.dot(oc, d)
    q = oc - b * d  # centre to the ray's closest point: r^2 - |q|^2 keeps float32 precision far
    disc = r * r - wp.dot(q, q)  # away, where b^2 - (|oc|^2 - r^2) cancels
    if disc < 0.0:
        return INF
    t = -b - wp.sqrt(disc)
    if t > t_min:
        return t
    return INF


@wp.func
def clip_to_box(o: wp.vec3, d: wp.vec3, lo: wp.vec3, hi: wp.vec3) -> wp.vec2:
    """(t_enter, t_exit) of the ray in the box; t_enter > t_exit when it misses."""
    t0 = float(-INF)
    t1 = float(INF)
    for k in range(3):
        if wp.abs(d[k]) < 1.0e-12:
            if o[k] < lo[k] or o[k] > hi[k]:
                return wp.vec2(1.0, 0.0)
        else:
            a = (lo[k] - o[k]) / d[k]
            b = (hi[k] - o[k]) / d[k]
            t0 = wp.max(t0, wp.min(a, b))
            t1 = wp.min(t1, wp.max(a, b))
    return wp.vec2(t0, t1)


@wp.struct
class SolidHit:
    t: float
    index: int
    normal: wp.vec3  # world frame, facing the ray


@wp.struct
class Solids:
    """The boxes, cylinders and spheres (scene.Solid) of one frame, and the box around them all."""
    kinds: wp.array(dtype=int)
    centres: wp.array(dtype=wp.vec3)
    rotations: wp.array(dtype=wp.mat33)  # local -> world
    halves: wp.array(dtype=wp.vec3)
    reaches: wp.array(dtype=float)  # bounding-sphere radius: |half|
    colors: wp.array(dtype=wp.vec3)
    lower: wp.vec3
    upper: wp.vec3


@wp.func
def enter_box(o: wp.vec3, d: wp.vec3, half: wp.vec3, t_min: float) -> wp.vec4:
    """(t, local normal) where the ray (box frame) enters the box centred at the origin; t = INF
    when it misses, or enters before t_min (an origin inside sees nothing: as for spheres)."""
    t0 = float(-INF)
    t1 = float(INF)
    n = wp.vec3(0.0)
    for k in range(3):
        if wp.abs(d[k]) < 1.0e-12:
            if wp.abs(o[k]) > half[k]:
                return wp.vec4(INF, 0.0, 0.0, 0.0)
        else:
            s = wp.sign(d[k])  # the face the ray meets first is the one against it
            near = (-s * half[k] - o[k]) / d[k]
            far = (s * half[k] - o[k]) / d[k]
            if near > t0:
                t0 = near
                n = wp.vec3(0.0)
                n[k] = -s
            t1 = wp.min(t1, far)
    if t0 > t1 or t0 <= t_min:
        return wp.vec4(INF, 0.0, 0.0, 0.0)
    return wp.vec4(t0, n[0], n[1], n[2])


@wp.func
def enter_cylinder(o: wp.vec3, d: wp.vec3, r: float, h: float, t_min: float) -> wp.vec4:
    """(t, local normal) where the ray (cylinder frame: axis z, |z| <= h) enters the capped
    cylinder of radius r; t = INF when it misses or enters before t_min. A convex solid is entered
    once: through the side's near half or through the cap facing the ray."""
    best = wp.vec4(INF, 0.0, 0.0, 0.0)
    a = d[0] * d[0] + d[1] * d[1]
    if a > 1.0e-12:
        b = (o[0] * d[0] + o[1] * d[1]) / a
        qx = o[0] - b * d[0]  # the ray's point nearest the axis (in x y): keeps float32 precision
        qy = o[1] - b * d[1]
        disc = (r * r - qx * qx - qy * qy) / a
        if disc >= 0.0:
            t = -b - wp.sqrt(disc)
            z = o[2] + t * d[2]
            if t > t_min and wp.abs(z) <= h:
                best = wp.vec4(t, (o[0] + t * d[0]) / r, (o[1] + t * d[1]) / r, 0.0)
    if wp.abs(d[2]) > 1.0e-12:
        s = -wp.sign(d[2])  # the cap facing the ray
        t = (s * h - o[2]) / d[2]
        px = o[0] + t * d[0]
        py = o[1] + t * d[1]
        if t > t_min and t < best[0] and px * px + py * py <= r * r:
            best = wp.vec4(t, 0.0, 0.0, s)
    return best


@wp.func
def enter_ellipsoid(o: wp.vec3, d: wp.vec3, half: wp.vec3, t_min: float) -> wp.vec4:
    """(t, local normal) where the ray (its own frame) enters the ellipsoid of semi-axes `half`
    centred at the origin; t = INF when it misses or enters before t_min. In coordinates scaled
    by 1/half it is the unit sphere, met at the same t along the (no longer unit) direction."""
    so = wp.cw_div(o, half)
    sd = wp.cw_div(d, half)
    a = wp.dot(sd, sd)
    b = wp.dot(so, sd) / a
    q = so - b * sd  # as intersect_sphere: the nearest point to the centre keeps the precision
    disc = (1.0 - wp.dot(q, q)) / a
    if disc < 0.0:
        return wp.vec4(INF, 0.0, 0.0, 0.0)
    t = -b - wp.sqrt(disc)
    if t <= t_min:
        return wp.vec4(INF, 0.0, 0.0, 0.0)
    n = wp.normalize(wp.cw_div(so + t * sd, half))  # the gradient of |x / half|^2
    return wp.vec4(t, n[0], n[1], n[2])


@wp.func
def trace_solids(solids: Solids, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float,
                 any_hit: int) -> SolidHit:
    """Nearest solid the ray enters within (t_min, t_max); any one when any_hit != 0.

    A ray that misses the box around them all tries none; one that meets it tries every solid
    (after a bounding-sphere test): right for the dozens of bodies a scene has; thousands would
    want a grid like the spheres'."""
    hit = SolidHit()
    hit.t = t_max
    hit.index = -1
    hit.normal = wp.vec3(0.0, 0.0, 1.0)
    span = clip_to_box(o, d, solids.lower, solids.upper)
    if span[0] > span[1] or span[1] <= t_min or span[0] >= t_max:
        return hit
    kinds = solids.kinds
    centres = solids.centres
    for i in range(kinds.shape[0]):
        half = solids.halves[i]
        reach = solids.reaches[i]
        oc = centres[i] - o
        along = wp.dot(oc, d)
        q = oc - along * d
        if wp.dot(q, q) > reach * reach or along + reach <= t_min or along - reach >= hit.t:
            continue
        rot = solids.rotations[i]  # body -> world; its transpose takes the ray into the solid's frame
        lo = wp.transpose(rot) @ (o - centres[i])
        ld = wp.transpose(rot) @ d
        e = wp.vec4(INF, 0.0, 0.0, 0.0)
        if kinds[i] == SOLID_BOX:
            e = enter_box(lo, ld, half, t_min)
        elif kinds[i] == SOLID_CYLINDER:
            e = enter_cylinder(lo, ld, half[0], half[2], t_min)
        else:
            e = enter_ellipsoid(lo, ld, half, t_min)
        if e[0] < hit.t:
            hit.t = e[0]
            hit.index = i
            hit.normal = rot @ wp.vec3(e[1], e[2], e[3])
            if any_hit != 0:
                return hit
    return hit


@wp.struct
class Meshes:
    """The triangle meshes of one frame: a wp.Mesh id each (world coordinates) and its colour."""
    ids: wp.array(dtype=wp.uint64)
    colors: wp.array(dtype=wp.vec3)


@wp.func
def trace_meshes(meshes: Meshes, o: wp.vec3, d: wp.vec3, t_min: float, t_max: float,
                 any_hit: int) -> SolidHit:
    """Nearest triangle the ray meets within (t_min, t_max); any one when any_hit != 0. Either
    side of a triangle is its outside: the normal is turned to face the ray, so an open mesh or
    one wound either way is lit on the side the camera sees."""
    hit = SolidHit()
    hit.t = t_max
    hit.index = -1
    hit.normal = wp.vec3(0.0, 0.0, 1.0)
    for i in range(meshes.ids.shape[0]):
        q = wp.mesh_query_ray(meshes.ids[i], o, d, hit.t)
        if q.result and q.t > t_min and q.t < hit.t:
            hit.t = q.t
            hit.index = i
            n = q.normal
            if wp.dot(n, d) > 0.0:
                n = -n
            hit.normal = n
            if any_hit != 0:
                return hit
    return hit


@wp.struct
class Occupancy:
    """A coarse dense grid over the spheres' box: 1 where a cell touches a sphere's bounding box.
    Rays skip its empty cells without a HashGrid query (a few far-flung grains make the box big)."""
    cells: wp.array3d(dtype=wp.uint8)
    lower: wp.vec3
    size: float


@wp.func
def cell_of(occ: Occupancy, p: wp.vec3, k: int) -> int:
    return wp.clamp(int(wp.floor((p[k] - occ.lower[k]) / occ.size)), 0, occ.cells.shape[k] - 1)


@wp.kernel
def mark_occupied_cells(centres: wp.array(dtype=wp.vec3), radii: wp.array(dtype=float),
                        occ: Occupancy):
    i = wp.tid()
    r = wp.vec3(radii[i])
    lo = centres[i] - r
    hi = centres[i] + r
    for x in range(cell_of(occ, lo, 0), cell_of(occ, hi, 0) + 1):
        for y in range(cell_of(occ, lo, 1), cell_of(occ, hi, 1) + 1):
            for z in range(cell_of(occ, lo, 2), cell_of(occ, hi, 2) + 1):
                occ.cells[x, y, z] = wp.uint8(1)  # every writer writes the same value


@wp.func
def march_spheres(grid: wp.uint64, centres: wp.array(dtype=wp.vec3), radii: wp.array(dtype=float),
                  reach: float, step: float, occ: Occupancy, o: wp.vec3, d: wp.vec3,
                  t_min: float, t_max: float, any_hit: int) -> Hit:
    """Nearest sphere the ray enters within (t_min, t_max); any one when any_hit != 0.

    A 3-D DDA walks the occupancy cells along the ray; inside an occupied one the ray is queried
    piece by piece. A sphere's hit point lies in a cell its bounding box touches, so no hit is
    skipped, and the walk ends at the first cell whose end is past the nearest hit found."""
    hit = Hit()
    hit.t = t_max
    hit.index = -1
    dims = wp.vec3(float(occ.cells.shape[0]), float(occ.cells.shape[1]), float(occ.cells.shape[2]))
    span = clip_to_box(o, d, occ.lower, occ.lower + dims * occ.size)
    t = wp.max(span[0], t_min)
    t_end = wp.min(span[1], t_max)
    if t >= t_end:
        return hit
    p = o + d * t
    ix = cell_of(occ, p, 0)
    iy = cell_of(occ, p, 1)
    iz = cell_of(occ, p, 2)
    cell = wp.vec3i(ix, iy, iz)
    t_next = wp.vec3(INF)
    t_delta = wp.vec3(INF)
    inc = wp.vec3i(0)
    for k in range(3):
        if d[k] > 1.0e-12:
            inc[k] = 1
            t_delta[k] = occ.size / d[k]
            t_next[k] = (occ.lower[k] + float(cell[k] + 1) * occ.size - o[k]) / d[k]
        elif d[k] < -1.0e-12:
            inc[k] = -1
            t_delta[k] = -occ.size / d[k]
            t_next[k] = (occ.lower[k] + float(cell[k]) * occ.size - o[k]) / d[k]
    while t < t_end:
        axis = int(0)
        if t_next[1] < t_next[axis]:
            axis = 1
        if t_next[2] < t_next[axis]:
            axis = 2
        t_exit = wp.min(t_next[axis], t_end)
        if occ.cells[cell[0], cell[1], cell[2]] != wp.uint8(0):
            ts = t
            while ts < t_exit:
                seg_end = wp.min(ts + step, t_exit)
                mid = o + d * (0.5 * (ts + seg_end))
                query = wp.hash_grid_query(grid, mid, reach + 0.5 * (seg_end - ts))
                j = int(0)
                while wp.hash_grid_query_next(query, j):
                    tj = intersect_sphere(o, d, centres[j], radii[j], t_min)
                    if tj < hit.t:
                        hit.t = tj
                        hit.index = j
                        if any_hit != 0:
                            return hit
                if hit.index >= 0 and hit.t <= seg_end:
                    return hit
                ts = seg_end
        if hit.index >= 0 and hit.t <= t_exit:
            return hit
        t = t_exit
        cell[axis] = cell[axis] + inc[axis]
        if cell[axis] < 0 or cell[axis] >= occ.cells.shape[axis]:
            return hit
        t_next[axis] = t_next[axis] + t_delta[axis]
    return hit


@wp.func
def sky(d: wp.vec3) -> wp.vec3:
    s = wp.clamp(d[2], 0.0, 1.0)
    return SKY_HORIZON * (1.0 - s) + SKY_ZENITH * s


@wp.func
def height_over(plane: wp.vec4, p: wp.vec3) -> float:
    return plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] + plane[3]


@wp.kernel
def trace_pixels(grid: wp.uint64, centres: wp.array(dtype=wp.vec3), radii: wp.array(dtype=float),
                 colors: wp.array(dtype=wp.vec3), count: int, reach: float, step: float,
                 occ: Occupancy,
                 ball_centre: wp.vec3, ball_radius: float, ball_color: wp.vec3,
                 solids: Solids, meshes: Meshes,
                 floor: wp.vec4, has_floor: int, floor_u: wp.vec3, floor_v: wp.vec3,
                 checker: float, fade_centre: wp.vec3, fade_radius: float,
                 planes: wp.array(dtype=wp.vec4), plane_centres: wp.array(dtype=wp.vec3),
                 plane_u: wp.array(dtype=wp.vec3), plane_v: wp.array(dtype=wp.vec3),
                 plane_half: wp.array(dtype=wp.vec2), floor_index: int, wall_top: float,
                 edge: float, eps: float,
                 eye: wp.vec3, forward: wp.vec3, right: wp.vec3, up: wp.vec3,
                 tan_half: float, aspect: float, light: wp.vec3,
                 image: wp.array3d(dtype=wp.uint8), hit_index: wp.array2d(dtype=int),
                 hit_kind: wp.array2d(dtype=int)):
    y, x = wp.tid()
    h = image.shape[0]
    w = image.shape[1]
    sx = (2.0 * (float(x) + 0.5) / float(w) - 1.0) * tan_half * aspect
    sy = (1.0 - 2.0 * (float(y) + 0.5) / float(h)) * tan_half
    d = wp.normalize(forward + sx * right + sy * up)

    # nearest opaque surface
    kind = int(BACKGROUND)
    t_hit = float(INF)
    index = int(-1)
    if count > 0:
        first = march_spheres(grid, centres, radii, reach, step, occ, eye, d, 0.0, INF, 0)
        if first.index >= 0:
            kind = PARTICLE
            t_hit = first.t
            index = first.index
    if ball_radius > 0.0:
        tb = intersect_sphere(eye, d, ball_centre, ball_radius, 0.0)
        if tb < t_hit:
            kind = BALL
            t_hit = tb
    solid_normal = wp.vec3(0.0, 0.0, 1.0)
    if solids.kinds.shape[0] > 0:
        sh = trace_solids(solids, eye, d, 0.0, t_hit, 0)
        if sh.index >= 0:
            kind = SOLID
            t_hit = sh.t
            index = sh.index
            solid_normal = sh.normal
    if meshes.ids.shape[0] > 0:
        mh = trace_meshes(meshes, eye, d, 0.0, t_hit, 0)
        if mh.index >= 0:
            kind = MESH
            t_hit = mh.t
            index = mh.index
            solid_normal = mh.normal
    fn = wp.vec3(floor[0], floor[1], floor[2])
    if has_floor != 0:
        denom = wp.dot(fn, d)
        if denom < 0.0:
            tf = -height_over(floor, eye) / denom
            if tf > 0.0 and tf < t_hit:
                kind = FLOOR
                t_hit = tf

    color = sky(d)
    if kind != BACKGROUND:
        p = eye + d * t_hit
        normal = fn
        base = wp.vec3(0.0)
        shine = float(SPECULAR)
        if kind == PARTICLE:
            normal = wp.normalize(p - centres[index])
            base = colors[index]
        elif kind == BALL:
            normal = wp.normalize(p - ball_centre)
            base = ball_color
        elif kind == SOLID:
            normal = solid_normal
            base = solids.colors[index]
        elif kind == MESH:
            normal = solid_normal
            base = meshes.colors[index]
        else:
            cu = wp.floor(wp.dot(p, floor_u) / checker)
            cv = wp.floor(wp.dot(p, floor_v) / checker)
            odd = float(int(cu + cv) & 1)
            base = wp.vec3(0.62, 0.62, 0.60) * (1.0 - odd) + wp.vec3(0.50, 0.51, 0.52) * odd
            shine = 0.0
        lit = wp.max(wp.dot(normal, light), 0.0)
        if lit > 0.0:  # shadow ray towards the light
            o = p + normal * eps
            if count > 0:
                if march_spheres(grid, centres, radii, reach, step, occ, o, light, 0.0, INF,
                                 1).index >= 0:
                    lit = 0.0
            if ball_radius > 0.0 and kind != BALL:
                if intersect_sphere(o, light, ball_centre, ball_radius, 0.0) < INF:
                    lit = 0.0
            if lit > 0.0 and solids.kinds.shape[0] > 0:
                if trace_solids(solids, o, light, 0.0, INF, 1).index >= 0:
                    lit = 0.0
            if lit > 0.0 and meshes.ids.shape[0] > 0:
                if trace_meshes(meshes, o, light, 0.0, INF, 1).index >= 0:
                    lit = 0.0
        half = wp.normalize(light - d)
        spec = shine * wp.pow(wp.max(wp.dot(normal, half), 0.0), SHININESS) * wp.step(-lit)
        color = base * (AMBIENT + DIFFUSE * lit) + wp.vec3(spec)
        if kind == FLOOR:  # fade into the sky far from the scene
            far = wp.clamp(wp.length(p - fade_centre) / fade_radius, 0.0, 1.0)
            color = color * (1.0 - far * far) + sky(d) * (far * far)

    # translucent walls in front of it, drawn inside the other planes and below wall_top
    for i in range(planes.shape[0]):
        if i != floor_index:
            pl = planes[i]
            denom = pl[0] * d[0] + pl[1] * d[1] + pl[2] * d[2]
            if wp.abs(denom) > 1.0e-9:
                tw = -height_over(pl, eye) / denom
                if tw > 0.0 and tw < t_hit:
                    pw = eye + d * tw
                    rel = pw - plane_centres[i]
                    hs = plane_half[i]
                    margin = wp.min(hs[0] - wp.abs(wp.dot(rel, plane_u[i])),
                                    hs[1] - wp.abs(wp.dot(rel, plane_v[i])))
                    if floor_index >= 0:
                        margin = wp.min(margin, wall_top - height_over(planes[floor_index], pw))
                    for j in range(planes.shape[0]):
                        if j != i:
                            margin = wp.min(margin, height_over(planes[j], pw))
                    if margin >= -eps:
                        alpha = WALL_ALPHA
                        if margin < edge:
                            alpha = WALL_EDGE_ALPHA
                        color = color * (1.0 - alpha) + WALL_COLOR * alpha

    hit_index[y, x] = wp.where(kind == PARTICLE, index, -1)
    hit_kind[y, x] = kind
    for c in range(3):
        v = wp.pow(wp.clamp(color[c], 0.0, 1.0), 1.0 / 2.2)  # display gamma
        image[y, x, c] = wp.uint8(int(v * 255.0 + 0.5))
