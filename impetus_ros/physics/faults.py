"""What a step reports when the state can no longer be trusted, in words that name the particle."""
from __future__ import annotations

from . import limits
from .kernels.status import FAULT_NON_FINITE, INT_MAX

NO_FAULT = (INT_MAX, INT_MAX, 0)  # step, particle, kind: as the step kernel's bad[] starts


class SimulationFault(FloatingPointError):
    """The state can no longer be trusted; the message names the step, the particle and why.
    Stepping must stop (a caller may reset)."""


class NonFiniteStateError(SimulationFault):
    """The state became NaN/Inf; names the first step and a particle bad at that step."""


class RunawayStateError(SimulationFault):
    """A finite but absurd speed (past limits.RUNAWAY_SPEED): an instability, not physics."""


def raise_fault(model, fault: tuple, dt_sub: float, stiffness: float):
    """Raise the error for ``fault`` (step, particle id, kind) as read from the device; nothing
    when it holds no fault."""
    step, i, kind = fault
    if step == INT_MAX:
        return
    what = "particle"
    if i < model.count:
        who = f"particle {i}, radius {model.radius[i]:g} m, mass {model.mass[i]:g} kg"
    else:  # a body names its first sphere
        what = "body"
        bodies = model.bodies
        b = int(bodies.sphere_body[i - model.count])
        who = f"body {b}, {bodies.shapes[b].kind}, mass {bodies.mass[b]:g} kg"
    where = f"at step {step} ({who}); dt_sub={dt_sub:.3g} s, stiffness={stiffness:g}"
    if kind == FAULT_NON_FINITE:
        raise NonFiniteStateError(f"non-finite {what} state {where}")
    raise RunawayStateError(f"runaway {what} speed (> {limits.RUNAWAY_SPEED:g} m/s) {where}")
