"""preview.png of impetus-bag plot: top and side views of the particles at a few simulation times,
coloured by speed on ONE scale shared by every panel (so a colour means the same speed in each),
with the rigid bodies' centres of mass over them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

VIEWS = ((0, 1, "top (x-y)"), (0, 2, "side (x-z)"))


@dataclass
class Panel:
    """One column of the preview: the particles at simulation time t."""
    t: float
    positions: np.ndarray  # (N, 3)
    speed: np.ndarray      # (N,) m/s
    bodies: np.ndarray     # (B, 3) centres of mass


@dataclass
class Preview:
    panels: list[Panel]
    lower: np.ndarray  # the box every view shows: the whole run's extent
    upper: np.ndarray
    vmax: float        # top of the colour scale: the 99th percentile speed over all panels


def panel_speed(poses, clouds, i: int) -> np.ndarray:
    """Message i's speeds: the cloud's field, else from the previous pose message."""
    t, x = poses[i]
    if clouds:
        return np.asarray(clouds[i][2], float)
    if i > 0 and len(poses[i - 1][1]) == len(x) and t > poses[i - 1][0]:
        return np.linalg.norm(x - poses[i - 1][1], axis=1) / (t - poses[i - 1][0])
    return np.zeros(len(x))


def preview_data(poses, clouds, bodies, indices) -> Preview:
    """The panels of messages `indices` of `poses` [(t, x)] (`clouds` [(t, x, speed)] when the
    particles come from the cloud), each with the bodies [(t, x)] nearest its time."""
    t_bodies = np.array([b[0] for b in bodies])
    panels = []
    for i in indices:
        t, x = poses[i]
        body_x = bodies[int(np.argmin(np.abs(t_bodies - t)))][1] if bodies else np.zeros((0, 3))
        panels.append(Panel(t, x, panel_speed(poses, clouds, i), body_x))
    speeds = np.concatenate([p.speed for p in panels])
    speeds = speeds[np.isfinite(speeds)]
    vmax = max(float(np.percentile(speeds, 99)) if len(speeds) else 0.0, 1e-3)
    lower = np.min([p[1].min(axis=0) for p in poses], axis=0)
    upper = np.max([p[1].max(axis=0) for p in poses], axis=0)
    return Preview(panels, lower, upper, vmax)


def preview_figure(data: Preview):
    import matplotlib.pyplot as plt

    cols = len(data.panels)
    fig, axes = plt.subplots(2, cols, figsize=(4.2 * cols + 1.0, 7.5), squeeze=False,
                             layout="constrained")
    sc = None
    for col, panel in enumerate(data.panels):
        x = panel.positions
        for row, (a, b, name) in enumerate(VIEWS):
            ax = axes[row][col]
            sc = ax.scatter(x[:, a], x[:, b], c=panel.speed, s=3, cmap="viridis", vmin=0.0,
                            vmax=data.vmax)
            if len(panel.bodies):  # rigid bodies' centres of mass, in their own colour
                ax.scatter(panel.bodies[:, a], panel.bodies[:, b], s=40, marker="s",
                           facecolors="none", edgecolors="tab:red", linewidths=1.2,
                           label="rigid bodies")
                if col == 0 and row == 0:
                    ax.legend(loc="upper right", fontsize=7)
            ax.set_xlim(data.lower[a], data.upper[a])
            ax.set_ylim(data.lower[b], data.upper[b])
            ax.set_aspect("equal")
            ax.set_title(f"t = {panel.t:.2f} s, {name}")
            ax.set_xlabel("xyz"[a] + " [m]")
            ax.set_ylabel("xyz"[b] + " [m]")
    fig.colorbar(sc, ax=axes.ravel().tolist(), label="speed [m/s] (every panel)", shrink=0.6)
    return fig
