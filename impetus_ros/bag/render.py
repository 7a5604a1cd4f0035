"""impetus-bag render: a movie of a recorded run.

Two passes over the bag. The first reads every particle message's stamp and extent (so the camera
can frame the whole run and the progress bar knows the frame count); the second streams the
messages again and, for each movie frame at t0 + k / fps of simulation time, renders the latest
particle message stamped at or before it, with the control ball, planes and rigid bodies of the
latest `particles/markers` message stamped at or before it (before the first one: the first).
The camera frames the particles, the bodies and the colliders of the whole run.

Particles come from `particles/cloud` (PointCloud2: x y z speed [radius]) when the bag has it,
else from `particles/poses` (PoseArray; speed from the difference of successive messages). Radii:
the cloud's radius field, else --radius, else the SPHERE_LIST scale of `particles/markers`.
Rigid bodies come from the markers' "bodies" namespace: a CUBE or CYLINDER is drawn as that solid,
a SPHERE_LIST (a sphere cluster or a mesh body) as its spheres, each in its marker's colour.
Colliders come from the "colliders" namespace: a CUBE, CYLINDER or SPHERE (a capsule is a CYLINDER
and two SPHEREs) as that solid, a TRIANGLE_LIST (a mesh collider) as its triangles, each in its
marker's colour, opaque (the markers' alpha is ignored: a solid surface shades, shadows and hides
what lies behind it as the bodies' do).
Each collider's latest `colliders/<name>/wrench` at or before the frame's time is written in the
frame's top-left corner (force and torque, as the message has them; --no-wrench leaves it out).
"""
from __future__ import annotations

import math
import struct
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impetus_ros.render import colors
from impetus_ros.render.camera import Camera, framing
from impetus_ros.render.scene import Ball, Plane, SceneFrame, Solid, TriangleMesh
from impetus_ros.wire import cloud as wire_cloud
from impetus_ros.wire.marker_decode import decode_marker_array, marker_array_stamp
from impetus_ros.wire.marker_types import CUBE, CYLINDER, DELETEALL, SPHERE, SPHERE_LIST, TRIANGLE_LIST
from impetus_ros.wire.pose_array import decode_pose_array
from impetus_ros.wire.stamp import stamp_of

from . import BagError
from .reader import CLOUD, MARKERS, POSES, connections, messages, opened
from .wrenches import read_wrenches, wrench_lines

BODIES_NS = "bodies"
COLLIDERS_NS = "colliders"
SOLID_KINDS = {CUBE: "box", CYLINDER: "cylinder", SPHERE: "sphere"}  # marker type -> Solid kind


@dataclass
class Particles:
    stamp: float
    positions: np.ndarray
    speed: np.ndarray | None = None   # None: from the previous message
    radii: np.ndarray | None = None   # None: --radius or the markers'


def decode_particles(topic: str, raw: bytes) -> Particles:
    if topic == CLOUD:
        (sec, nsec), _, cols = wire_cloud.decode(raw)
        missing = [k for k in ("x", "y", "z") if k not in cols]
        if missing:
            raise ValueError(f"{CLOUD} has no field {', '.join(missing)}")
        x = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
        return Particles(stamp_of(sec, nsec), x, cols.get("speed"), cols.get("radius"))
    (sec, nsec), _, x, _ = decode_pose_array(raw)
    return Particles(stamp_of(sec, nsec), x.copy())


@dataclass
class BodySpheres:
    """The spheres of the bodies drawn as spheres (SPHERE_LIST markers), one row each."""
    positions: np.ndarray  # (S, 3)
    radii: np.ndarray      # (S,)
    colors: np.ndarray     # (S, 3) linear RGB


