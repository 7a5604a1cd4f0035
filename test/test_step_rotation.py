"""A particle's orientation turns exactly by its spin each step: the half-angle's sine and cosine,
compiled as the step kernel is (fast math on CUDA), agree with numpy's to float precision below
SMALL_HALF_ANGLE (a Taylor series there, where CUDA's fast sine has only an absolute error) and
to the device's own sine above it, and a spinning free particle's quaternion after many steps is
the analytic rotation."""
import numpy as np
import warp as wp

from impetus_ros.physics.kernels.step import FAST_MATH, SMALL_HALF_ANGLE, make_half_turn


def turn_kernel(precision: str):
    half_turn = make_half_turn(precision)
    scalar = wp.float32 if precision == "float32" else wp.float64

    @wp.kernel(module="unique", module_options={"fast_math": FAST_MATH})  # as the step kernel is built
    def eval_turn(h: wp.array(dtype=scalar), s: wp.array(dtype=scalar), c: wp.array(dtype=scalar)):
        i = wp.tid()
        a, b = half_turn(h[i])
        s[i] = a
        c[i] = b

    return eval_turn, scalar


def test_the_half_turn_is_sine_and_cosine_to_float_precision(device):
    for precision, dtype, tol in (("float32", np.float32, 2e-7), ("float64", np.float64, 1e-15)):
        eval_turn, scalar = turn_kernel(precision)

        h = np.concatenate([np.geomspace(1e-9, SMALL_HALF_ANGLE, 400), [SMALL_HALF_ANGLE],
                            np.linspace(SMALL_HALF_ANGLE, 1.5, 100)]).astype(dtype)
        ha = wp.array(h, dtype=scalar, device=device)
        s, c = wp.zeros_like(ha), wp.zeros_like(ha)
        wp.launch(eval_turn, dim=len(h), inputs=[ha, s, c], device=device)
        ref = h.astype(np.float64)
        small = ref < SMALL_HALF_ANGLE
        assert np.all(np.abs(s.numpy()[small] / np.sin(ref[small]) - 1.0) < tol), precision  # relative, to 1e-9 rad
        assert np.all(np.abs(c.numpy()[small] - np.cos(ref[small])) < tol), precision
        # above it the device's own: IEEE on the CPU, fast math's absolute error on CUDA
        big = tol if device == "cpu" or precision == "float64" else 4e-6
        assert np.all(np.abs(s.numpy()[~small] - np.sin(ref[~small])) < big), precision
        assert np.all(np.abs(c.numpy()[~small] - np.cos(ref[~small])) < big), precision


def test_a_spinning_free_particle_turns_by_its_spin(make_world):
    w = make_world({"world": {"device": "cpu", "dt": 1e-3, "gravity": [0, 0, 0], "precision": "float64"},
                    "particles": [{"position": [0, 0, 0], "radius": 0.01, "angular_velocity": [0.0, 0.0, 3.0]}]})
    w.step(1000)  # 3 rad about z
    q = w.orientations()[0]  # x, y, z, w
    assert np.allclose(q, [0.0, 0.0, np.sin(1.5), np.cos(1.5)], atol=1e-9)
