"""What impetus-bag info and plot show: per-topic counts and rates, and the particles (from the
poses, or the cloud), the bodies and the diagnostics read back as numpy arrays and drawn as
preview.png and energy.png."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from impetus_ros.wire import cloud
from impetus_ros.wire.pose_array import decode_pose_array
from impetus_ros.wire.stamp import stamp_of

from . import BagError
from .reader import BODIES, CLOUD, DIAGNOSTICS, POSES, TYPESTORE, messages, opened
from .preview import preview_data, preview_figure
from .stamps import stamp_reader


def span_and_rate(times) -> tuple[float, float] | None:
    """(span s, messages per second over it) of a topic's times; None without any."""
    if not len(times):
        return None
    span = float(max(times) - min(times))
    return span, ((len(times) - 1) / span if span > 0 else 0.0)


def clock_columns(label: str, times) -> str:
    got = span_and_rate(times)
    if got is None:
        return f"{label} {'-':>8s}    {'-':>8s}  "
    return f"{label} {got[1]:8.2f} Hz {got[0]:8.3f} s"


def topic_times(reader, c) -> tuple[list[float], list[float]]:
    """(receive times, simulation times) of a connection's messages, in s."""
    read_stamp = stamp_reader(c.msgtype)
    received, simulated = [], []
    for _, t, raw in reader.messages(connections=[c]):
        received.append(t * 1e-9)
        stamp = read_stamp(raw) if read_stamp else None
        if stamp is not None:
            simulated.append(stamp)
    return received, simulated


def info(bag: Path) -> str:
    """Per-topic counts, spans and rates on both clocks: receive time (when the recorder got each
    message: wall clock, so a run slower than real time spans more) and simulation time (the
    stamps the node put in the messages)."""
    import yaml
    bag, rows, all_sim = Path(bag), [], []
    with opened(bag) as r:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        count = r.message_count
        span = (r.end_time - r.start_time) * 1e-9 if count else 0.0
        for c in sorted(r.connections, key=lambda c: c.topic):
            received, simulated = topic_times(r, c)
            all_sim += simulated
            rows.append(f"  {c.topic:24s} {c.msgtype:38s} {c.msgcount:6d} msgs  "
                        f"{clock_columns('receive', received)}  "
                        f"{clock_columns('simulation', simulated)}  "
                        f"qos: {len(c.ext.offered_qos_profiles)} offered")
    sim = (f"{min(all_sim):.3f} .. {max(all_sim):.3f} s, {max(all_sim) - min(all_sim):.3f} s"
           if all_sim else "none (no message carries a stamp)")
    return "\n".join([
        f"bag {bag}: {count} messages (storage {meta['storage_identifier']}, "
        f"version {meta['version']})",
        f"  receive time (wall clock, when the recorder got each message): {span:.3f} s",
        f"  simulation time (header stamps, /clock): {sim}",
        *rows])


def read_poses(bag: Path, topic: str = POSES):
    """[(sim time s, positions (N,3))] from a PoseArray topic (the particles', or BODIES: the
    rigid bodies' centres of mass), in stamp order."""
    out = []
    with opened(bag) as r:
        for _, _, raw in messages(r, topic):
            (sec, nsec), _, x, _ = decode_pose_array(raw)
            out.append((stamp_of(sec, nsec), x.copy()))
    out.sort(key=lambda p: p[0])
    return out


def read_cloud(bag: Path):
    """[(sim time s, positions (N,3) float32, speed (N,) float32)] from the PointCloud2 topic,
    in stamp order."""
    out = []
    with opened(bag) as r:
        for _, _, raw in messages(r, CLOUD):
            (sec, nsec), _, cols = cloud.decode(raw)
            x = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
            out.append((stamp_of(sec, nsec), x, cols["speed"]))
    out.sort(key=lambda p: p[0])
    return out


def read_diagnostics(bag: Path):
    """{key: (times, values)} of numeric diagnostics values over sim time."""
    series: dict[str, list] = {}
    with opened(bag) as r:
        for c, _, raw in messages(r, DIAGNOSTICS):
            msg = TYPESTORE.deserialize_cdr(raw, c.msgtype)
            t = stamp_of(msg.header.stamp.sec, msg.header.stamp.nanosec)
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

    poses = read_poses(bag)
    clouds = [] if poses else read_cloud(bag)  # the cloud also carries each particle's speed
    source = POSES if poses else CLOUD
    if clouds:
        poses = [(t, x) for t, x, _ in clouds]
    if not poses:
        raise BagError(f"{bag}: no {POSES} or {CLOUD} messages to plot")
    out_dir = Path(out_dir or bag)
    if out_dir.exists() and not out_dir.is_dir():
        raise BagError(f"{out_dir}: not a directory (--out names the directory for the PNGs)")
    out_dir.mkdir(parents=True, exist_ok=True)
    t_all = np.array([p[0] for p in poses])
    # the nearest pose is shown: refuse only what no pose is near (a typo, nan, another recording)
    bad = [t for t in times or () if not (np.isfinite(t) and t_all[0] - 1.0 <= t <= t_all[-1] + 1.0)]
    if bad:
        raise BagError(f"{bag}: --times {' '.join(f'{t:g}' for t in bad)} outside the recording "
                       f"({t_all[0]:.3f} .. {t_all[-1]:.3f} s of simulation time)")
    if not times:
        times = np.linspace(t_all[0], t_all[-1], 4)
    idx = [int(np.argmin(np.abs(t_all - t))) for t in times]
    fig = preview_figure(preview_data(poses, clouds, read_poses(bag, BODIES), idx))
    preview = out_dir / "preview.png"
    fig.savefig(preview, dpi=90)
    plt.close(fig)

    diag = read_diagnostics(bag)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    if "kinetic_energy" in diag:
        ax1.plot(*diag["kinetic_energy"], ".-")
    ax1.set_ylabel("kinetic energy [J]")
    ax1.set_title(f"{bag.name}: from {DIAGNOSTICS} and {source}")
    ax2.plot(t_all, [len(p[1]) for p in poses], ".-", label=f"particles per {source} message")
    if "particles" in diag:
        ax2.plot(*diag["particles"], "x", label="diagnostics: particles")
    ax2.set_ylabel("particles")
    ax2.set_xlabel("simulation time [s]")
    ax2.legend()
    energy = out_dir / "energy.png"
    fig.savefig(energy, dpi=90)
    plt.close(fig)
    return [preview, energy]