@dataclass
class Colliders:
    """What the markers say besides the particles: sphere size, the control ball, the planes, the
    solids (of rigid bodies and colliders), the bodies' spheres, the mesh colliders."""
    radius: float | None = None
    ball: Ball | None = None
    planes: tuple = ()
    solids: tuple = ()
    body_spheres: BodySpheres | None = None
    meshes: tuple = ()

    def shape_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The box around the bodies and colliders, None without any."""
        lows = [b.centre - b.half_extent() for b in self.solids]
        highs = [b.centre + b.half_extent() for b in self.solids]
        for box in filter(None, (m.bounds() for m in self.meshes)):
            lows.append(box[0])
            highs.append(box[1])
        sp = self.body_spheres
        if sp is not None and len(sp.positions):
            lows.append((sp.positions - sp.radii[:, None]).min(axis=0))
            highs.append((sp.positions + sp.radii[:, None]).max(axis=0))
        return (np.min(lows, axis=0), np.max(highs, axis=0)) if lows else None


def linear_rgb(rgba) -> tuple[float, float, float]:
    """A marker's colour as the renderer's linear RGB: lit head-on it shows the marker's own
    colour after the display gamma."""
    return tuple(float(v) for v in np.clip(np.asarray(rgba[:3], float), 0.0, 1.0) ** 2.2)


def colliders_of(raw: bytes) -> Colliders:
    out, planes, solids, spheres, meshes = Colliders(), [], [], [], []
    for m in decode_marker_array(raw):
        if m.action == DELETEALL:
            continue
        if m.ns == COLLIDERS_NS:
            if m.type in SOLID_KINDS:
                solids.append(Solid(SOLID_KINDS[m.type], m.pose[:3], rotation(m.pose[3:]),
                                    m.scale, linear_rgb(m.color)))
            elif m.type == TRIANGLE_LIST and m.points >= 3:
                corners = m.point_list[:m.points - m.points % 3] * m.scale  # RViz scales them
                meshes.append(TriangleMesh(corners, m.pose[:3], rotation(m.pose[3:]),
                                           linear_rgb(m.color)))
        elif m.ns == BODIES_NS:
            if m.type in (CUBE, CYLINDER):
                solids.append(Solid(SOLID_KINDS[m.type], m.pose[:3], rotation(m.pose[3:]),
                                    m.scale, linear_rgb(m.color)))
            elif m.type == SPHERE_LIST and m.points:
                x = m.point_list
                spheres.append(BodySpheres(x, np.full(len(x), float(m.scale[0]) / 2.0),
                                           np.tile(linear_rgb(m.color), (len(x), 1))))
        elif m.type == SPHERE_LIST and m.ns == "particles":
            out.radius = float(m.scale[0]) / 2.0
        elif m.type == SPHERE and m.ns == "control_sphere":
            out.ball = Ball(m.pose[:3].copy(), float(m.scale[0]) / 2.0, (0.86, 0.86, 0.88))
        elif m.type == CUBE and m.ns == "planes":
            rot = rotation(m.pose[3:])
            normal = rot[:, 2]
            centre = m.pose[:3].copy()
            planes.append(Plane(normal, float(-normal @ centre), centre,
                                np.stack([rot[:, 0], rot[:, 1]]),
                                (float(m.scale[0]) / 2.0, float(m.scale[1]) / 2.0)))
    out.planes, out.solids, out.meshes = tuple(planes), tuple(solids), tuple(meshes)
    if spheres:
        out.body_spheres = BodySpheres(*(np.concatenate([getattr(b, k) for b in spheres])
                                         for k in ("positions", "radii", "colors")))
    return out


def rotation(q) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (x y z w), normalised first."""
    x, y, z, w = np.asarray(q, float) / (np.linalg.norm(q) or 1.0)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@dataclass
class Survey:
    """The first pass: where particles come from, the run's time span and extent (particles and
    bodies)."""
    topic: str
    first: float
    last: float
    messages: int
    lower: np.ndarray
    upper: np.ndarray
    radius: float | None  # from the first markers
    has_radii: bool       # the particle messages carry a radius each (a cloud's radius field)


def survey(bag: Path) -> Survey:
    with opened(bag) as r:
        topic = CLOUD if connections(r, CLOUD) else POSES
        conns = connections(r, topic)
        if not conns:
            raise BagError(f"{bag}: no {CLOUD} or {POSES} messages to render")
        stamps, lows, highs, has_radii = [], [], [], True
        for _, _, raw in r.messages(connections=conns):
            p = decode_particles(topic, raw)
            stamps.append(p.stamp)
            has_radii = has_radii and p.radii is not None
            x = p.positions[np.all(np.isfinite(p.positions), axis=1)]
            if len(x):  # grains flung far away do not move the camera back
                lo, hi = np.percentile(x, [0.5, 99.5], axis=0) if len(x) > 200 else (x.min(0), x.max(0))
                lows.append(lo)
                highs.append(hi)
        if not lows:
            raise BagError(f"{bag}: {topic} holds no particle positions to render")
        radius = None
        for k, (_, _, raw) in enumerate(messages(r, MARKERS)):
            col = colliders_of(raw)  # cheap: the particles' point list is skipped
            if k == 0:
                radius = col.radius
            bounds = col.shape_bounds()
            if bounds is not None:  # the camera frames the bodies and colliders too
                lows.append(bounds[0])
                highs.append(bounds[1])
    return Survey(topic, min(stamps), max(stamps), len(stamps), np.min(lows, axis=0),
                  np.max(highs, axis=0), radius, has_radii)


