"""Values given to the World's setters, checked as strictly as a scene file checks them: real
numbers only (no bools, strings or objects), the right count, finite; quaternions scaled before
they are normalised (so 1e-300 or 1e300 components are a direction, not an overflow)."""
import numbers

import numpy as np


_PLAIN = (float, int, np.float64, np.float32, np.int64, np.int32)  # exactly a float64 each


def _floats(items, what: str) -> np.ndarray:
    try:
        return np.array([float(x) for x in items])
    except OverflowError:  # an integer past the largest float
        raise ValueError(f"{what} must be finite, got {[str(x)[:20] for x in items]}") from None


def vector(value, n: int, what: str) -> np.ndarray:
    """``value`` as a float64 array of ``n`` finite real numbers, or ValueError naming ``what``."""
    fast = None  # a list or tuple of plain numbers, or a float array (a control loop's every call)
    if type(value) in (list, tuple) and len(value) == n and all(type(x) in _PLAIN for x in value):
        fast = _floats(value, what)
    elif type(value) is np.ndarray and value.shape == (n,) and value.dtype.kind == "f":
        fast = value.astype(np.float64)
    if fast is not None:
        if not np.isfinite(fast).all():
            raise ValueError(f"{what} must be finite, got {fast.tolist()}")
        return fast
    try:
        items = list(np.asarray(value, dtype=object).reshape(-1))
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {n} numbers, got {str(value)[:40]!r}") from None
    if np.ndim(value) > 1 or len(items) != n:
        raise ValueError(f"{what} must be {n} numbers, got {str(value)[:40]!r}")
    for k, x in enumerate(items):
        if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
            raise ValueError(f"{what}[{k}] must be a number, got {str(x)[:20]!r}")
    out = _floats(items, what)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{what} must be finite, got {out.tolist()}")
    return out


def unit_quaternion(value, what: str) -> np.ndarray:
    """A finite, non-zero quaternion (x y z w) normalised, or ValueError naming ``what``."""
    q = vector(value, 4, what)
    big = float(np.abs(q).max())
    if big == 0.0:
        raise ValueError(f"{what} must be a finite non-zero quaternion, got {q.tolist()}")
    q = q / big  # scaled first: the norm of 1e300 components would overflow
    return q / np.linalg.norm(q)
