"""Each collider's wrench in a recorded run read back: colliders/<name>/wrench (WrenchStamped:
the force the grains and bodies push the collider with, in frame_id, and the torque about its
origin, each averaged over the simulation time before its stamp) as arrays against simulation
time. ``impetus-bag wrench`` writes them to a CSV and a plot per collider; ``impetus-bag render``
prints the latest of each on its frames (wrench_lines)."""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impetus_ros.wire.stamp import stamp_of

from .export_files import check_export, written
from .reader import TYPESTORE, opened

WRENCH = "geometry_msgs/msg/WrenchStamped"
TOPIC = re.compile(r"^/colliders/([^/]+)/wrench$")
CSV_HEADER = "t_s,force_x_N,force_y_N,force_z_N,torque_x_Nm,torque_y_Nm,torque_z_Nm"


@dataclass
class WrenchSeries:
    name: str
    times: np.ndarray   # (F,) simulation time of each message's stamp, ascending
    force: np.ndarray   # (F, 3) N
    torque: np.ndarray  # (F, 3) N m

    def latest(self, t: float) -> int | None:
        """Index of the last message stamped at or before ``t``; None before the first."""
        i = int(np.searchsorted(self.times, t + 1e-9, side="right")) - 1
        return i if i >= 0 else None


def read_wrenches(bag: Path) -> dict[str, WrenchSeries]:
    """{collider name: its series} of every colliders/<name>/wrench topic in the bag (its
    WrenchStamped connections; another type on the topic is not read). The series is the bag's
    first run: it ends where a stamp goes back in time (a second run recorded into the same bag)."""
    out = {}
    with opened(bag) as r:
        wrenches = [c for c in r.connections if c.msgtype == WRENCH and TOPIC.match(c.topic)]
        for topic in sorted({c.topic for c in wrenches}):
            rows = []
            for c, _, raw in r.messages(connections=[c for c in wrenches if c.topic == topic]):
                m = TYPESTORE.deserialize_cdr(raw, c.msgtype)
                t = stamp_of(m.header.stamp.sec, m.header.stamp.nanosec)
                if rows and t < rows[-1][0]:
                    break
                f, tq = m.wrench.force, m.wrench.torque
                rows.append((t, f.x, f.y, f.z, tq.x, tq.y, tq.z))
            if rows:
                a = np.array(rows, dtype=np.float64)
                name = TOPIC.match(topic).group(1)
                out[name] = WrenchSeries(name, a[:, 0], a[:, 1:4], a[:, 4:7])
    return out


def wrench_lines(series: dict[str, WrenchSeries], t: float) -> list[str]:
    """One line per collider: its latest wrench at simulation time ``t`` (none before its first)."""
    lines = []
    for name, s in series.items():
        i = s.latest(t)
        if i is None:
            continue
        f, tq = s.force[i], s.torque[i]
        lines.append(f"{name}: F ({f[0]:+.3g}, {f[1]:+.3g}, {f[2]:+.3g}) N  "
                     f"torque ({tq[0]:+.3g}, {tq[1]:+.3g}, {tq[2]:+.3g}) N m")
    return lines


def export(bag: Path, out_dir: Path | None = None) -> list[Path]:
    """<name>_wrench.csv (CSV_HEADER columns) and <name>_wrench.png (force and torque against
    time) per collider; none (and no directory made) where the bag has no wrench."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir or bag)
    check_export(bag, out_dir, "CSV and PNG files")
    series = read_wrenches(bag)
    if series:
        out_dir.mkdir(parents=True, exist_ok=True)
    written_files = []
    for name, s in series.items():
        csv, png = out_dir / f"{name}_wrench.csv", out_dir / f"{name}_wrench.png"  # a name may hold a dot
        with written(csv) as part:
            np.savetxt(part, np.column_stack([s.times, s.force, s.torque]),
                       delimiter=",", header=CSV_HEADER, comments="", fmt="%.9g")
        fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        for k, axis in enumerate("xyz"):
            top.plot(s.times, s.force[:, k], label=f"F{axis}")
            bottom.plot(s.times, s.torque[:, k], label=f"τ{axis}")
        top.set_ylabel("force, N")
        bottom.set_ylabel("torque about its origin, N m")
        bottom.set_xlabel("simulation time, s")
        top.legend(loc="best")
        bottom.legend(loc="best")
        top.set_title(f"/colliders/{name}/wrench ({len(s.times)} messages)")
        fig.tight_layout()
        with written(png) as part:
            fig.savefig(part, dpi=100)
        plt.close(fig)
        written_files += [csv, png]
    return written_files
