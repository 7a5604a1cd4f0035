"""What every benchmark does with its figures: run on the device asked for (or the GPU when there
is one), name them by the device that made them, time World steps the same way, and keep the
latest in results/ as JSON beside a Markdown table."""
from __future__ import annotations

import json
import time
from pathlib import Path

import warp as wp


def bench_device(name: str | None) -> str:
    """Warp started quietly, and ``--device`` as a Warp device name by the World's own rule
    (none given: cuda:0 when there is a GPU, else cpu); a bad name exits with the reason."""
    from impetus_ros.physics.scene import SceneError
    from impetus_ros.physics.world import resolve_device

    wp.config.quiet = True
    wp.init()
    try:
        return resolve_device(name or "auto")
    except SceneError as exc:
        raise SystemExit(f"--device: {str(exc).removeprefix('world.device: ')}") from None


def device_tag(device: str, card: str) -> str:
    """The results files' suffix: cpu, or the card's name."""
    return "cpu" if device == "cpu" else card.replace(" ", "_")


def time_steps(world, steps: int) -> float:
    """Wall seconds for ``steps`` steps, after one untimed step (compile or load, the first
    contact count), the device synchronised before and after."""
    world.step(1)
    wp.synchronize_device(world.device)
    t0 = time.perf_counter()
    world.step(steps)
    wp.synchronize_device(world.device)
    return time.perf_counter() - t0


def write_results(out: Path, name: str, device: str, card: str, rows: list, md_lines: list[str],
                  **meta) -> Path:
    """results/<name>_<tag>.json (meta and rows) and .md (the lines); returns the .md path."""
    tag = device_tag(device, card)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}_{tag}.json").write_text(json.dumps({"device": device, "card": card, **meta, "rows": rows},
                                                       indent=1))
    md = out / f"{name}_{tag}.md"
    md.write_text("\n".join(md_lines) + "\n")
    print(f"wrote {md}")
    return md
