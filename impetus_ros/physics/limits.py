"""One rule per quantity: the accepted range of every number a scene file, the World API or a node
parameter can set. The scene loader, World's setters and sim_node's parameter descriptors all read
this table, so a value refused in one place is refused in all of them, with the same words.

The bounds are wide enough for any granular scene we can simulate and narrow enough that float32
state cannot overflow and the automatic substep count stays finite (see MAX_SUBSTEPS in world.py).
"""
from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Range:
    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False  # lo itself excluded (a strictly positive quantity)
    hi_open: bool = False  # hi itself excluded (a bound the quantity only approaches)

    def check(self, value: float, name: str) -> float:
        """``value`` as a float, or ValueError saying why not (the name, the rule, a short quote)."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):  # numpy scalars too
            raise ValueError(f"{name} must be a number, got {type(value).__name__}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {v}")
        if (v <= self.lo) if self.lo_open else (v < self.lo):
            raise ValueError(f"{name} must be {'>' if self.lo_open else '>='} {self.lo:g}{self._u}, "
                             f"got {v:.6g}")
        if (v >= self.hi) if self.hi_open else (v > self.hi):
            raise ValueError(f"{name} must be {'<' if self.hi_open else '<='} {self.hi:g}{self._u}, "
                             f"got {v:.6g}")
        return v

    @property
    def _u(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def text(self) -> str:
        """The rule in words, for parameter descriptions and the README."""
        lo = f"{'>' if self.lo_open else '>='} {self.lo:g}"
        return f"{lo} and {'<' if self.hi_open else '<='} {self.hi:g}{self._u}"


# 1e-7 s: a thousand times finer than any contact we resolve; below it real time asks for
# more steps a tick than an integer counts usefully, and sim time stops advancing in float64
DT = Range(1.0e-7, 0.1, "s")
RESTITUTION = Range(0.0, 1.0)
FRICTION = Range(0.0, 10.0)
STIFFNESS = Range(0.0, 1.0e10, "N/m", lo_open=True)  # linear contact's normal stiffness k_n
TANGENTIAL_STIFFNESS_RATIO = Range(0.0, 10.0, lo_open=True)  # linear contact's k_t / k_n
# Hertz-Mindlin contact: 1 kPa (a soft gel) to 10 TPa (past any solid: diamond is ~1.2 TPa)
YOUNGS_MODULUS = Range(1.0e3, 1.0e13, "Pa")
POISSON_RATIO = Range(0.0, 0.5, hi_open=True)  # 0.5: an incompressible solid, no grain
ROLLING_FRICTION = Range(0.0, 1.0)  # rolling-resistance coefficient (EPSD), either contact model
DENSITY = Range(0.0, 1.0e5, "kg/m^3", lo_open=True)
MASS = Range(1.0e-9, 1.0e9, "kg")
RADIUS = Range(1.0e-5, 1.0e3, "m")
GRAVITY_COMPONENT = Range(-1.0e3, 1.0e3, "m/s^2")
COORDINATE = Range(-1.0e4, 1.0e4, "m")  # float32 still resolves a millimetre out here
SPEED = Range(0.0, 1.0e4, "m/s")  # of an initial velocity, and of a kinematic body
ANGULAR_SPEED = Range(0.0, 1.0e6, "rad/s")
MAX_SEPARATION_SPEED = Range(0.0, 1.0e3, "m/s", lo_open=True)
JITTER = Range(0.0, 1.0)  # fraction of the radius

# A state speed past this is a runaway (an instability the limits above could not foresee), not
# physics: an order of magnitude above any speed accepted as input.
RUNAWAY_SPEED = 10.0 * SPEED.hi

# Device names: the scene's world.device, World(device=...) and sim_node's device parameter
DEVICE_NAME = re.compile(r"auto|cpu|cuda(:[0-9]{1,3})?")

# Particles and bodies' spheres of one scene. Device memory bounds it first on any card there is
# (the World checks it); past this some int32 counts would not fit (the cell order's sort keys are
# 2 N, a launch is at most 2^31 threads).
MAX_PARTICLES = 1 << 28
MAX_SLOTS = 1 << 28  # slots-grid cells x slots per cell (1 GiB of int32; the memory check applies too)
MAX_SUBSTEPS = 10000  # per step, automatic or explicit: beyond it a step never ends in practice
# Device arrays a particle needs besides its contact history (contact_history.py counts that):
# both state buffers (~112 B in float32), the model (~24 B), the neighbour list (~150 B at its
# widest: 32 entries, where it was built, the bucket chain; 16 entries among equal spheres), the
# cell order and the outputs' particle-order copies (~70 B), and the bucket table (8-16 B: about
# two buckets a particle, rounded to a power of two); float64 adds ~90 B.
BYTES_PER_PARTICLE = 400

# ---- scene files (read by the scene loader only) ----------------------------------------------
SPACING = Range(RADIUS.lo, 2.0 * COORDINATE.hi, "m")  # of a block lattice (below r: deep overlaps, allowed)
CELL_SIZE = Range(0.0, 2.0 * COORDINATE.hi, "m", lo_open=True)  # of a slots-grid cell
MAX_SEED = 2 ** 32 - 1  # 32 bits: what np.random.seed (and most RNGs' seeding) takes
# Host memory per particle besides the device arrays (on the CPU those are host memory too),
# measured on a CPU run of 1M particles: the scene's float64 columns (~130 B), World's host copies
# (~90 B) and a stats() call (~190 B). Scene files are checked against it before anything is
# built; the World checks its device's memory before it allocates there.
HOST_BYTES_PER_PARTICLE = 450
RUNTIME_ADDRESS_SPACE = 512 << 20  # what Warp maps when it initialises (LLVM for CPU kernels: ~360 MB)
MAX_SCENE_BYTES = 16 << 20  # a scene file is read whole: no larger than this
# YAML nodes a scene file may hold, an alias counting as every node it repeats: bounds the time
# and memory of reading it (~1 s and ~100 MB); enough for ~20k spheres listed one by one.
MAX_SCENE_NODES = 250_000
MAX_SCENE_DEPTH = 32  # nesting levels of a scene file (a valid scene needs 6)

# ---- rigid bodies in scene files (read by the scene loader only) -------------------------------
BODY_SIZE = Range(0.0, 2.0 * COORDINATE.hi, "m", lo_open=True)  # a box edge, a cylinder's radius or length
SPHERE_RADIUS = RADIUS  # of the spheres a body is built from: the particles' rule
MESH_SCALE = Range(0.0, 1.0e6, lo_open=True)
INERTIA = Range(0.0, 1.0e15, "kg m^2", lo_open=True)  # a principal moment given in a scene
MAX_MESH_BYTES = 64 << 20  # a body's mesh file is read whole: no larger than this

# ---- colliders in scene files (read by the scene loader and the collider driver) --------------
MAX_COLLIDERS = 256  # colliders a scene may list (each is tested against every particle)
COLLIDER_SIZE = BODY_SIZE  # a box edge, a capsule's or a cylinder's length
MAX_MESH_TRIANGLES = 1_000_000  # of a collider's mesh (its BVH is built on the device)
# A collider's name: its pose topic is colliders/<name>/pose, so a ROS name token
COLLIDER_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