def frame_times(first: float, last: float, fps: float) -> np.ndarray:
    count = int(math.floor((last - first) * fps + 1e-6)) + 1
    return first + np.arange(count) / fps


def scene_frames(bag: Path, s: Survey, times: np.ndarray, radius: float, color: str, vmax: float):
    """SceneFrame for each time in `times` (ascending): the latest particles stamped at or before
    it, with the ball, planes, bodies and colliders of the latest markers stamped at or before
    it."""
    with opened(bag) as r:
        k, cur, prev = 0, None, None
        markers = MarkerTimeline(float(times[-1]) if len(times) else -math.inf)

        def frame(t):
            col = markers.at(t)
            p = cur
            n = len(p.positions)
            if color == "body":  # grains all alike, so the bodies stand out in their colours
                rgb = colors.by_body(np.full(n, -1))
            else:
                speed = p.speed
                if speed is None:
                    ok = (prev is not None and len(prev.positions) == n and p.stamp > prev.stamp)
                    speed = (np.linalg.norm(p.positions - prev.positions, axis=1)
                             / (p.stamp - prev.stamp)) if ok else np.zeros(n)
                rgb = colors.by_speed(speed, vmax)
            positions = p.positions
            radii = np.broadcast_to(np.asarray(p.radii if p.radii is not None else radius,
                                               np.float32), (n,))
            sp = col.body_spheres
            if sp is not None:
                positions = np.concatenate([positions, sp.positions])
                radii = np.concatenate([radii, sp.radii])
                rgb = np.concatenate([rgb, sp.colors])
            return SceneFrame(t, positions, radii, rgb, col.ball, list(col.planes),
                              list(col.solids), list(col.meshes))

        for c, _, raw in messages(r, s.topic, MARKERS):
            if c.topic == MARKERS:
                markers.add(raw)
                continue
            p = decode_particles(s.topic, raw)
            if cur is not None and p.stamp < cur.stamp:
                continue  # an older stamp after a newer one: not part of this run's timeline
            # every frame before this message shows the one before it (its markers have arrived)
            while cur is not None and k < len(times) and times[k] < p.stamp - 1e-9:
                yield frame(times[k])
                k += 1
            prev, cur = cur, p
        while cur is not None and k < len(times):
            yield frame(times[k])
            k += 1


class MarkerTimeline:
    """Marker messages in the order read; `at(t)` gives the colliders of the latest one stamped at
    or before t (before the first one: the first; none read: none). Frames ask for ascending
    times, so what is due is decoded once and dropped from the queue."""

    def __init__(self, until: float):
        self.until = until  # the last frame's time: later stamps matter only as a first message
        self.pending: list[tuple[float, bytes]] = []  # read, not yet due
        self.last_stamp = -math.inf
        self.current: Colliders | None = None

    def add(self, raw: bytes) -> None:
        stamp = marker_array_stamp(raw)
        if stamp is None or stamp < self.last_stamp:
            return  # empty (changes nothing), or older than one already read: another timeline
        if stamp > self.until + 1e-9 and (self.pending or self.current is not None):
            return  # never due, and not the first either
        self.last_stamp = stamp
        self.pending.append((stamp, raw))

    def at(self, t: float) -> Colliders:
        due = 0
        while due < len(self.pending) and self.pending[due][0] <= t + 1e-9:
            due += 1
        if due:
            self.current = colliders_of(self.pending[due - 1][1])
            del self.pending[:due]
        elif self.current is None and self.pending:
            self.current = colliders_of(self.pending[0][1])
        return self.current if self.current is not None else Colliders()


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1280x720") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ValueError(f"--size {text}: width and height must be within 16 .. 8192 pixels")
    return w, h


