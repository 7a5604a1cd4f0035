"""impetus-bag: look inside a rosbag2 bag of the node's topics.

    impetus-bag info BAG                 per-topic counts, rates and time span
    impetus-bag plot BAG [--times ...]   preview.png (top + side views, coloured by speed)
                                         and energy.png (kinetic energy, particle count vs time)
    impetus-bag reindex BAG              rebuild a killed recording (no metadata.yaml) from its
                                         complete MCAP chunks into BAG_reindexed
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from impetus_ros.ros.cdr import decode_pose_array

from .recorder import TYPESTORE

POSES = "/particles/poses"
DIAGNOSTICS = "/diagnostics"


def info(bag: Path) -> str:
    import yaml
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    lines = []
    with Reader(bag) as r:
        span = (r.end_time - r.start_time) * 1e-9 if r.message_count else 0.0
        lines.append(f"bag {bag}: {r.message_count} messages over {span:.3f} s "
                     f"(storage {meta['storage_identifier']}, version {meta['version']})")
        for c in sorted(r.connections, key=lambda c: c.topic):
            stamps = [t for _, t, _ in r.messages(connections=[c])]
            dur = (stamps[-1] - stamps[0]) * 1e-9 if len(stamps) > 1 else 0.0
            rate = (len(stamps) - 1) / dur if dur > 0 else 0.0
            lines.append(f"  {c.topic:24s} {c.msgtype:38s} {c.msgcount:6d} msgs  {rate:8.2f} Hz  "
                         f"{dur:8.3f} s  qos: {len(c.ext.offered_qos_profiles)} offered")
    return "\n".join(lines)


def read_poses(bag: Path):
    """[(sim time s, positions (N,3))] from the PoseArray topic, in stamp order."""
    out = []
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == POSES]
        for _, _, raw in r.messages(connections=conns):
            (sec, nsec), _, x, _ = decode_pose_array(raw)
            out.append((sec + 1e-9 * nsec, x.copy()))
    out.sort(key=lambda p: p[0])
    return out


def read_diagnostics(bag: Path):
    """{key: (times, values)} of numeric diagnostics values over sim time."""
    series: dict[str, list] = {}
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == DIAGNOSTICS]
        for c, _, raw in r.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, c.msgtype)
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            for status in msg.status:
                for kv in status.values:
                    try:
                        series.setdefault(kv.key, []).append((t, float(kv.value)))
                    except ValueError:
                        pass
    return {k: tuple(np.array(v).T) for k, v in series.items()}


def plot(bag: Path, times=None, out_dir: Path | None = None) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir or bag)
    out_dir.mkdir(parents=True, exist_ok=True)
    poses = read_poses(bag)
    if not poses:
        raise SystemExit(f"impetus-bag: {bag} has no {POSES} messages to plot")
    t_all = np.array([p[0] for p in poses])
    if not times:
        times = np.linspace(t_all[0], t_all[-1], 4)
    idx = [int(np.argmin(np.abs(t_all - t))) for t in times]
    fig, axes = plt.subplots(2, len(idx), figsize=(4.2 * len(idx), 7.5), squeeze=False,
                             layout="constrained")
    lo = np.min([p[1].min(axis=0) for p in poses], axis=0)
    hi = np.max([p[1].max(axis=0) for p in poses], axis=0)
    for col, i in enumerate(idx):
        t, x = poses[i]
        if i > 0 and len(poses[i - 1][1]) == len(x) and t > poses[i - 1][0]:
            speed = np.linalg.norm(x - poses[i - 1][1], axis=1) / (t - poses[i - 1][0])
        else:
            speed = np.zeros(len(x))
        for row, (a, b, name) in enumerate(((0, 1, "top (x-y)"), (0, 2, "side (x-z)"))):
            ax = axes[row][col]
            sc = ax.scatter(x[:, a], x[:, b], c=speed, s=3, cmap="viridis", vmin=0,
                            vmax=max(float(np.percentile(speed, 99)), 1e-3))
            ax.set_xlim(lo[a], hi[a])
            ax.set_ylim(lo[b], hi[b])
            ax.set_aspect("equal")
            ax.set_title(f"t = {t:.2f} s, {name}")
            ax.set_xlabel("xyz"[a] + " [m]")
            ax.set_ylabel("xyz"[b] + " [m]")
        fig.colorbar(sc, ax=axes[:, col].tolist(), label="speed [m/s]", shrink=0.6)
    preview = out_dir / "preview.png"
    fig.savefig(preview, dpi=90)
    plt.close(fig)

    diag = read_diagnostics(bag)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    if "kinetic_energy" in diag:
        ax1.plot(*diag["kinetic_energy"], ".-")
    ax1.set_ylabel("kinetic energy [J]")
    ax1.set_title(f"{bag.name}: from {DIAGNOSTICS} and {POSES}")
    ax2.plot(t_all, [len(p[1]) for p in poses], ".-", label="poses per message")
    if "particles" in diag:
        ax2.plot(*diag["particles"], "x", label="diagnostics: particles")
    ax2.set_ylabel("particles")
    ax2.set_xlabel("simulation time [s]")
    ax2.legend()
    energy = out_dir / "energy.png"
    fig.savefig(energy, dpi=90)
    plt.close(fig)
    return [preview, energy]


def reindex(bag: Path) -> Path:
    """Copy every message of the complete MCAP chunks into a fresh, properly closed bag."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise SystemExit(f"impetus-bag: no .mcap file in {bag}")
    out = bag.with_name(bag.name + "_reindexed")
    schemas, conns, n = {}, {}, 0
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w, files[0].open("rb") as f:
        try:
            for rec in StreamReader(f).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    qos = rec.metadata.get("offered_qos_profiles", "")
                    from rosbags.rosbag2.metadata import parse_qos
                    conns[rec.id] = w.add_connection(
                        rec.topic, schemas[rec.schema_id].name, typestore=TYPESTORE,
                        serialization_format=rec.message_encoding,
                        offered_qos_profiles=parse_qos(qos) if qos else ())
                elif isinstance(rec, Message) and rec.channel_id in conns:
                    w.write(conns[rec.channel_id], rec.log_time, rec.data)
                    n += 1
        except (McapError, EOFError, ValueError) as exc:  # the cut-off end of a killed recording
            print(f"impetus-bag: stopped at the cut-off end ({type(exc).__name__}); "
                  f"kept {n} messages")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="impetus-bag", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("info").add_argument("bag", type=Path)
    p = sub.add_parser("plot")
    p.add_argument("bag", type=Path)
    p.add_argument("--times", type=float, nargs="+", help="simulation times to show (s)")
    p.add_argument("--out", type=Path, default=None, help="directory for the PNGs (default: BAG)")
    sub.add_parser("reindex").add_argument("bag", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "info":
        print(info(args.bag))
    elif args.cmd == "plot":
        for f in plot(args.bag, args.times, args.out):
            print(f"wrote {f}")
    else:
        out = reindex(args.bag)
        print(f"wrote {out}")
        print(info(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
