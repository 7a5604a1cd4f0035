"""How a validation sweep (heaps.py, hopper.py) starts and where its results go: the same
command-line options, the device's name, the report's header line, and one .md + .png pair per
device under bench/results."""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "results"


@dataclass
class Sweep:
    args: argparse.Namespace  # quick, device (as given), out
    device: str  # "cpu", or the card's name
    command: str  # how it was run, for the report
    stem: str  # the results files' name, without the suffix


def start(module: str, description: str, quick_help: str, prefix: str, argv=None) -> Sweep:
    """Parse --quick / --device / --out and initialise Warp (quietly)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help=quick_help)
    p.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    import warp as wp
    wp.config.quiet = True
    wp.init()
    device = "cpu" if args.device == "cpu" else wp.get_device(args.device).name
    command = (f"python -m {module}" + (" --quick" if args.quick else "")
               + (f" --device {args.device}" if args.device != "cpu" else ""))
    return Sweep(args, device, command, f"{prefix}_{device.replace(' ', '_')}")


def header(device: str, command: str) -> str:
    """The report's first line: device, commit (source_commit: IMPETUS_COMMIT where a
    tree travelled without its .git), date, command."""
    from ..source_commit import source_commit
    commit = source_commit() or "?"
    return f"Device **{device}**, commit {commit}, {time.strftime('%Y-%m-%d %H:%M')}, `{command}`"


def publish(sweep: Sweep, text: str, draw) -> None:
    """Write the report and ``draw(png_path)`` the plot beside it; print the report."""
    out = sweep.args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{sweep.stem}.md").write_text(text)
    draw(out / f"{sweep.stem}.png")
    print(text)
