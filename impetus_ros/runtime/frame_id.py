"""The rule a front end's frame_id obeys: it heads every published message and is the frame
every pose must be in, so it has to name a frame."""
from __future__ import annotations


def frame_id_refusal(frame_id: str) -> str | None:
    """Why ``frame_id`` cannot be a front end's frame, else None. Poses are compared without a
    leading "/" (tf2 drops it), so "/" alone would name no frame either."""
    if not frame_id.strip():
        return "frame_id must not be empty"
    if not frame_id.strip().lstrip("/"):
        return f"frame_id {frame_id!r} names no frame (a leading '/' is dropped, as tf2 does)"
    return None
