"""impetus-sim: run a scene headless (no ROS) and print throughput and stats.

    impetus-sim --scene S [--steps N] [--out state.npz]
    impetus-sim --scene S --settle [--max-seconds T] [--until-kinetic-energy E] --save bed.npz

--settle steps until the bed is at rest (kinetic energy per particle below E) or T simulated
seconds have passed, then --save writes the whole world (World.save_state: a scene's
world.initial_state starts from it). Exit codes: 0 ran; 2 the scene, --out or --save was refused
(one line on stderr naming the key or path); 3 the simulation faulted (one line naming the step
and the particle); 130 Ctrl-C (what ran so far is reported, and written to --out / --save).
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import os
import signal
import sys
import tempfile
import time

import numpy as np

from impetus_ros.warp_setup import add_verbose_option, announce_scene_kernels

from .scene import SceneError, load_scene

SETTLE_MAX_SECONDS = 10.0  # --settle's default --max-seconds (simulated)
SETTLE_SPEED = 1.0e-3  # m/s: the mean particle at this speed sets --settle's default energy
SETTLE_CHECK = 0.01  # s simulated between --settle's energy checks


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="impetus-sim", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", required=True, help="scene YAML file")
    ap.add_argument("--steps", type=int, default=None, help="physics steps of world.dt (default 1000)")
    ap.add_argument("--device", default=None, help="override world.device (cpu, cuda, cuda:N)")
    ap.add_argument("--out", default=None, help="write the final state to this .npz file")
    ap.add_argument("--settle", action="store_true",
                    help="step until the bed is at rest (or --max-seconds), instead of --steps")
    ap.add_argument("--max-seconds", type=float, default=None,
                    help=f"--settle: stop after this much simulated time (default {SETTLE_MAX_SECONDS:g} s)")
    ap.add_argument("--until-kinetic-energy", type=float, default=None, metavar="E",
                    help="--settle: at rest below this kinetic energy per particle, J (default: "
                         f"that of the mean particle at {SETTLE_SPEED * 1e3:g} mm/s)")
    ap.add_argument("--save", default=None, help="write the whole world here at the end (a saved "
                    "world: World.from_state, world.initial_state)")
    add_verbose_option(ap)
    args = ap.parse_args(argv)
    if args.steps is not None and args.steps < 0:
        ap.error(f"--steps must be >= 0, got {args.steps}")
    if not args.settle and (args.until_kinetic_energy is not None or args.max_seconds is not None):
        ap.error("--max-seconds and --until-kinetic-energy go with --settle")
    if args.settle and args.steps is not None:
        ap.error("--steps does not go with --settle (it steps until the bed is at rest, or --max-seconds)")
    args.steps = 1000 if args.steps is None else args.steps
    args.max_seconds = SETTLE_MAX_SECONDS if args.max_seconds is None else args.max_seconds
    if args.settle and not (math.isfinite(args.max_seconds) and args.max_seconds > 0):
        ap.error(f"--max-seconds must be a positive number of seconds, got {args.max_seconds:g}")
    if args.save is not None and args.save:
        same = [name for name, other in (("--scene", args.scene), ("--out", args.out))
                if other and os.path.abspath(other) == os.path.abspath(args.save)]
        if same:
            ap.error(f"--save {args.save} is also {same[0]}: it would be written over")
    if args.until_kinetic_energy is not None and not (args.until_kinetic_energy >= 0
                                                       and math.isfinite(args.until_kinetic_energy)):
        ap.error(f"--until-kinetic-energy must be a finite energy >= 0 J, got {args.until_kinetic_energy:g}")
    _log_to_stdout()

    def refuse(exc: BaseException, code: int) -> int:
        text = " ".join(str(exc).split())  # one line, whatever the message holds
        if code == 2 and not text.startswith(args.scene):
            text = f"{args.scene}: {text}"  # World's own refusals name the key, not the file
        print(f"impetus-sim: {text}", file=sys.stderr)
        return code

    out = None
    if args.out is not None:  # open it now: a path that cannot be written fails before the run
        if not args.out:
            print("impetus-sim: --out needs a file name", file=sys.stderr)
            return 2
        try:
            out = _open_output(args.out)
        except OSError as exc:
            print(f"impetus-sim: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
            return 2
    if args.save is not None:  # checked now: a bed that cannot be saved is not settled first
        from .snapshot import check_writable
        try:
            check_writable(args.save or ".")
        except OSError as exc:
            print(f"impetus-sim: cannot write --save {args.save}: {exc}", file=sys.stderr)
            return 2
    try:
        return _run(args, refuse, out)
    except KeyboardInterrupt:  # Ctrl-C while Warp loads, before a step has run
        print("impetus-sim: interrupted before the run", file=sys.stderr)
        return 130
    finally:
        if out is not None:
            out.close()


def _open_output(path: str):
    """The --out file, opened for writing; refuses directories and devices (np.savez would write
    name.npz beside a directory, and a device swallows or refuses the state)."""
    if os.path.exists(path) and not os.path.isfile(path):
        raise OSError(0, "not a regular file (a directory or a device)")
    return open(path, "wb")


def _run(args, refuse, out) -> int:
    try:
        scene = load_scene(args.scene, device=args.device)
    except SceneError as exc:
        return refuse(exc, 2)
    except MemoryError:
        return refuse("out of memory while building the scene", 2)

    # Warp only now: a refused scene never pays for importing and initialising it.
    from .world import SimulationFault, World
    announce_scene_kernels(args.verbose)
    _init_warp()
    try:
        world = World(scene)
    except SceneError as exc:
        return refuse(exc, 2)
    except MemoryError:
        return refuse(f"out of memory allocating {scene.count:,} particles", 2)
    spheres = world.model.n_all - world.count
    bodies = f" and {world.body_count} bodies ({spheres} spheres)" if world.body_count else ""
    print(f"scene {args.scene}: {world.count} particles{bodies} on {world.device}; stages: "
          f"{' -> '.join(world.stages)}")
    if world.started_from:
        print(f"state from {world.started_from}")
    if args.settle:
        return _settle(args, world, refuse, out)
    done, interrupted, t0 = 0, False, time.perf_counter()
    try:
        if args.steps:
            world.step(1)  # the first of the steps, untimed: it compiles (or loads) the kernels
            done = 1
        t0 = last = time.perf_counter()
        chunk = 1
        while done < args.steps:  # in chunks of ~1 s: Ctrl-C and progress between them
            k = min(chunk, args.steps - done)
            c0 = time.perf_counter()
            world.step(k)
            done += k
            now = time.perf_counter()
            chunk = max(1, int(k / max(now - c0, 1e-6)))
            if now - last > 5.0:
                print(f"  step {done} / {args.steps}, simulated {world.time:.4g} s", flush=True)
                last = now
    except SimulationFault as exc:
        return refuse(exc, 3)
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the summary
        interrupted = True
        print(f"impetus-sim: interrupted after {done} of {args.steps} steps", file=sys.stderr)
    wall = time.perf_counter() - t0
    timed = max(done - 1, 0)
    rate = timed / wall if wall > 0 else float("inf")
    # the bodies' spheres are particles to every contact pass: they count
    counted = f" ({world.count} particles + {spheres} body spheres)" if world.body_count else ""
    print(f"{timed} steps in {wall:.3f} s (after 1 untimed step that loads the kernels; {done} in "
          f"all): {rate:.1f} steps/s, {rate * world.model.n_all:.3g} particle-steps/s{counted}, "
          f"real-time factor {rate * world.dt:.3f}")
    print(json.dumps(world.stats(), indent=2))
    code = _write(args, world, out)
    return code or (130 if interrupted else 0)


def _write(args, world, out) -> int:
    """--out (the particles' state) and --save (the whole world); 2 where one fails."""
    if out is not None:
        try:
            np.savez(out, time=world.time, **world.state())
            out.flush()
        except OSError as exc:
            print(f"impetus-sim: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        print(f"state written to {args.out}")
    if args.save:
        try:
            path = world.save_state(args.save)
        except (OSError, ValueError) as exc:
            print(f"impetus-sim: cannot write --save {args.save}: {exc}", file=sys.stderr)
            return 2
        print(f"world saved to {path} ({path.stat().st_size / 2 ** 20:.1f} MiB)")
    return 0


def _settle(args, world, refuse, out) -> int:
    """Step in chunks of SETTLE_CHECK simulated seconds until the kinetic energy per particle is
    below the threshold or --max-seconds have passed; a bar shows the energy and the time."""
    from tqdm import tqdm

    from .world import SimulationFault
    n = max(world.model.n_all, 1)
    limit = args.until_kinetic_energy
    if limit is None:
        limit = 0.5 * float(world.model.mass_all.mean()) * SETTLE_SPEED ** 2 if world.model.n_all else 0.0
    chunk = max(1, round(min(SETTLE_CHECK, args.max_seconds) / world.dt))
    print(f"settling: until the kinetic energy is below {limit:.3g} J a particle, or "
          f"{args.max_seconds:g} s simulated", flush=True)
    t0, start, why, interrupted = time.perf_counter(), world.time, None, False
    total = round(args.max_seconds, 6)
    bar = tqdm(total=total, unit="s", file=sys.stdout, dynamic_ncols=True, mininterval=1.0,
               bar_format="{l_bar}{bar}| {n:.3g}/{total:g} s sim [{elapsed}<{remaining}]{postfix}")
    try:
        while why is None:
            world.step(chunk)
            e = world.stats()["kinetic_energy"] / n
            bar.update(round(min(world.time - start, total) - bar.n, 6))
            bar.set_postfix_str(f"KE {e:.3g} J/particle")
            if e < limit:
                why = f"at rest: kinetic energy {e:.3g} J a particle, below {limit:.3g}"
            elif world.time - start >= args.max_seconds - 0.5 * world.dt:
                why = f"--max-seconds {args.max_seconds:g} reached: kinetic energy still {e:.3g} J a particle"
    except SimulationFault as exc:
        bar.close()
        return refuse(exc, 3)
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        interrupted, why = True, "interrupted"
    bar.close()
    print(f"settled {world.time - start:.4g} s simulated in {time.perf_counter() - t0:.1f} s wall: {why}")
    return _write(args, world, out) or (130 if interrupted else 0)


def _log_to_stdout():
    """Progress (INFO) goes to stdout with the report; stderr carries warnings and the error."""
    out = logging.StreamHandler(sys.stdout)
    out.addFilter(lambda record: record.levelno < logging.WARNING)
    err = logging.StreamHandler(sys.stderr)
    err.setLevel(logging.WARNING)
    logging.basicConfig(level=logging.INFO, format="%(message)s", handlers=[out, err])


def _init_warp():
    """wp.init(), with what its native code prints on stderr (the no-CUDA-driver notice) moved to
    stdout, next to the banner that already reports the devices: stderr stays for our errors."""
    import warp as wp

    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile() as captured:
        saved = os.dup(2)
        os.dup2(captured.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        text = captured.read().decode("utf-8", "replace")
    if text:
        print(text, end="" if text.endswith("\n") else "\n")


if __name__ == "__main__":
    sys.exit(main())
