"""The particle budget: a scene's particles (and the spheres of its bodies) are counted and their
host memory checked against what this process can still allocate, before anything is allocated,
so a hostile scene is refused in bounded time and memory (the World checks its device's memory
before it allocates there: ``device_budget``).
"""
from __future__ import annotations

import os

from .. import limits
from .readers import fail


def memory_available() -> int | None:
    """Bytes this process can still allocate: free memory, and its address-space limit."""
    avail = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            pass
    try:  # an address-space limit (ulimit -v) bounds this process below what the machine has
        import resource  # POSIX only: elsewhere the free memory alone is the bound
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/statm") as f:
                used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            left = soft - used - limits.RUNTIME_ADDRESS_SPACE
            avail = left if avail is None else min(avail, left)
    except (ImportError, OSError, ValueError):
        pass
    return avail


def check_particle_budget(count: int, path: str) -> None:
    """Refuses ``count`` particles (naming ``path``) past MAX_PARTICLES or past the host memory left."""
    if count > limits.MAX_PARTICLES:
        fail(path, f"{count:,} particles, more than {limits.MAX_PARTICLES:,}")
    need = count * limits.HOST_BYTES_PER_PARTICLE
    avail = memory_available()
    if avail is not None and need > avail:
        fail(path, f"{count:,} particles need {need / 2 ** 30:.2f} GiB, more than the "
                   f"{max(avail, 0) / 2 ** 30:.2f} GiB of memory available")


def device_budget(count: int, per_particle: int, device: str, free: int | None) -> None:
    """Refuses ``count`` particles whose device arrays (``per_particle`` bytes each) do not fit
    the ``free`` bytes of ``device`` (None: unknown)."""
    need = count * per_particle
    if free is not None and need > free:
        fail("particles", f"{count:,} particles need {need / 2 ** 30:.2f} GiB on {device} "
                          f"({per_particle} B each), more than the {max(free, 0) / 2 ** 30:.2f} GiB free there")
