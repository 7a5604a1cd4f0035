"""The card's copy bandwidth and the bytes a step moves per particle: what a step's rate is
measured against (bytes per particle x particle-steps/s over the copy kernel's bytes/s)."""
import time

import warp as wp

from impetus_ros.physics import World


@wp.kernel
def copy_vec4(src: wp.array(dtype=wp.vec4), dst: wp.array(dtype=wp.vec4)):
    i = wp.tid()
    dst[i] = src[i]


def copy_bandwidth(device, mbytes: int = 256, reps: int = 20) -> float:
    """Bytes per second a plain copy kernel moves (read + write)."""
    n = mbytes * 2 ** 20 // 16
    a = wp.zeros(n, dtype=wp.vec4, device=device)
    b = wp.zeros_like(a)
    wp.launch(copy_vec4, dim=n, inputs=[a, b], device=device)
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(reps):
        wp.launch(copy_vec4, dim=n, inputs=[a, b], device=device)
    wp.synchronize_device(device)
    return 2 * 16 * n * reps / (time.perf_counter() - t0)


def state_bytes(world: World) -> int:
    """Bytes of a particle's own state one step reads and writes (see the module docstring)."""
    s = 4 if world.precision == "float32" else 8
    read = (3 + 3 + 3 + 4) * s + 4 + 4 * s  # x v w q, ncontact; radius, inv mass/inertia/mass_t
    write = (3 + 3 + 3 + 4) * s + 4 + s  # x v w q, ncontact, penetration
    return read + write