CAMERA_KEYS = {"az": 1, "el": 1, "fov": 1, "dist": 1, "target": 3, "eye": 3}


def parse_camera(items) -> dict:
    """['az=-60', 'el=30', 'target=0,0,0.1', ...] -> {'az': -60.0, 'target': (0, 0, 0.1), ...}"""
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or key not in CAMERA_KEYS:
            raise ValueError(f"--camera {item!r}: expected KEY=VALUE with KEY one of "
                             f"{', '.join(CAMERA_KEYS)}")
        try:
            vals = tuple(float(v) for v in value.split(","))
        except ValueError:
            vals = ()
        if len(vals) != CAMERA_KEYS[key] or not all(math.isfinite(v) for v in vals):
            raise ValueError(f"--camera {item!r}: {key} takes {CAMERA_KEYS[key]} finite "
                             f"number{'s' if CAMERA_KEYS[key] > 1 else ''}")
        out[key] = vals if len(vals) > 1 else vals[0]
    if "dist" in out and not out["dist"] > 0:
        raise ValueError(f"--camera dist={out['dist']:g}: must be > 0 m")
    return out


def camera_for(s: Survey, width: int, height: int, spec: dict) -> Camera:
    fov = spec.get("fov", 40.0)
    if "eye" in spec:
        target = spec.get("target", tuple((s.lower + s.upper) / 2))
        return Camera(tuple(spec["eye"]), tuple(target), width, height, fov)
    return framing(s.lower, s.upper, width, height, azimuth_deg=spec.get("az", -60.0),
                   elevation_deg=spec.get("el", 28.0), fov_deg=fov, distance=spec.get("dist"),
                   target=spec.get("target"))


def render_bag(bag: Path, out: Path | None = None, fps: float = 30.0, size=(1280, 720),
               camera: dict | None = None, color: str = "speed", vmax: float = 1.0,
               radius: float | None = None, device: str = "auto", progress: bool = True,
               wrench: bool | list = True):
    """Render the bag to `out` (default: BAG.mp4 beside the bag directory), with the colliders'
    wrenches on each frame (``wrench``: True every collider's, a list of names those, in that
    order; False none). Returns (path written, frames, camera).
    An output that cannot be written is refused before any frame is rendered; a failure while
    writing leaves nothing half-written (see movie_output)."""
    bag = Path(bag)
    if not (0.1 <= fps <= 240):
        raise BagError(f"--fps {fps:g}: must be within 0.1 .. 240 frames per second")
    if not vmax > 0:
        raise BagError(f"--vmax {vmax:g}: must be > 0 m/s")
    if radius is not None and not (1e-5 <= radius <= 1e3):
        raise BagError(f"--radius {radius:g}: must be within 1e-05 .. 1e3 m")
    if color not in ("speed", "body"):
        raise BagError(f"--color {color!r}: must be speed or body")
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING  # no banner before the progress bar
    from impetus_ros.render.movie import check_size  # imageio and Warp: only here
    from impetus_ros.render.overlay import text_panel
    from impetus_ros.render.renderer import Renderer

    from .movie_output import MovieOutput, check_output, default_output

    out = Path(out) if out is not None else default_output(bag)
    width, height = size
    check_output(out)
    try:
        check_size(out, width, height)
    except ValueError as exc:
        raise BagError(str(exc)) from None
    try:
        s = survey(bag)
    except (ValueError, struct.error) as exc:
        raise BagError(f"{bag}: a message cannot be decoded ({exc})") from None
    try:
        cam = camera_for(s, width, height, camera or {})
    except ValueError as exc:
        raise BagError(f"--camera: {exc}") from None
    radius = radius or s.radius
    if radius is None and not s.has_radii:
        raise BagError(f"{bag}: no {MARKERS} (nor a radius field) to take the particle radius "
                       "from: pass --radius")
    times = frame_times(s.first, s.last, fps)
    wrenches = chosen_wrenches(bag, wrench)

    wp.init()
    dev = ("cuda" if wp.is_cuda_available() else "cpu") if device == "auto" else device
    try:
        renderer = Renderer(width, height, dev, extent=(s.lower, s.upper))
    except (RuntimeError, ValueError) as exc:
        raise BagError(f"--device {device}: {exc}") from None
    from tqdm import tqdm
    with MovieOutput(out, fps) as movie, tqdm(total=len(times), unit="frame",
                                              desc=f"render {movie.path.name}",
                                              disable=not progress or not sys.stderr.isatty(),
                                              leave=False) as bar:  # no \r lines in a log
        try:
            for f in scene_frames(bag, s, times, radius, color, vmax):
                movie.append(text_panel(renderer.render(f, cam), wrench_lines(wrenches, f.time)))
                bar.update()
        except (ValueError, struct.error) as exc:  # a message that is not what its topic says
            raise BagError(f"{bag}: a message cannot be decoded ({exc})") from None
    return movie.path, movie.frames, cam


