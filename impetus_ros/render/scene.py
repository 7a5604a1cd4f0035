"""What one picture shows: spheres (particles, and the spheres of rigid bodies drawn as spheres),
solids (the boxes, cylinders and spheres of rigid bodies and colliders), triangle meshes (mesh
colliders), the control ball, and the collider planes. Plain arrays, so any reader (a bag, a live
world) can fill it."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Ball:
    centre: np.ndarray   # (3,)
    radius: float
    color: tuple[float, float, float] = (1.0, 0.45, 0.12)


@dataclass
class Solid:
    """A box, a capped cylinder whose axis is its local z, or a sphere (an ellipsoid when its
    scale is uneven), as RViz draws a CUBE, CYLINDER or SPHERE marker: `scale` is the box's edge
    lengths, (2r, 2r, length) for a cylinder, the diameters along the local axes for a sphere."""
    kind: str            # "box" | "cylinder" | "sphere"
    centre: np.ndarray   # (3,)
    rotation: np.ndarray # (3,3) local -> world
    scale: np.ndarray    # (3,)
    color: tuple[float, float, float]  # linear RGB in [0, 1]

    KINDS = ("box", "cylinder", "sphere")

    def __post_init__(self):
        if self.kind not in self.KINDS:
            raise ValueError(f"solid kind: must be box, cylinder or sphere, got {self.kind!r}")
        self.centre = np.asarray(self.centre, float).reshape(3)
        self.rotation = np.asarray(self.rotation, float).reshape(3, 3)
        self.scale = np.asarray(self.scale, float).reshape(3)

    def half_extent(self) -> np.ndarray:
        """Half the world-axis box around it (the box's, also bounding the cylinder; the
        ellipsoid's own)."""
        half = self.scale / 2.0
        if self.kind == "sphere":
            return np.sqrt((self.rotation * half) ** 2 @ np.ones(3))
        return np.abs(self.rotation) @ half


@dataclass
class TriangleMesh:
    """Triangles as RViz draws a TRIANGLE_LIST marker: `corners` (3T, 3) are the triangles' corners,
    three a triangle, in the mesh's own frame, placed at `centre` turned by `rotation`."""
    corners: np.ndarray  # (3T, 3)
    centre: np.ndarray   # (3,)
    rotation: np.ndarray # (3,3) local -> world
    color: tuple[float, float, float]  # linear RGB in [0, 1]

    def __post_init__(self):
        self.corners = np.asarray(self.corners, float).reshape(-1, 3)
        if len(self.corners) % 3:
            raise ValueError(f"mesh corners: must come three a triangle, got {len(self.corners)}")
        self.centre = np.asarray(self.centre, float).reshape(3)
        self.rotation = np.asarray(self.rotation, float).reshape(3, 3)

    def world_corners(self) -> np.ndarray:
        return self.corners @ self.rotation.T + self.centre

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        if not len(self.corners):
            return None
        x = self.world_corners()
        return x.min(axis=0), x.max(axis=0)


@dataclass
class Plane:
    """n·x + offset = 0, solid below; drawn as the rectangle `centre ± half_size` along `axes`
    (the RViz CUBE the node publishes for it)."""
    normal: np.ndarray   # (3,) unit
    offset: float
    centre: np.ndarray   # (3,)
    axes: np.ndarray     # (2,3) unit vectors in the plane
    half_size: tuple[float, float]

    @classmethod
    def from_normal(cls, normal, offset: float, half_size=(1.0, 1.0)) -> "Plane":
        n = np.asarray(normal, float)
        n = n / np.linalg.norm(n)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(n, helper)
        u /= np.linalg.norm(u)
        return cls(n, float(offset), -offset * n, np.stack([u, np.cross(n, u)]), tuple(half_size))


@dataclass
class SceneFrame:
    time: float
    positions: np.ndarray                    # (N,3)
    radii: np.ndarray                        # (N,)
    colors: np.ndarray                       # (N,3) linear RGB in [0, 1]
    ball: Ball | None = None
    planes: list[Plane] = field(default_factory=list)
    solids: list[Solid] = field(default_factory=list)
    meshes: list[TriangleMesh] = field(default_factory=list)

    def __post_init__(self):
        n = len(self.positions)
        self.positions = np.asarray(self.positions, np.float32).reshape(n, 3)
        self.radii = np.broadcast_to(np.asarray(self.radii, np.float32), (n,)).copy()
        self.colors = np.asarray(self.colors, np.float32).reshape(n, 3)

    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The box around every sphere, solid, mesh and the ball; None when there is nothing to
        show."""
        lows, highs = [], []
        if len(self.positions):
            lows.append((self.positions - self.radii[:, None]).min(axis=0))
            highs.append((self.positions + self.radii[:, None]).max(axis=0))
        if self.ball is not None:
            lows.append(self.ball.centre - self.ball.radius)
            highs.append(self.ball.centre + self.ball.radius)
        for solid in self.solids:
            lows.append(solid.centre - solid.half_extent())
            highs.append(solid.centre + solid.half_extent())
        for box in filter(None, (m.bounds() for m in self.meshes)):
            lows.append(box[0])
            highs.append(box[1])
        if not lows:
            return None
        return np.min(lows, axis=0), np.max(highs, axis=0)
