"""Whether a triangle mesh has an inside, and its faces wound outward when it has.

A mesh collider's kernel and a mesh body's sphere fill both trust "inside" as the faces' winding
says it; a watertight mesh whose faces disagree, or whose closed part encloses no volume (a
triangle and its reverse), would put "inside" where there is none. Every connected part must be
watertight, orientable and enclose a volume; its faces are then wound consistently (a face wound
against the rest of its part is turned over) and outward.

Pure numpy: trimesh's repair needs networkx and its part-splitting scipy or networkx.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A part whose |volume| is below this fraction of the cube of its largest extent encloses no
# volume (the cube, not the bounding box: a flat part's box has no volume either).
NEGLIGIBLE_VOLUME = 1e-9


class NoInside(ValueError):
    """The mesh has no inside; the message completes "<file> ..." (e.g. "is not a closed surface")."""


@dataclass(frozen=True)
class OutwardMesh:
    faces: np.ndarray  # (T, 3) int64: every part wound consistently and outward
    parts: int  # connected parts (by shared edges)
    inward: tuple[int, ...]  # parts the file wound inward (most of their area), numbered from 0
    volumes: np.ndarray  # (parts,) enclosed volume of each part, m^3 (positive)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Divergence theorem: positive when a closed surface is wound outward."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def orient_outward(vertices, faces) -> OutwardMesh:
    """``faces`` wound outward part by part, or NoInside saying why the mesh has no inside.

    ``vertices`` must be merged (a shared edge shares its vertex indices), as trimesh's processing
    leaves them."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(f) == 0:
        raise NoInside("holds no triangles")
    directed = f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    undirected = np.sort(directed, axis=1)
    order = np.lexsort(undirected.T[::-1])
    first, second = order[0::2], order[1::2]
    if len(order) % 2 or not (np.array_equal(undirected[first], undirected[second])
                              and _each_once(undirected[first])):
        raise NoInside("is not a closed surface (not watertight)")
    face_a, face_b = first // 3, second // 3
    # two faces sharing an edge agree when they run along it in opposite directions
    disagree = np.all(directed[first] == directed[second], axis=1)

    # turned[f]: the face must be turned over to agree with its part. Each face is a pair of
    # nodes (as is, turned over); an edge joins the states that agree across it. A part can be
    # wound consistently exactly when its two states stay apart (else it is one-sided).
    n = len(f)
    off = np.where(disagree, n, 0)
    label = _components(2 * n, np.concatenate([face_a, face_a + n]),
                        np.concatenate([face_b + off, (face_b + n + off) % (2 * n)]))
    as_is, over = label[:n], label[n:]
    part_label = np.minimum(as_is, over)
    part_ids, part = np.unique(part_label, return_inverse=True)
    one_sided = np.flatnonzero(as_is == over)
    if len(one_sided):
        raise NoInside(f"cannot be wound consistently: part {int(part[one_sided[0]])} is a one-sided "
                       f"surface (its faces cannot all face one way)")
    turned = as_is > over

    # keep the winding most of each part's area has in the file
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    parts = len(part_ids)
    area_turned = np.bincount(part, weights=area * turned, minlength=parts)
    area_kept = np.bincount(part, weights=area * ~turned, minlength=parts)
    turned ^= (area_turned > area_kept)[part]
    wound = np.where(turned[:, None], f[:, ::-1], f)

    # each part's volume, about its own centre (no cancellation far from the origin)
    lo = np.full((parts, 3), np.inf)
    hi = np.full((parts, 3), -np.inf)
    corners = v[f]  # (T, 3, 3)
    np.minimum.at(lo, part, corners.min(axis=1))
    np.maximum.at(hi, part, corners.max(axis=1))
    middle = 0.5 * (lo + hi)[part]
    a, b, c = (v[wound[:, k]] - middle for k in range(3))
    volume = np.bincount(part, weights=np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0, minlength=parts)
    reach = (hi - lo).max(axis=1)
    flat = np.flatnonzero(~(np.abs(volume) >= NEGLIGIBLE_VOLUME * reach ** 3))
    if len(flat):
        k = int(flat[0])
        raise NoInside(f"encloses no volume: part {k} of {parts} is closed but holds {abs(volume[k]):.3g} m^3 "
                       f"in a {reach[k]:.3g} m extent (a flat or doubled surface)")
    inward = volume < 0.0
    wound = np.where(inward[part][:, None], wound[:, ::-1], wound)
    return OutwardMesh(wound, parts, tuple(int(k) for k in np.flatnonzero(inward)), np.abs(volume))


def _each_once(edges: np.ndarray) -> bool:
    """No undirected edge (rows sorted, in sorted order) appears in two pairs: no edge has four faces."""
    return len(edges) < 2 or not np.all(edges[1:] == edges[:-1], axis=1).any()


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) a label per node, shared exactly by the nodes the edges (a[i], b[i]) connect: each node
    hooks to the smallest label among its neighbours, and the labels are followed to their roots."""
    label = np.arange(n)
    while True:
        low = np.minimum(label[a], label[b])
        new = label.copy()
        for ends in (a, b, label[a], label[b]):  # the nodes and their roots
            np.minimum.at(new, ends, low)
        while not np.array_equal(jumped := new[new], new):
            new = jumped
        if np.array_equal(new, label):
            return label
        label = new
