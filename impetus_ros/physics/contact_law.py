"""Host-side contact law maths: damping ratio from restitution, stable step of the stiffest contact.

The DEM normal force is a linear spring-dashpot that never pulls (force clamped at zero). For a
linear law the coefficient of restitution does not depend on impact speed, but the clamp ends the
contact early, so the textbook e = exp(-pi*zeta/sqrt(1-zeta^2)) is wrong for it. We use the exact
result for the clamped law (Schwager & Poschel, Phys. Rev. E 2007) and invert it numerically.
"""
from __future__ import annotations

import math


def restitution_of_damping(zeta: float) -> float:
    """Coefficient of restitution of the clamped linear spring-dashpot with damping ratio ``zeta``."""
    if zeta <= 0.0:
        return 1.0
    if abs(zeta - 1.0) < 1e-9:
        zeta = 1.0 + 1e-9
    if zeta < 1.0:  # underdamped: contact ends when k*d + c*d' = 0, before d returns to 0
        w = math.sqrt(1.0 - zeta * zeta)
        t = (math.pi - math.atan2(2.0 * zeta * w, w * w - zeta * zeta)) / w
        return -math.exp(-zeta * t) * (math.cos(w * t) - (zeta / w) * math.sin(w * t))
    s = math.sqrt(zeta * zeta - 1.0)  # overdamped: two real exponents r1 > r2
    r1, r2 = -zeta + s, -zeta - s
    t = math.log((1.0 + 2.0 * zeta * r2) / (1.0 + 2.0 * zeta * r1)) / (r1 - r2)
    return -(r1 * math.exp(r1 * t) - r2 * math.exp(r2 * t)) / (r1 - r2)


ZETA_MAX = 50.0  # restitution below e(50) ~ 1e-2 is reached as closely as this allows


def damping_for_restitution(e: float) -> float:
    """Damping ratio zeta (c = 2*zeta*sqrt(k*m_eff)) that gives restitution ``e`` exactly."""
    if not 0.0 <= e <= 1.0:
        raise ValueError(f"restitution must be in [0, 1], got {e}")
    if e >= 1.0:
        return 0.0
    lo, hi = 0.0, ZETA_MAX
    if restitution_of_damping(hi) >= e:
        return hi
    for _ in range(200):  # e(zeta) decreases monotonically
        mid = 0.5 * (lo + hi)
        if restitution_of_damping(mid) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def contact_duration(stiffness: float, m_eff: float, zeta: float) -> float:
    """Duration of one undisturbed impact (seconds), to say how many steps resolve a contact."""
    w0 = math.sqrt(stiffness / m_eff)
    if zeta >= 1.0:
        return math.pi / w0  # order of magnitude only
    return math.pi / (w0 * math.sqrt(1.0 - zeta * zeta))


def critical_dt(stiffness: float, m_eff: float, zeta: float) -> float:
    """Largest stable step of explicit (symplectic Euler) spring-dashpot integration."""
    w0 = math.sqrt(stiffness / m_eff)
    return 2.0 / w0 * (math.sqrt(1.0 + zeta * zeta) - zeta)
