"""`make demo`: run sim_node on config/demo.yaml (a bed of grains, a few rigid boxes and cylinders),
sweep the control ball along a figure eight through the top of the bed, record a bag, then print
the bag's info, write preview PNGs and render the run: demo.mp4, a short demo.gif and a still
demo.png (default: output/demo/)."""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEMO_SCENE = REPO / "config" / "demo.yaml"
# The ball's path, as ball_driver's options take it: its centre just above the ~10 cm bed, so the
# ball stays in view while its lower half ploughs a furrow.
BALL_PATH = {"path": "figure8", "speed": 0.4, "size": 0.2, "height": 0.11}
# The movie's camera, as impetus-bag render's --camera takes it: closer than the default framing
# (which makes room for the bodies' drop), looking down enough to see the furrow.
CAMERA = {"az": -60.0, "el": 35.0, "dist": 1.0, "target": (0.0, 0.0, 0.06)}


def spawn(name: str, args: list[str], log_dir: Path) -> subprocess.Popen:
    log = (log_dir / f"{name}.log").open("w")
    return subprocess.Popen([sys.executable, "-m", *args], stdout=log, stderr=subprocess.STDOUT)


def stop(proc: subprocess.Popen, name: str, timeout: float = 30.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            print(f"  {name} did not stop on SIGINT; killed")
    return proc.returncode


def render_movies(bag: Path, out: Path) -> None:
    """The run as a movie (640x360 at 30 fps: seconds on a CPU), a 480x270 GIF and a still."""
    import imageio.v3 as iio
    import warp as wp

    from impetus_ros.bag import render
    from impetus_ros.render import kernels
    from impetus_ros.warp_setup import RENDER_KERNELS_NOTICE, init_warp, kernels_cached

    init_warp()
    if not kernels_cached(kernels.__name__, "cuda" if wp.is_cuda_available() else "cpu"):
        print(f"==> {RENDER_KERNELS_NOTICE}", flush=True)
    for name, fps, size in (("demo.mp4", 30.0, (640, 360)), ("demo.gif", 10.0, (480, 270))):
        start = time.perf_counter()
        path, frames, _ = render.render_bag(bag, out / name, fps=fps, size=size, camera=CAMERA)
        print(f"==> wrote {path}: {frames} frames {size[0]}x{size[1]} in "
              f"{time.perf_counter() - start:.1f} s")
    s = render.survey(bag)
    still = out / "demo.png"
    iio.imwrite(still, render.render_still(bag, s.first + 0.75 * (s.last - s.first), (960, 540),
                                               camera=CAMERA))
    print(f"==> wrote {still}")


def start_processes(args, out: Path, bag: Path) -> dict:
    """The recorder, then sim_node (paused) and the ball driver, each logging into ``out``."""
    procs = {"recorder": spawn("recorder", ["impetus_ros.bag.recorder", "-o", str(bag)], out)}
    time.sleep(1.0)  # let the recorder's node come up before the first message
    procs["sim_node"] = spawn("sim_node", ["impetus_ros.ros.sim_node", "--ros-args",
                                           "-p", f"scene:={args.scene}", "-p", f"device:={args.device}",
                                           "-p", "paused:=true"], out)
    ball = [f"--{key}={value}" for key, value in BALL_PATH.items()]
    procs["ball_driver"] = spawn("ball_driver", ["impetus_ros.ros.ball_driver", *ball], out)
    return procs


def unpause_when_recording(rclpy, node, SetBool):
    """The node starts paused; run it once the recorder listens to every topic, so the bag
    starts at t = 0."""
    print("    waiting for sim_node and the recorder to find each other ...", flush=True)
    pause = node.create_client(SetBool, "/sim_node/pause")
    end = time.monotonic() + 120
    while time.monotonic() < end and not (
            pause.service_is_ready() and all(
                "impetus_recorder" in {i.node_name for i in node.get_subscriptions_info_by_topic(t)}
                for t in ("/particles/poses", "/particles/markers", "/clock", "/diagnostics"))):
        rclpy.spin_once(node, timeout_sec=0.1)
    fut = pause.call_async(SetBool.Request(data=False))
    rclpy.spin_until_future_complete(node, fut, timeout_sec=10)


def follow_until_done(rclpy, node, latest: dict, procs: dict, args, out: Path) -> bool:
    """Spin until the simulation clock reaches ``--sim-seconds``, printing progress; False when a
    process died or the wall-clock limit passed first."""
    start, last_print = time.monotonic(), 0.0
    while latest["t"] < args.sim_seconds:
        rclpy.spin_once(node, timeout_sec=0.1)
        now = time.monotonic()
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead or now - start > args.timeout:
            print(f"  stopped early: {', '.join(dead) or 'timeout'} "
                  f"(see {out}/{dead[0] if dead else 'sim_node'}.log)")
            return False
        if now - last_print >= 2.0:
            d = latest["diag"]
            print(f"  sim {latest['t']:6.2f} / {args.sim_seconds:g} s   wall {now - start:6.1f} s"
                  f"   real-time factor {d.get('real_time_factor', '?')}   "
                  f"{d.get('particles', '?')} particles on {d.get('device', '?')}", flush=True)
            last_print = now
    return True


def record(args, out: Path, bag: Path) -> tuple[bool, dict]:
    """Run the three processes until the bag holds ``--sim-seconds``; (ok, exit codes)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import SetBool

    procs = start_processes(args, out, bag)
    rclpy.init()
    node = rclpy.create_node("impetus_demo_monitor")
    latest = {"t": 0.0, "diag": {}}

    def on_clock(msg):
        latest["t"] = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def on_diag(msg):
        latest["diag"] = {kv.key: kv.value for s in msg.status for kv in s.values}

    node.create_subscription(Clock, "/clock", on_clock, 10)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    ok = True
    try:
        unpause_when_recording(rclpy, node, SetBool)
        ok = follow_until_done(rclpy, node, latest, procs, args, out)
    except KeyboardInterrupt:
        ok = False
    finally:
        codes = {n: stop(procs[n], n) for n in ("recorder", "ball_driver", "sim_node")}
        node.destroy_node()
        rclpy.try_shutdown()
    return ok, codes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="impetus-demo", description=__doc__)
    ap.add_argument("--sim-seconds", type=float, default=3.0, help="simulated time to record")
    ap.add_argument("--out", type=Path, default=REPO / "output" / "demo")
    ap.add_argument("--scene", default=str(DEMO_SCENE))
    ap.add_argument("--device", default="auto")
    ap.add_argument("--timeout", type=float, default=900.0, help="wall-clock limit, s")
    args = ap.parse_args(argv)

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(30 + os.getpid() % 50))
    from impetus_ros.bag import BagError, inspect

    out = args.out
    bag = out / "bag"
    if bag.exists():
        shutil.rmtree(bag)
    out.mkdir(parents=True, exist_ok=True)
    print(f"==> impetus_ros demo: {args.sim_seconds:g} s of simulated time, scene {args.scene}")
    print(f"    ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}; logs in {out}")
    ok, codes = record(args, out, bag)
    print(f"==> processes exited with {codes}")
    if not (bag / "metadata.yaml").exists():
        print("no bag was written", file=sys.stderr)
        return 1
    try:
        print(inspect.info(bag))
        for f in inspect.plot(bag, out_dir=out):
            print(f"==> wrote {f}")
        render_movies(bag, out)
    except BagError as exc:  # a damaged bag says what to do (e.g. run impetus-bag reindex)
        print(f"impetus demo: {exc}", file=sys.stderr)
        return 1
    print(f"==> bag: {bag}  (read it with rosbags, mcap, or `ros2 bag info {bag}` on a ROS system)")
    return 0 if ok and not any(codes.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
