"""Warp's start-up, quiet unless asked: no banner, no "Module ... load" line per kernel module and
no native CUDA-driver notice on a machine without a GPU (set IMPETUS_VERBOSE=1, or pass --verbose
where a command has it, to see them all). Also the one-line notices before kernels compile, which
on a CPU takes from seconds to a minute the first time (Warp caches the result)."""
from __future__ import annotations

import os
import sys
import tempfile

VERBOSE_ENV = "IMPETUS_VERBOSE"
SCENE_KERNELS_NOTICE = "compiling kernels for this scene (once; cached after) ..."
RENDER_KERNELS_NOTICE = "compiling the renderer's kernels (once) ..."


def verbose_requested(flag: bool = False) -> bool:
    return bool(flag) or os.environ.get(VERBOSE_ENV, "").strip().lower() not in ("", "0", "false", "no")


def add_verbose_option(parser) -> None:
    parser.add_argument("--verbose", action="store_true",
                        help=f"show Warp's start-up and kernel-load lines (also: {VERBOSE_ENV}=1)")


def init_warp(verbose: bool = False, library: bool = False) -> None:
    """wp.init() now, quiet unless `verbose` or IMPETUS_VERBOSE: Warp 1.19's log level hides the
    banner and the module-load lines; the native CUDA-driver notice goes to stderr from C, below
    any Python setting, so it is dropped by pointing file descriptor 2 elsewhere for the call.
    ``library``: called from the World, inside someone's program: a log level the program set is
    kept, and file descriptor 2 (its other threads write there too) is left alone."""
    import warp as wp
    from warp._src import context

    if context.runtime is not None:
        return  # started already (by us, or by a program that set Warp up its own way)
    if verbose_requested(verbose):
        wp.config.log_level = wp.LOG_INFO
        wp.init()
        return
    if library:
        if wp.config.log_level == wp.LOG_INFO:  # Warp's default: the program chose none
            wp.config.log_level = wp.LOG_WARNING
        wp.init()
        return
    wp.config.log_level = wp.LOG_WARNING
    sys.stderr.flush()  # a no-op once Warp is initialised: nothing of ours is lost meanwhile
    with tempfile.TemporaryFile() as swallowed:
        saved = os.dup(2)
        os.dup2(swallowed.fileno(), 2)
        try:
            wp.init()
        except BaseException:
            os.dup2(saved, 2)
            swallowed.seek(0)
            sys.stderr.write(swallowed.read().decode("utf-8", "replace"))  # a failure keeps its say
            raise
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def kernels_cached(module_name: str, device: str) -> bool:
    """Whether Warp's kernel cache holds a build of the (imported) Python module's kernels, as
    they are now, for the kind of device named: CPU object code or CUDA PTX/CUBIN. Call
    init_warp first (else Warp initialises here, not quietly)."""
    import warp as wp

    cpu = wp.get_device(device).is_cpu
    # CPU launches build the module with block_dim 1, CUDA ones with the module's own
    name = wp.get_module(module_name).get_module_identifier(1 if cpu else None)
    folder = os.path.join(wp.config.kernel_cache_dir, name)
    suffixes = (".o",) if cpu else (".ptx", ".cubin")
    return os.path.isdir(folder) and any(f.endswith(suffixes) for f in os.listdir(folder))


def announce_scene_kernels(verbose: bool = False) -> None:
    """Start Warp quietly and say, before a front end builds its World, why the first start-up
    waits: the scene's kernels compile on first use."""
    init_warp(verbose)
    print(SCENE_KERNELS_NOTICE, flush=True)
