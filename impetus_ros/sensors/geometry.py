"""What sensors see of a World, on its device: every sphere (grains and bodies' spheres, straight
from the step's arrays), the colliders as exact solids and triangle meshes, and the planes.

Built once per state (World.state_version) and shared by every sensor that renders it. No host
pass over the spheres: they are copied to float32 and boxed on the device; six floats (their box)
come back to size the occupancy grid.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from impetus_ros.physics import quaternions
from impetus_ros.physics.neighbours.buckets import hash_dim_for
from impetus_ros.render.kernels import Meshes
from impetus_ros.render.renderer import MeshCache, occupancy_grid, solids_struct
from impetus_ros.render.scene import Solid, TriangleMesh
from impetus_ros.wire.collider_markers import shape_parts
from impetus_ros.wire.marker_types import CUBE, CYLINDER, SPHERE

from .kernels import Spheres, gather_spheres

GATHER_THREADS = 65536  # the spheres' copy and box: enough threads to fill a GPU, few atomics
_SOLID_KIND = {SPHERE: "sphere", CUBE: "box", CYLINDER: "cylinder"}
_GREY = (0.5, 0.5, 0.5)  # the render structs carry a colour; a depth ray ignores it


class WorldGeometry:
    def __init__(self, world):
        self.world = world
        self.device = world.device
        self._version = None
        n = world.sphere_slots
        dev = self.device
        self._centres = wp.zeros(max(n, 1), dtype=wp.vec3, device=dev)
        self._radii = wp.zeros(max(n, 1), dtype=float, device=dev)
        self._bounds = wp.zeros(6, dtype=float, device=dev)
        self._grid = wp.HashGrid(*(hash_dim_for(n),) * 3, device=dev)
        self._meshes = MeshCache(dev)
        self._colliders_at = None  # the collider poses the solids and meshes were built for
        self._collider_box = ([], [])
        self.reach = world.r_max
        self.spheres = self.solids = self.meshes = self.planes = None
        self.upper = self.lower = np.zeros(3)

    def current(self) -> "WorldGeometry":
        """Itself, as the world is now: the spheres rebuilt if the world stepped since, the
        colliders (a handful, posed from outside between steps too) if one moved since."""
        if self._version != self.world.state_version:
            self._sphere_box = self._build_spheres()
            self._version = self.world.state_version
        self._build_rest(*self._sphere_box)
        return self

    def invalidate(self):
        """Build the spheres again at the next current() (a benchmark timing the build)."""
        self._version = None

    def _build_spheres(self) -> tuple[list, list]:
        world, dev = self.world, self.device
        x, radius = world.sphere_arrays()
        n = x.shape[0]
        s = Spheres()
        s.count, s.reach = n, self.reach
        s.step = 2.0 * self.reach if n else 1.0
        s.centres, s.radii = self._centres, self._radii
        lo = hi = np.zeros(3)
        if n:
            self._bounds.fill_(-3.0e38)
            threads = min(n, GATHER_THREADS)
            wp.launch(gather_spheres, dim=threads, inputs=[x, radius, n, threads, self._centres, self._radii,
                                                           self._bounds], device=dev)
            b = self._bounds.numpy()
            lo, hi = -b[:3], b[3:]
            self._grid.build(self._centres, s.step)
        s.occ = occupancy_grid(lo, hi, s.step, self._centres, self._radii, n, dev)
        s.grid = self._grid.id
        self.spheres = s
        return ([lo], [hi]) if n else ([], [])

    def _build_rest(self, sphere_lows: list, sphere_highs: list):
        poses = tuple(np.concatenate(self.world.collider_pose(spec.name)).tobytes()
                      for spec in self.world.collider_specs)
        if poses != self._colliders_at:
            self._build_colliders()
            self._colliders_at = poses
        lows = list(sphere_lows) + self._collider_box[0]
        highs = list(sphere_highs) + self._collider_box[1]
        self.lower = np.min(lows, axis=0) if lows else np.zeros(3)
        self.upper = np.max(highs, axis=0) if highs else np.zeros(3)

    def _build_colliders(self):
        """The solids, meshes and planes as the kernels read them, and the colliders' box."""
        dev = self.device
        lows, highs = [], []
        solids, meshes = self._colliders()
        for part in [*solids, *meshes]:
            box = (part.centre - part.half_extent(), part.centre + part.half_extent()) \
                if isinstance(part, Solid) else part.bounds()
            if box is not None:
                lows.append(box[0])
                highs.append(box[1])
        self._collider_box = (lows, highs)
        self.solids = solids_struct(solids, dev)
        self.meshes = Meshes()
        self.meshes.ids = wp.array(np.array(self._meshes.ids(meshes), np.uint64), dtype=wp.uint64, device=dev)
        self.meshes.colors = wp.array(np.zeros((len(self.meshes.ids), 3), np.float32), dtype=wp.vec3, device=dev)
        rows = np.asarray(self.world.planes, np.float32).reshape(-1, 4)  # a scene's planes never move
        self.planes = wp.array(rows, dtype=wp.vec4, device=dev)

    def _colliders(self) -> tuple[list[Solid], list[TriangleMesh]]:
        """Each collider at its pose now: spheres, boxes and cylinders as solids (a capsule as its
        cylinder and two end spheres), meshes as triangles."""
        world = self.world
        solids, meshes = [], []
        for spec in world.collider_specs:
            x, q = world.collider_pose(spec.name)
            for mtype, pose, scale, points in shape_parts(spec, x, q):
                rot = quaternions.to_matrix(np.asarray(pose[3:], float))
                if mtype in _SOLID_KIND:
                    solids.append(Solid(_SOLID_KIND[mtype], pose[:3], rot, scale, _GREY))
                else:
                    meshes.append(TriangleMesh(points, pose[:3], rot, _GREY))
        return solids, meshes
