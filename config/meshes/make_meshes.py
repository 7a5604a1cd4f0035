"""Writes the collider meshes of the example scenes (and the test cube), so they can be remade:

    .venv/bin/python config/meshes/make_meshes.py

scoop.stl: an open-topped box shell, 12 x 10 x 5 cm outside, walls and floor 5 mm, its origin
at the middle of the outer bottom face. bowl.stl: a thick-walled bowl revolved about z, inner
radius 6 cm, wall 8 mm, 4 cm deep, its origin at the middle of the outer bottom. Both closed
(watertight) with outward normals, so they have an inside.
"""
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def box_shell(outer, wall) -> trimesh.Trimesh:
    """An open-topped box: outer bottom, outer sides, a flat rim, inner sides, inner floor."""
    ax, ay, h = outer[0] / 2, outer[1] / 2, outer[2]
    bx, by = ax - wall, ay - wall
    ring = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)  # counter-clockwise from above
    v = np.vstack([np.column_stack([ring * [ax, ay], np.full(4, z)]) for z in (0.0, h)]
                  + [np.column_stack([ring * [bx, by], np.full(4, z)]) for z in (wall, h)])
    ob, ot, inf, it = 0, 4, 8, 12  # first vertex of each ring

    def band(lo, hi):  # quads between two rings of 4, one per side
        return [f for k in range(4) for f in ((lo + k, lo + (k + 1) % 4, hi + (k + 1) % 4),
                                              (lo + k, hi + (k + 1) % 4, hi + k))]
    faces = ([(ob, ob + 2, ob + 1), (ob, ob + 3, ob + 2)]  # outer bottom, facing down
             + band(ob, ot)  # outer sides
             + band(ot, it)  # rim
             + band(it, inf)  # inner sides
             + [(inf, inf + 1, inf + 2), (inf, inf + 2, inf + 3)])  # inner floor, facing up
    return trimesh.Trimesh(v, faces, process=True)


def bowl(inner_radius, wall, depth, arc_points=12, sections=48) -> trimesh.Trimesh:
    """A closed (r, z) profile revolved about z: the outer surface and the inner one are quarter
    ellipses (the inner one spherical-ish, depth deep), joined by a flat rim."""
    t = np.linspace(0.0, np.pi / 2, arc_points)
    top = depth + wall
    outer = np.column_stack([(inner_radius + wall) * np.sin(t), top - top * np.cos(t)])
    inner = np.column_stack([inner_radius * np.sin(t), top - depth * np.cos(t)])[::-1]
    profile = np.vstack([outer, inner])  # (0, 0) out to the rim, back in to (0, wall) on the axis
    return trimesh.creation.revolve(profile, sections=sections)


def outward(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    assert mesh.is_watertight and mesh.is_winding_consistent, "the mesh must be closed, wound alike"
    if mesh.volume < 0.0:  # wound inward
        mesh.invert()
    return mesh


if __name__ == "__main__":
    for name, mesh in (("scoop.stl", box_shell((0.12, 0.10, 0.05), 0.005)),
                       ("bowl.stl", bowl(0.06, 0.008, 0.04))):
        outward(mesh).export(HERE / name)
        print(name, len(mesh.faces), "triangles", f"{mesh.volume * 1e6:.1f} cm^3", mesh.bounds.tolist())
    cube = outward(trimesh.creation.box(extents=(0.1, 0.1, 0.1)))
    cube.export(HERE.parents[1] / "test" / "data" / "cube_mesh.stl")
