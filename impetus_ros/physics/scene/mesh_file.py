"""A triangle mesh file (STL, OBJ, or any format trimesh reads) as checked vertices and triangles,
read the same way for a collider and for a body: a closed mesh comes back wound outward part by
part (a face or a part the file winds inward is turned), an open one as the file has it.

Refusals raise MeshError naming the mesh key at fault (``file`` or ``scale``) and saying what is
wrong: what the path is when it is not a file, the format's fault when the reader finds no
triangles, which face refers to a vertex that is not there.
"""
from __future__ import annotations

import contextlib
import contextvars
import errno
import io
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import limits
from .closed_mesh import NoInside, orient_outward
from .mesh_faults import fault_in_format
from .readers import quote


class MeshError(ValueError):
    """A mesh file refused: ``key`` is the mesh key at fault, ``reason`` the words for the user."""

    def __init__(self, key: str, reason: str):
        super().__init__(f"{key}: {reason}")
        self.key, self.reason = key, reason


@dataclass(frozen=True)
class MeshFile:
    vertices: np.ndarray  # (V, 3) float64, scaled, shared edges merged
    faces: np.ndarray  # (T, 3) int64: wound outward where closed
    closed: bool  # has an inside: watertight, each part wound one way around a volume
    why_open: str  # "" when closed; else completes "<file> ...", e.g. "is not a closed surface (...)"


# {absolute path: the file's bytes} a saved world carries: read instead of the files (embedded)
_EMBEDDED: contextvars.ContextVar[dict | None] = contextvars.ContextVar("embedded_meshes", default=None)


@contextlib.contextmanager
def embedded(files: dict[str, bytes]):
    """Within it, a mesh file named in ``files`` (by its absolute path) is read from its bytes
    there, not from the disk: a saved world's meshes as they were when it was saved."""
    token = _EMBEDDED.set(dict(files))
    try:
        yield
    finally:
        _EMBEDDED.reset(token)


def read_mesh(file: Path, scale: float = 1.0) -> MeshFile:
    """The mesh in ``file`` times ``scale``, checked, or MeshError saying why not."""
    import trimesh  # only scenes with meshes pay for it

    file = Path(file)
    data = (_EMBEDDED.get() or {}).get(str(file))
    size = len(data) if data is not None else _regular_file_size(file)
    if size > limits.MAX_MESH_BYTES:
        raise MeshError("file", f"{file} is {size / 2 ** 20:.1f} MiB, more than the "
                                f"{limits.MAX_MESH_BYTES >> 20} MiB a mesh may be")
    source = str(file) if data is None else io.BytesIO(data)
    kind = None if data is None else file.suffix.lstrip(".").lower()
    try:  # unprocessed: processing would drop non-finite vertices silently
        mesh = trimesh.load(source, file_type=kind, force="mesh", process=False)
    except Exception as exc:  # a reader's own error, whatever its type: the file is the fault
        raise MeshError("file", (data is None and fault_in_format(file, limits.MAX_MESH_BYTES))
                        or f"cannot read {file} as a mesh: {_short(exc)}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError("file", (data is None and fault_in_format(file, limits.MAX_MESH_BYTES))
                        or f"{file} holds no triangles")
    vertices, faces = _checked_arrays(file, mesh.vertices, mesh.faces)
    scaled = vertices * scale
    reach = float(np.abs(scaled).max())
    if reach > limits.COORDINATE.hi:
        raise MeshError("scale", f"puts a vertex of {file} {reach:.3g} m from the mesh's origin, "
                                 f"farther than {limits.COORDINATE.hi:g} m")
    merged = trimesh.Trimesh(scaled, faces, process=True)  # shared edges found
    try:  # outward normals are what "inside" is measured by
        outward = orient_outward(merged.vertices, merged.faces)
    except NoInside as exc:  # not watertight, one-sided, or a closed part holding no volume
        return MeshFile(np.asarray(merged.vertices), np.asarray(merged.faces, dtype=np.int64), False, str(exc))
    return MeshFile(np.asarray(merged.vertices), outward.faces, True, "")


def _regular_file_size(file: Path) -> int:
    """The size of ``file``, or MeshError saying what the path is when it is not a regular file."""
    try:
        st = os.stat(file)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise MeshError("file", f"{file} is a symlink loop (it never reaches a file)") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise MeshError("file", f"no such file: {file}") from None
        raise MeshError("file", f"cannot read {file} ({exc.strerror or exc})") from None
    except ValueError:  # a NUL in the path
        raise MeshError("file", f"no such file: {quote(str(file))} (the name holds a NUL byte)") from None
    if stat.S_ISDIR(st.st_mode):
        raise MeshError("file", f"{file} is a directory, not a mesh file")
    if not stat.S_ISREG(st.st_mode):
        raise MeshError("file", f"{file} is not a regular file (a device, pipe or socket), not a mesh file")
    return st.st_size


def _checked_arrays(file: Path, vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (float64) and faces (int64) as the reader gave them: few enough triangles, every
    vertex finite, every face's vertex there."""
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) > limits.MAX_MESH_TRIANGLES:
        raise MeshError("file", f"{file} has {len(faces):,} triangles, more than {limits.MAX_MESH_TRIANGLES:,}")
    vertices = np.asarray(vertices, dtype=np.float64)
    finite = np.isfinite(vertices).all(axis=1)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        raise MeshError("file", f"{file}: vertex {row} is not finite ({quote(vertices[row].tolist())})")
    dangling = (faces < 0) | (faces >= len(vertices))
    if dangling.any():  # a reader that kept an index its file does not have
        t, k = np.unravel_index(int(np.flatnonzero(dangling)[0]), faces.shape)
        raise MeshError("file", f"{file}: triangle {t:,} refers to vertex {faces[t, k]:,}; the mesh has "
                                f"{len(vertices):,} vertices")
    return vertices, faces


def _short(exc: Exception) -> str:
    text = str(exc) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."
