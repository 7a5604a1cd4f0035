"""Sphere colours: by speed (a blue -> teal -> yellow -> red ramp, as the node's markers go from
blue at rest to red) or by body (one palette colour per body id)."""
from __future__ import annotations

import numpy as np

SPEED_RAMP = np.array([[0.13, 0.30, 0.80],   # at rest
                       [0.08, 0.62, 0.74],
                       [0.55, 0.80, 0.35],
                       [0.97, 0.80, 0.18],
                       [0.90, 0.20, 0.10]])  # at vmax and beyond

BODY_PALETTE = np.array([[0.122, 0.467, 0.706], [1.0, 0.498, 0.055], [0.173, 0.627, 0.173],
                         [0.839, 0.153, 0.157], [0.58, 0.404, 0.741], [0.549, 0.337, 0.294],
                         [0.89, 0.467, 0.761], [0.498, 0.498, 0.498], [0.737, 0.741, 0.133],
                         [0.09, 0.745, 0.812]])


def by_speed(speed, vmax: float) -> np.ndarray:
    """(N,) speeds in m/s -> (N,3) RGB; vmax (> 0) is the top of the ramp."""
    if not vmax > 0:
        raise ValueError(f"vmax: must be > 0 m/s, got {vmax}")
    s = np.clip(np.nan_to_num(np.asarray(speed, float) / vmax), 0.0, 1.0) * (len(SPEED_RAMP) - 1)
    i = np.minimum(s.astype(int), len(SPEED_RAMP) - 2)
    f = (s - i)[:, None]
    return ((1.0 - f) * SPEED_RAMP[i] + f * SPEED_RAMP[i + 1]).astype(np.float32)


def by_body(body_ids) -> np.ndarray:
    """(N,) integer body ids -> (N,3) RGB; id < 0 (a free particle) is light grey."""
    ids = np.asarray(body_ids, int)
    out = BODY_PALETTE[np.abs(ids) % len(BODY_PALETTE)].astype(np.float32)
    out[ids < 0] = 0.75
    return out
