"""preview.png colours every panel on one speed scale: grains that speed up are brighter in the
later panels, and the colour bar's range is the 99th percentile of the speeds of all panels."""
import numpy as np
import pytest
from matplotlib.figure import Figure
from rosbags.rosbag2 import StoragePlugin, Writer
from test_bag_samples import TYPESTORE

from impetus_ros.bag import inspect
from impetus_ros.wire.pose_array import pose_array
from impetus_ros.wire.stamp import split_stamp

N = 200
FACTOR = np.arange(N) / N  # grain j is at x = FACTOR[j] * t^2: it speeds up, each at its own rate
TIMES = [0.1, 0.5, 1.0]


def positions(t):
    x = np.zeros((N, 3))
    x[:, 0] = FACTOR * t * t
    x[:, 1] = np.linspace(-0.1, 0.1, N)
    return x


def write_accelerating(path):
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray", typestore=TYPESTORE)
        for k in range(11):
            t = 0.1 * k
            w.write(c, k * 10**8, pose_array(split_stamp(t), "world", positions(t),
                                             np.tile([0, 0, 0, 1.0], (N, 1))))
    return path


@pytest.fixture
def saved_figures(monkeypatch):
    """The figures plot saves, kept open so the test reads what they draw."""
    figures = []
    original = Figure.savefig

    def keep(fig, *args, **kwargs):
        figures.append(fig)
        return original(fig, *args, **kwargs)
    monkeypatch.setattr(Figure, "savefig", keep)
    return figures


def test_every_panel_shares_one_colour_scale(tmp_path, saved_figures):
    bag = write_accelerating(tmp_path / "bag")
    preview, _ = inspect.plot(bag, TIMES, tmp_path / "png")
    assert preview.is_file()
    fig = saved_figures[0]
    views = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    grains = [c for ax in views for c in ax.collections if c.get_array() is not None]
    assert len(grains) == 2 * len(TIMES)  # top and side view per time
    # the speeds the panels show: from each message and the one 0.1 s before it
    speeds = np.concatenate([(positions(t)[:, 0] - positions(t - 0.1)[:, 0]) / 0.1 for t in TIMES])
    top = np.percentile(speeds, 99)
    for c in grains:
        assert c.get_clim() == pytest.approx((0.0, top), rel=1e-6)
    colorbars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(colorbars) == 1


def test_the_preview_data_holds_the_shared_top(tmp_path):
    bag = write_accelerating(tmp_path / "bag")
    poses = inspect.read_poses(bag)
    t_all = np.array([p[0] for p in poses])
    data = inspect.preview_data(poses, [], [], [int(np.argmin(abs(t_all - t))) for t in TIMES])
    assert [p.t for p in data.panels] == pytest.approx(TIMES)
    assert np.allclose(data.panels[-1].speed, FACTOR * 1.9)  # (1.0^2 - 0.9^2) / 0.1
    assert data.vmax == pytest.approx(np.percentile(np.concatenate(
        [p.speed for p in data.panels]), 99))
