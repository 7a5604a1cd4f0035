"""Why a mesh file that the reader could not make triangles of is broken, in the file format's own
terms: a truncated or foreign STL, an OBJ face that refers to a vertex the file does not have.

trimesh reads a broken STL as no triangles and a dangling OBJ index as numpy's IndexError, so the
file is looked at again, only once it has failed, to say what is wrong with it. Each function
returns the message, naming the file, or None where it finds nothing to say.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

_STL_HEADER = 84  # 80 bytes of anything, then the triangle count (uint32, little-endian)
_STL_TRIANGLE = 50  # normal, 3 vertices (12 float32), 2 attribute bytes


def stl_fault(file: Path, max_bytes: int) -> str | None:
    """What is wrong with the STL ``file`` (at most ``max_bytes``), read as trimesh reads one:
    binary when its size is what the header's triangle count needs, else ASCII."""
    with open(file, "rb") as f:
        data = f.read(max_bytes)
    size, head = len(data), data[:_STL_HEADER]
    if b"\0" not in data:  # text: a binary STL's floats hold NUL bytes
        if not head.lstrip().lower().startswith(b"solid"):
            return f"{file} is not an STL: text that does not start with 'solid' as ASCII STL does"
        if b"endsolid" not in data.lower():
            return f"{file} is not a valid STL: ASCII STL with no 'endsolid' (truncated?)"
        return None  # ASCII in form: what the reader said (or that it holds no triangles) stands
    if size < _STL_HEADER:
        return (f"{file} is not an STL: neither ASCII ('solid ...') nor binary ({size:,} bytes, shorter "
                f"than its {_STL_HEADER}-byte header)")
    count = int.from_bytes(head[80:84], "little")
    need = _STL_HEADER + _STL_TRIANGLE * count
    if need == size:
        return None
    if need > max_bytes:  # no mesh file may be that large: the header is not an STL's
        return (f"{file} is not an STL: neither ASCII ('solid ...') nor binary (its header counts {count:,} "
                f"triangles: {need:,} bytes, not {size:,})")
    if size < need:
        return (f"{file} is not a valid STL: a truncated binary STL, {size:,} bytes where the {count:,} "
                f"triangles its header counts need {need:,}")
    return (f"{file} is not a valid STL: a binary STL of {size:,} bytes, {size - need:,} more than the "
            f"{count:,} triangles its header counts need")


_OBJ_LINE = re.compile(rb"^[ \t]*(v|f)[ \t]+([^\r\n]*)", re.M)


def obj_fault(file: Path, max_bytes: int) -> str | None:
    """The first face of the OBJ ``file`` that refers to a vertex the file does not have (OBJ
    numbers vertices from 1 in the order they come; a negative index counts back from the face)."""
    with open(file, "rb") as f:
        data = f.read(max_bytes)
    total = len(re.findall(rb"(?m)^[ \t]*v[ \t]", data))
    before = faces = 0
    for m in _OBJ_LINE.finditer(data):
        if m.group(1) == b"v":
            before += 1
            continue
        faces += 1
        for token in m.group(2).split(b"#")[0].split():
            fault = _vertex_fault(token.split(b"/")[0], before, total)
            if fault:
                line = data.count(b"\n", 0, m.start()) + 1
                return (f"{file}: face {faces:,} (line {line:,}) refers to vertex {fault}; "
                        f"the file has {total:,} vertices")
    return None


def _vertex_fault(token: bytes, before: int, total: int) -> str | None:
    try:
        k = int(token)
    except ValueError:
        return None  # not an index: the reader's own message says so
    if k == 0:
        return "0 (OBJ numbers vertices from 1)"
    if k > total:
        return f"{k:,}"
    if k < 0 and -k > before:
        return f"{k:,} ({-k:,} back), and only {before:,} vertices come before it"
    return None


def fault_in_format(file: Path, max_bytes: int) -> str | None:
    """What is wrong with ``file`` in its format, picked by its suffix as the reader picks it."""
    suffix = os.path.splitext(str(file))[1].lower()
    try:
        if suffix == ".stl":
            return stl_fault(file, max_bytes)
        if suffix == ".obj":
            return obj_fault(file, max_bytes)
    except OSError:  # gone or unreadable since it was read: the reader's own words stand
        return None
    return None
