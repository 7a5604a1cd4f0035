"""Renderer: SceneFrame + Camera -> an RGB picture (H, W, 3) uint8, on the CPU or a CUDA device."""
from __future__ import annotations

import math

import numpy as np
import warp as wp

from impetus_ros.physics.neighbours.buckets import hash_dim_for
from impetus_ros.warp_setup import init_warp

from .camera import Camera
from .kernels import (BACKGROUND, BALL, FLOOR, MESH, PARTICLE, SOLID, Meshes, Occupancy, Solids,
                      mark_occupied_cells, trace_pixels)
from .scene import SceneFrame, Solid, TriangleMesh

OCCUPANCY_CELLS = 64  # per axis at most: rays skip empty space in steps of 1/64 of the box
LIGHT = np.array([0.45, -0.35, 0.82])  # towards the light: high, from the camera's left
# What a pixel shows, as surface_at_pixels numbers it.
SURFACES = {"background": int(BACKGROUND), "particle": int(PARTICLE), "ball": int(BALL),
            "floor": int(FLOOR), "solid": int(SOLID), "mesh": int(MESH)}


def floor_of(planes) -> int:
    """Index of the plane drawn as the floor (its normal within ~25 degrees of +z), -1 if none."""
    ups = [i for i, p in enumerate(planes) if p.normal[2] > 0.9]
    return max(ups, key=lambda i: planes[i].normal[2]) if ups else -1


def nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, near x (the floor's checker size)."""
    e = 10.0 ** math.floor(math.log10(x))
    return min((1.0, 2.0, 5.0, 10.0), key=lambda m: abs(m * e - x)) * e


def occupancy_grid(lo, hi, step: float, centres: wp.array, radii: wp.array, n: int, device) -> Occupancy:
    """The coarse grid over the box [lo, hi] marking the cells the first n spheres touch (one
    empty cell for n = 0): at most OCCUPANCY_CELLS a side, no cell smaller than ``step``."""
    occ = Occupancy()
    if not n:
        occ.size = 1.0
        occ.lower = wp.vec3(0.0)
        occ.cells = wp.zeros((1, 1, 1), dtype=wp.uint8, device=device)
        return occ
    extent = np.maximum(np.asarray(hi, float) - np.asarray(lo, float), 1e-9)
    occ.size = max(step, float(extent.max()) / OCCUPANCY_CELLS)
    dims = np.clip(np.ceil(extent / occ.size).astype(int), 1, OCCUPANCY_CELLS)
    occ.lower = wp.vec3(*lo)
    occ.cells = wp.zeros(tuple(int(v) for v in dims), dtype=wp.uint8, device=device)
    wp.launch(mark_occupied_cells, dim=n, inputs=[centres, radii, occ], device=device)
    return occ


def solids_struct(shown, device) -> Solids:
    """Boxes, cylinders and ellipsoids (scene.Solid) as the kernels read them."""
    def arr(rows, dtype):
        return wp.array(np.asarray(rows, np.float32), dtype=dtype, device=device)
    solids = Solids()
    solids.kinds = wp.array(np.array([Solid.KINDS.index(b.kind) for b in shown], np.int32),
                            dtype=int, device=device)
    solids.centres = arr([b.centre for b in shown] or np.zeros((0, 3)), wp.vec3)
    solids.rotations = arr([b.rotation for b in shown] or np.zeros((0, 3, 3)), wp.mat33)
    solids.halves = arr([b.scale / 2.0 for b in shown] or np.zeros((0, 3)), wp.vec3)
    solids.reaches = arr([np.linalg.norm(b.scale / 2.0) for b in shown], float)
    solids.colors = arr([b.color for b in shown] or np.zeros((0, 3)), wp.vec3)
    around = [(b.centre - b.half_extent(), b.centre + b.half_extent()) for b in shown]
    solids.lower = wp.vec3(*(np.min([lo for lo, _ in around], axis=0) if shown else np.zeros(3)))
    solids.upper = wp.vec3(*(np.max([hi for _, hi in around], axis=0) if shown else np.zeros(3)))
    return solids


class MeshCache:
    """A wp.Mesh for each of a frame's triangle meshes, kept between frames: built when a mesh's
    triangles first show up, refitted when only its pose changed, left alone when neither did
    (one frame after another holds the same mesh collider, moving or not)."""

    def __init__(self, device):
        self.device = device
        self._entries: dict[tuple[int, int], tuple[bytes, wp.Mesh]] = {}

    def ids(self, meshes: list[TriangleMesh]) -> list[int]:
        """The wp.Mesh id of each non-empty mesh, in order; meshes no longer shown are dropped."""
        kept, out = {}, []
        for i, m in enumerate(meshes):
            if not len(m.corners):
                continue
            key = (i, hash(m.corners.tobytes()))  # the slot and its triangles
            pose = m.centre.tobytes() + m.rotation.tobytes()
            entry = self._entries.get(key)
            if entry is None:
                points = wp.array(m.world_corners().astype(np.float32), dtype=wp.vec3,
                                  device=self.device)
                indices = wp.array(np.arange(len(m.corners), dtype=np.int32), dtype=int,
                                   device=self.device)
                entry = (pose, wp.Mesh(points=points, indices=indices))
            elif entry[0] != pose:
                entry[1].points.assign(m.world_corners().astype(np.float32))
                entry[1].refit()
                entry = (pose, entry[1])
            kept[key] = entry
            out.append(entry[1].id)
        self._entries = kept
        return out


class Renderer:
    """Reuses its grid and image between frames of one size; `render` returns a new numpy array.

    `extent` (lower, upper) is the region the movie shows: it sizes the floor's checker and fade
    and caps the walls' height; by default each frame's own bounds."""

    def __init__(self, width: int, height: int, device: str = "cpu", extent=None):
        init_warp(library=True)  # quiet, as the World starts it
        self.device = wp.get_device(device)
        self.width, self.height = int(width), int(height)
        self.extent = None if extent is None else (np.asarray(extent[0], float),
                                                    np.asarray(extent[1], float))
        self.image = wp.zeros((self.height, self.width, 3), dtype=wp.uint8, device=self.device)
        self.hits = wp.zeros((self.height, self.width), dtype=int, device=self.device)
        self.surfaces = wp.zeros((self.height, self.width), dtype=int, device=self.device)
        self._grid = None
        self._grid_dim = 0
        self._meshes = MeshCache(self.device)

    def _grid_for(self, count: int) -> wp.HashGrid:
        dim = hash_dim_for(count)
        if self._grid is None or dim != self._grid_dim:
            self._grid = wp.HashGrid(dim, dim, dim, device=self.device)
            self._grid_dim = dim
        return self._grid

    def render(self, frame: SceneFrame, camera: Camera) -> np.ndarray:
        if (camera.width, camera.height) != (self.width, self.height):
            raise ValueError(f"camera size {camera.width}x{camera.height} differs from the "
                             f"renderer's {self.width}x{self.height}")
        dev = self.device
        n = len(frame.positions)
        ok = np.all(np.isfinite(frame.positions), axis=1) if n else np.zeros(0, bool)
        positions, radii, colors = frame.positions[ok], frame.radii[ok], frame.colors[ok]
        n = len(positions)
        reach = float(radii.max()) if n else 0.0
        step = 2.0 * reach if n else 1.0
        grid = self._grid_for(n)
        centres = wp.array(positions if n else np.zeros((1, 3), np.float32), dtype=wp.vec3,
                           device=dev)
        radii_wp = wp.array(radii if n else np.ones(1, np.float32), dtype=float, device=dev)
        if n:
            grid.build(centres, step)
        occ = self._occupancy(positions, centres, radii_wp, reach, step)
        bounds = frame.bounds()
        lower, upper = self.extent or bounds or (np.zeros(3) - 1.0, np.zeros(3) + 1.0)
        size = float(np.linalg.norm(upper - lower)) or 1.0

        planes = frame.planes
        fi = floor_of(planes)
        floor = planes[fi] if fi >= 0 else None
        plane_rows = np.array([[*p.normal, p.offset] for p in planes] or [[0, 0, 1, 0]], np.float32)
        forward, right, up = camera.basis()
        ball = frame.ball
        light = LIGHT / np.linalg.norm(LIGHT)
        wall_top = (float(upper @ floor.normal + floor.offset) + 0.1 * size) if floor else 0.0

        arr = self._array
        solids = self._solids(frame.solids)
        meshes = Meshes()
        mesh_ids = self._meshes.ids(frame.meshes)
        meshes.ids = wp.array(np.array(mesh_ids, np.uint64), dtype=wp.uint64, device=dev)
        meshes.colors = arr([m.color for m in frame.meshes if len(m.corners)] or np.zeros((0, 3)),
                            wp.vec3)

        wp.launch(trace_pixels, dim=(self.height, self.width), device=dev, inputs=[
            grid.id, centres, radii_wp, arr(colors if n else [[0, 0, 0]], wp.vec3),
            n, reach, step, occ,
            wp.vec3(*(ball.centre if ball else (0, 0, 0))), float(ball.radius if ball else 0.0),
            wp.vec3(*(ball.color if ball else (0, 0, 0))),
            solids, meshes,
            wp.vec4(*plane_rows[fi]) if floor else wp.vec4(0, 0, 1, 0), int(floor is not None),
            wp.vec3(*(floor.axes[0] if floor else (1, 0, 0))),
            wp.vec3(*(floor.axes[1] if floor else (0, 1, 0))),
            nice_step(size / 12.0), wp.vec3(*((lower + upper) / 2)), 2.0 * size,
            arr(plane_rows[:len(planes)] if planes else np.zeros((0, 4)), wp.vec4),
            arr([p.centre for p in planes] or np.zeros((0, 3)), wp.vec3),
            arr([p.axes[0] for p in planes] or np.zeros((0, 3)), wp.vec3),
            arr([p.axes[1] for p in planes] or np.zeros((0, 3)), wp.vec3),
            arr([p.half_size for p in planes] or np.zeros((0, 2)), wp.vec2),
            fi, wall_top, 0.0025 * size, 1e-5 * size,
            wp.vec3(*camera.eye), wp.vec3(*forward), wp.vec3(*right), wp.vec3(*up),
            camera.tan_half_fov, camera.aspect, wp.vec3(*light), self.image, self.hits,
            self.surfaces])
        self._shown = np.flatnonzero(ok)
        return self.image.numpy().copy()  # on the CPU numpy() is a view the next frame overwrites

    def _array(self, rows, dtype) -> wp.array:
        return wp.array(np.asarray(rows, np.float32), dtype=dtype, device=self.device)

    def _occupancy(self, positions, centres, radii_wp, reach: float, step: float) -> Occupancy:
        """The coarse grid of cells that hold a sphere, which rays cross in big steps elsewhere."""
        n = len(positions)
        if not n:
            return occupancy_grid(np.zeros(3), np.ones(3), step, centres, radii_wp, 0, self.device)
        return occupancy_grid(positions.min(axis=0) - reach, positions.max(axis=0) + reach, step,
                              centres, radii_wp, n, self.device)

    def _solids(self, shown) -> Solids:
        return solids_struct(shown, self.device)

    def sphere_at_pixels(self) -> np.ndarray:
        """(H, W) index into the last frame's spheres of the one each pixel shows, -1 for none."""
        hits = self.hits.numpy()
        return np.where(hits >= 0, self._shown[np.maximum(hits, 0)], -1)

    def surface_at_pixels(self) -> np.ndarray:
        """(H, W) what each pixel of the last frame shows: one of SURFACES' values."""
        return self.surfaces.numpy().copy()