def chosen_wrenches(bag: Path, wrench: bool | list) -> dict:
    """The wrench series the frames show: all, the named ones (a BagError for a name the bag has
    no wrench of), or none."""
    if not wrench:
        return {}
    series = read_wrenches(bag)
    if wrench is True:
        return series
    missing = [n for n in wrench if n not in series]
    if missing:
        raise BagError(f"--wrench-of {' '.join(missing)}: {bag} has no colliders/<name>/wrench of "
                       f"{'it' if len(missing) == 1 else 'them'} (it has: {', '.join(series) or 'none'})")
    return {n: series[n] for n in wrench}


def render_still(bag: Path, t: float, size=(1280, 720), camera: dict | None = None,
                 vmax: float = 1.0, device: str = "cpu", wrench: bool | list = True) -> np.ndarray:
    """One picture of the bag at simulation time t (the latest particles at or before it), with
    the camera and the wrenches the movie would show."""
    from impetus_ros.render.overlay import text_panel
    from impetus_ros.render.renderer import Renderer
    s = survey(bag)
    cam = camera_for(s, *size, camera or {})
    t = min(max(t, s.first), s.last)
    frame = next(scene_frames(bag, s, np.array([t]), s.radius, "speed", vmax))
    image = Renderer(*size, device, extent=(s.lower, s.upper)).render(frame, cam)
    return text_panel(image, wrench_lines(chosen_wrenches(bag, wrench), frame.time))


def add_render_parser(sub) -> None:
    p = sub.add_parser("render", help="a movie of the recorded particles, bodies, colliders, "
                       "ball and planes",
                       description="Render BAG to a movie (MP4 through ffmpeg, or GIF): shaded "
                       "spheres coloured by speed, the rigid bodies and colliders, the control "
                       "ball, the floor and translucent walls, one frame per 1/fps of simulation "
                       "time.")
    p.add_argument("bag", type=Path)
    p.add_argument("-o", "--out", type=Path, default=None,
                   help="movie file, .mp4 or .gif, in a directory that exists (default: BAG.mp4 "
                        "beside the bag directory)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per simulated second")
    p.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT in pixels")
    p.add_argument("--camera", nargs="+", metavar="KEY=VALUE",
                   help="az=DEG el=DEG dist=M fov=DEG target=X,Y,Z eye=X,Y,Z "
                        "(default: framing the whole run from az=-60 el=28)")
    p.add_argument("--color", choices=("speed", "body"), default="speed")
    p.add_argument("--vmax", type=float, default=1.0, help="speed at the top of the colour ramp, m/s")
    p.add_argument("--radius", type=float, default=None,
                   help="particle radius, m (default: from the bag's markers)")
    p.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:N")
    shown = p.add_mutually_exclusive_group()
    shown.add_argument("--no-wrench", action="store_true",
                       help="leave out the colliders' wrenches (colliders/<name>/wrench) written on each frame")
    shown.add_argument("--wrench-of", nargs="+", metavar="NAME",
                       help="write only these colliders' wrenches, in this order (default: every one's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run_render(args) -> None:
    import time
    try:
        size = parse_size(args.size)
        camera = parse_camera(args.camera)
    except ValueError as exc:
        raise BagError(str(exc)) from None
    start = time.perf_counter()
    path, frames, _ = render_bag(args.bag, args.out, args.fps, size, camera, args.color,
                                 args.vmax, args.radius, args.device, progress=not args.quiet,
                                 wrench=False if args.no_wrench else (args.wrench_of or True))
    print(f"impetus-bag: wrote {path}: {frames} frames {size[0]}x{size[1]} at {args.fps:g} fps "
          f"in {time.perf_counter() - start:.1f} s")
