"""The commit a benchmark measured, without importing Warp: a peer's run (DEME on a GPU machine
that has no Warp) writes it into its report too."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path


def source_commit() -> str | None:
    """The commit measured: IMPETUS_COMMIT when set (a tree that travelled as an archive may sit
    inside another checkout, whose HEAD git would report), else git's."""
    if os.environ.get("IMPETUS_COMMIT"):
        return os.environ["IMPETUS_COMMIT"]
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
