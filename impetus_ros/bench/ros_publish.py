"""ROS side: encode+publish cost of a PoseArray (the usual rclpy way vs numpy-built CDR bytes),
and sim_node's real-time factor on a scene.

    python -m impetus_ros.bench.ros_publish [--sizes 1000 10000 100000 1000000]
    python -m impetus_ros.bench.ros_publish --rtf config/default.yaml [--device cuda] [--seconds 10]

A subscriber is attached in the same process, so both ways really serialize and hand the bytes
to Fast DDS. Results: impetus_ros/bench/results/ros_publish_<device>.md
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"


def publish_cost(sizes, repeats=3):
    import rclpy
    from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion

    from impetus_ros.ros import cdr

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    pub = node.create_publisher(PoseArray, "bench/poses", 1)
    got = []
    node.create_subscription(PoseArray, "bench/poses", lambda m: got.append(len(m)), 1, raw=True)
    rows = []
    for n in sizes:
        rng = np.random.default_rng(0)
        x, q = rng.normal(size=(n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        t_usual, t_numpy = [], []
        for _ in range(repeats if n <= 100_000 else 1):
            t0 = time.perf_counter()
            msg = PoseArray()
            msg.header.frame_id = "world"
            msg.poses = [Pose(position=Point(x=a, y=b, z=c), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
                         for a, b, c in x.tolist()]
            pub.publish(msg)
            t_usual.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            pub.publish(cdr.pose_array((0, 0), "world", x, q))
            t_numpy.append(time.perf_counter() - t0)
        rclpy.spin_once(node, timeout_sec=0.1)
        rows.append((n, min(t_usual), min(t_numpy)))
        print(f"N={n:>8d}  rclpy Pose objects {min(t_usual) * 1e3:10.2f} ms   numpy CDR bytes "
              f"{min(t_numpy) * 1e3:8.2f} ms   x{min(t_usual) / min(t_numpy):.0f} faster", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return rows


def node_rtf(scene: str, device: str | None, seconds: float):
    """Real-time factor of sim_node with a subscriber on poses and markers (both encoded)."""
    import rclpy
    from geometry_msgs.msg import PoseArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import MarkerArray

    from impetus_ros.ros.sim_node import SimNode

    rclpy.init()
    params = [Parameter("scene", value=scene)] + ([Parameter("device", value=device)] if device else [])
    node = SimNode(parameter_overrides=params)
    peer = rclpy.create_node("bench_listener")
    counts = {"poses": 0, "markers": 0}
    peer.create_subscription(PoseArray, "particles/poses",
                             lambda m: counts.__setitem__("poses", counts["poses"] + 1), 2, raw=True)
    peer.create_subscription(MarkerArray, "particles/markers",
                             lambda m: counts.__setitem__("markers", counts["markers"] + 1), 2, raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(peer)
    end = time.monotonic() + 3.0  # warm-up: kernels compiled, discovery done
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    t_sim0, t0, c0 = node.sim_time, time.perf_counter(), dict(counts)
    while time.perf_counter() - t0 < seconds:
        ex.spin_once(timeout_sec=0.01)
    wall = time.perf_counter() - t0
    rtf = (node.sim_time - t_sim0) / wall
    w = node.world
    out = {"scene": scene, "particles": w.count, "device": w.device, "dt": w.dt,
           "substeps": w.substeps, "rtf": rtf, "wall": wall,
           "poses_hz": (counts["poses"] - c0["poses"]) / wall,
           "markers_hz": (counts["markers"] - c0["markers"]) / wall,
           "step_ms": 1e3 * node.pacer.step_seconds}  # wall per step actually taken
    print(f"{scene}: {w.count} particles on {w.device}: real-time factor {rtf:.3f} "
          f"({out['step_ms']:.3f} ms per physics step of {w.dt:g} s), poses {out['poses_hz']:.1f} Hz, "
          f"markers {out['markers_hz']:.1f} Hz received")
    ex.shutdown()
    peer.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--rtf", nargs="*", default=None, help="scene files for the real-time factor")
    ap.add_argument("--device", default=None)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--no-publish", action="store_true", help="skip the encode+publish table")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import warp as wp
    wp.config.quiet = True
    wp.init()
    device = args.device or ("cuda:0" if wp.get_cuda_device_count() else "cpu")
    card = wp.get_device(device).name
    lines = [f"# ROS publishing and node real-time factor\n\nMeasured {time.strftime('%Y-%m-%d %H:%M')}, "
             f"physics on **{card}** ({device}); encoding always on the host CPU.\n"]
    if not args.no_publish:
        rows = publish_cost(args.sizes)
        lines += ["| poses | rclpy Pose objects + publish | numpy CDR bytes + publish | ratio |",
                  "|---:|---:|---:|---:|"]
        lines += [f"| {n} | {a * 1e3:.2f} ms | {b * 1e3:.2f} ms | {a / b:.0f}x |" for n, a, b in rows]
    if args.rtf:
        lines += ["", "| scene | particles | device | dt | real-time factor | ms per physics step | "
                      "poses Hz | markers Hz |", "|---|---:|---|---:|---:|---:|---:|---:|"]
        for scene in args.rtf:
            r = node_rtf(scene, device, args.seconds)
            lines.append(f"| {Path(scene).name} | {r['particles']} | {card} | {r['dt']:g} | "
                         f"{r['rtf']:.3f} | {r['step_ms']:.3f} | {r['poses_hz']:.1f} | {r['markers_hz']:.1f} |")
    tag = "cpu" if device == "cpu" else card.replace(" ", "_")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"ros_publish_{tag}.md"
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
