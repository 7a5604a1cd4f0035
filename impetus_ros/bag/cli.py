"""impetus-bag: look inside a rosbag2 bag of the node's topics.

    impetus-bag info BAG                 per-topic counts, rates and time spans, in receive time
                                         (wall clock) and in simulation time (the stamps)
    impetus-bag plot BAG [--times ...]   preview.png (top + side views, coloured by speed; from
                                         the poses, or the cloud when the bag has no poses)
                                         and energy.png (kinetic energy, particle count vs time)
    impetus-bag reindex BAG              rebuild a killed recording (no metadata.yaml, MCAP cut
                                         off) from its complete MCAP chunks into BAG_reindexed
    impetus-bag render BAG [-o out.mp4]  a movie of the run (see impetus-bag render --help)
    impetus-bag wrench BAG [--out DIR]   each collider's wrench against time: NAME_wrench.csv and
                                         NAME_wrench.png
    impetus-bag sensors BAG [--out DIR]  each sensor's depth images, points or height maps:
                                         NAME_KIND.npz (times, frames) and, of an image,
                                         NAME_KIND.png (the last frame)

A bag that cannot be read ends in one line on stderr that names it, says why and what to do
(exit status 2); a bag without what `wrench` or `sensors` export, in one line too (exit status 1,
nothing written).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from impetus_ros.warp_setup import init_warp

from . import BagError
from .inspect import info, plot
from .reindex import reindex
from .render import add_render_parser, run_render
from .sensors import export
from .wrenches import export as export_wrenches


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="impetus-bag", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True, title="subcommands", metavar="COMMAND")
    sub.add_parser("info", help="per-topic counts, rates and time spans, in receive time and "
                   "in simulation time").add_argument("bag", type=Path)
    p = sub.add_parser("plot", help="preview.png (top and side views coloured by speed) and "
                       "energy.png")
    p.add_argument("bag", type=Path)
    p.add_argument("--times", type=float, nargs="+", help="simulation times to show (s)")
    p.add_argument("--out", type=Path, default=None, help="directory for the PNGs (default: BAG)")
    sub.add_parser("reindex", help="rebuild a killed recording from its complete MCAP chunks "
                   "into BAG_reindexed").add_argument("bag", type=Path)
    add_render_parser(sub)
    p = sub.add_parser("wrench", help="each collider's wrench (colliders/<name>/wrench) against time as "
                       ".csv and .png")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path, default=None, help="directory for the files (default: BAG)")
    p = sub.add_parser("sensors", help="each sensor's frames (depth images, points, height maps) as "
                       ".npz, an image's last one as .png")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path, default=None, help="directory for the files (default: BAG)")
    return ap


class NothingFound(Exception):
    """A bag without what the command exports: said on stderr, exit status 1 (nothing written)."""


def run(args) -> None:
    if args.cmd == "info":
        print(info(args.bag))
    elif args.cmd == "render":
        run_render(args)
    elif args.cmd == "sensors":
        notes = []
        written = export(args.bag, args.out, notes)
        for f in written:
            print(f"wrote {f}")
        for note in notes:
            print(f"impetus-bag: {note}", file=sys.stderr)
        if not written:
            raise NothingFound(f"{args.bag} holds no sensor frames (sensors/<name>/depth, points or height)")
    elif args.cmd == "wrench":
        written = export_wrenches(args.bag, args.out)
        for f in written:
            print(f"wrote {f}")
        if not written:
            raise NothingFound(f"{args.bag} holds no collider wrench (colliders/<name>/wrench)")
    elif args.cmd == "plot":
        for f in plot(args.bag, args.times, args.out):
            print(f"wrote {f}")
    else:
        done = reindex(args.bag)
        if done.out is None:
            print(f"impetus-bag: {args.bag} is complete ({done.messages} messages; "
                  "metadata.yaml and MCAP read fine): nothing to reindex")
        else:
            cut = (f"; dropped the cut-off end ({done.dropped_bytes} bytes)"
                   if done.dropped_bytes else "")
            print(f"impetus-bag: wrote {done.out}: {done.messages} messages{cut}")
            print(info(done.out))


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    if args.cmd == "render":
        init_warp()  # quiet unless IMPETUS_VERBOSE=1
    try:
        run(args)
    except NothingFound as exc:
        print(f"impetus-bag: {exc}", file=sys.stderr)
        return 1
    except BagError as exc:
        print(f"impetus-bag: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. the PNGs cannot be written
        print(f"impetus-bag: {exc.filename or args.bag}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
