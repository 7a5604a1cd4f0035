"""impetus-foxglove: run a scene at real time and serve it to Foxglove (no ROS needed).

    impetus-foxglove [--scene config/default.yaml] [--port 8765] [--host 127.0.0.1]

Open Foxglove, "Open connection", Foxglove WebSocket, ws://127.0.0.1:8765. Ctrl-C stops it.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from impetus_ros.runtime.frame_id import frame_id_refusal

from impetus_ros.warp_setup import announce_scene_kernels

DEFAULT_SCENE = Path(__file__).resolve().parents[2] / "config" / "default.yaml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="impetus-foxglove", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=None, help="scene YAML (default: the installed default)")
    ap.add_argument("--host", default="127.0.0.1", help="address to listen on (default: local only)")
    ap.add_argument("--port", type=int, default=8765, help="0: any free port")
    ap.add_argument("--device", default=None, help="auto, cpu, cuda or cuda:N (default: the scene's)")
    ap.add_argument("--publish-hz", type=float, default=30.0)
    ap.add_argument("--frame-id", default="world")
    args = ap.parse_args(argv)
    why = frame_id_refusal(args.frame_id)
    if why:  # sim_node's rule, checked before the World is built
        print(f"impetus-foxglove: --frame-id {args.frame_id!r}: {why}", file=sys.stderr)
        return 2
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING  # no banner; set before the physics initialises Warp
    try:
        from .live import LiveView, wait_forever
    except ImportError as exc:
        print(f"impetus-foxglove: needs the foxglove-sdk package ({exc}): "
              "pip install 'impetus_ros[foxglove]'", file=sys.stderr)
        return 2
    if not 0 <= args.port <= 65535:
        print(f"impetus-foxglove: --port {args.port}: must be within 0 .. 65535", file=sys.stderr)
        return 2
    from impetus_ros.physics import World, load_scene
    scene = args.scene or str(installed_scene())
    try:
        checked = load_scene(scene)  # a refused scene is said before any kernel compiles
        announce_scene_kernels()
        world = World.from_scene(checked, device=args.device)
        view = LiveView(world, args.host, args.port, args.publish_hz, args.frame_id).start()
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"impetus-foxglove: {exc}", file=sys.stderr)
        return 2
    bodies = f" and {world.body_count} rigid bodies" if world.body_count else ""
    print(f"impetus-foxglove: {world.count} particles{bodies} on {world.device}, serving "
          f"ws://{args.host}:{view.port} (Foxglove WebSocket); Ctrl-C stops", flush=True)
    signal.signal(signal.SIGTERM, _interrupt)  # stop as cleanly on SIGTERM as on Ctrl-C
    try:
        wait_forever(view)
    except KeyboardInterrupt:
        pass
    print(f"impetus-foxglove: stopped at {world.time:.3f} s of simulation time", flush=True)
    return 0 if view.fault is None else 3


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def installed_scene() -> Path:
    """config/default.yaml of the source tree, else the installed share/impetus_ros copy."""
    if DEFAULT_SCENE.is_file():
        return DEFAULT_SCENE
    share = Path(sys.prefix) / "share" / "impetus_ros" / "config" / "default.yaml"
    return share


if __name__ == "__main__":
    sys.exit(main())
