"""Where impetus-bag's exports (wrench, sensors) write, and writing each file so that a failure
leaves nothing half-written. The bag is opened and the output directory checked before any
message is read: a bag that is not one, or an --out that is a file or takes no new file, is one
BagError and nothing is created. Each file is written to a hidden partial file beside it and
renamed into place once complete; a failure removes the partial file and names the file."""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

from . import BagError
from .reader import opened


def check_export(bag: Path, out_dir: Path, what: str) -> None:
    """A BagError unless ``bag`` opens as a bag and ``out_dir`` is (or can become) a directory
    that takes a new file; ``what`` names the files (for the message)."""
    with opened(bag):
        pass
    out_dir = Path(out_dir)
    existing = out_dir
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise BagError(f"{existing}: not a directory (--out names the directory for the {what})")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise BagError(f"cannot write {out_dir}: permission denied (--out names the directory for the {what})")


def partial_path(path: Path) -> Path:
    return path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")


@contextmanager
def written(path: Path):
    """Yields the partial file to write ``path``'s contents to; renames it to ``path`` once the
    block ends, or removes it and raises a BagError naming ``path`` where writing failed."""
    path = Path(path)
    partial = partial_path(path)
    try:
        yield partial
        os.replace(partial, path)
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise BagError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
