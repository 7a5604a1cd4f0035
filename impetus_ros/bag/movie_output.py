"""Where impetus-bag render writes its movie, and writing it so that a failure leaves nothing behind.

The output is checked before any frame is rendered (a file name of a movie type, in a directory
that exists and takes a new file). The movie is written to a hidden partial file beside it and
renamed over the output only once complete, so a failure (a full disk, ffmpeg stopping) removes
the partial file and leaves an earlier movie of that name as it was. Every failure is a BagError
of one line naming the output and the reason.
"""
from __future__ import annotations

import errno
import gc
import os
import re
import sys
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path

from impetus_ros.render.movie import VIDEO_SUFFIXES, MovieWriter, ffmpeg_exe

from . import BagError

MOVIE_SUFFIXES = VIDEO_SUFFIXES + (".gif",)
# what ffmpeg's log says when the file system stops it (it reports no error to its caller)
OS_ERRORS = tuple(os.strerror(e) for e in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS,
                                           errno.EACCES, errno.EPERM, errno.EIO))
FFMPEG_PREFIX = re.compile(r"^\[[^\]]*\]\s*")  # "[out#0/mp4 @ 0x55d...] "


def default_output(bag: Path) -> Path:
    """BAG.mp4 beside the bag directory (not inside it: the bag stays as recorded)."""
    bag = Path(bag)
    return bag.with_name(bag.name + ".mp4")


def partial_path(out: Path) -> Path:
    return out.with_name(f".{out.name}.{os.getpid()}.partial{out.suffix}")


def cannot_write(out: Path, why: str) -> BagError:
    return BagError(f"cannot write {out}: {why}")


def os_reason(out: Path, exc: OSError) -> str:
    if exc.errno == errno.ENOENT and out.parent.is_dir():  # /proc: a directory that takes no file
        return f"cannot create a file in {out.parent} ({exc.strerror})"
    return exc.strerror or str(exc)


def check_output(out: Path) -> None:
    """Refuse, before any work, an output that cannot become the movie: not a movie file name,
    an existing directory or device, a directory that is not there, one that takes no file."""
    out = Path(out)
    if out.name in ("", ".", ".."):
        raise cannot_write(out, "not a file name")
    try:  # what is there first: a directory or a device is that, whatever its name
        if out.is_dir():
            raise cannot_write(out, "is a directory")
        if out.exists() and not out.is_file():
            raise cannot_write(out, "exists and is not a regular file")
    except OSError as exc:
        raise cannot_write(out, os_reason(out, exc)) from None
    if out.suffix.lower() not in MOVIE_SUFFIXES:
        raise BagError(f"{out}: unknown movie type {out.suffix or '(none)'}: use .mp4 "
                       f"(or {', '.join(VIDEO_SUFFIXES[1:])}) or .gif")
    try:
        if not out.parent.exists():
            raise cannot_write(out, f"no such directory {out.parent}")
        probe = partial_path(out)
        probe.open("wb").close()  # the real test: a new file in that directory
        probe.unlink()
    except OSError as exc:  # not a directory, read-only, permission denied, name too long
        raise cannot_write(out, os_reason(out, exc)) from None


@contextmanager
def stderr_captured_into(log):
    """File descriptor 2 points at `log` inside the block: the ffmpeg started there writes its
    messages to it instead of the terminal."""
    sys.stderr.flush()
    saved = os.dup(2)
    os.dup2(log.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


@contextmanager
def unraisable_muted():
    """A writer that failed to close retries when it is collected; that retry's traceback says
    nothing the one-line error does not."""
    hook = sys.unraisablehook
    sys.unraisablehook = lambda _: None
    try:
        yield
    finally:
        sys.unraisablehook = hook


def ffmpeg_failure(log_text: str) -> str | None:
    """The reason ffmpeg's error log gives (an OS error by name where it names one), None when
    it logged nothing."""
    lines = [FFMPEG_PREFIX.sub("", ln).strip() for ln in log_text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("Last message repeated")]
    if not lines:
        return None
    for reason in OS_ERRORS:
        if any(reason in ln for ln in lines):
            return reason
    return f"ffmpeg: {lines[-1]}"


class MovieOutput:
    """`with MovieOutput(out, fps) as movie: movie.append(frame)`: frames go to a partial file
    beside `out`, renamed to `movie.path` when the block ends without an error (an .mp4 becomes
    a .gif beside it when no ffmpeg is found, with a warning); otherwise the partial file is
    removed. A write failure is a BagError naming the output."""

    def __init__(self, out: Path, fps: float):
        self.path = Path(out)
        if self.path.suffix.lower() in VIDEO_SUFFIXES and ffmpeg_exe() is None:
            self.path = self.path.with_suffix(".gif")
            warnings.warn(f"no ffmpeg found (imageio-ffmpeg): writing {self.path} instead",
                          stacklevel=2)
        self.partial = partial_path(self.path)
        self.fps = fps
        self.frames = 0
        self.writer: MovieWriter | None = None
        self.ffmpeg_log = None

    def __enter__(self) -> MovieOutput:
        self.ffmpeg_log = tempfile.TemporaryFile()
        try:
            with stderr_captured_into(self.ffmpeg_log):
                self.writer = MovieWriter(self.partial, self.fps)
        except OSError as exc:
            self.discard()
            raise cannot_write(self.path, os_reason(self.path, exc)) from None
        return self

    def append(self, frame) -> None:
        try:
            if self.frames == 0:  # imageio starts ffmpeg with the first frame
                with stderr_captured_into(self.ffmpeg_log):
                    self.writer.append(frame)
            else:
                self.writer.append(frame)
        except OSError as exc:  # ffmpeg gone (a broken pipe: its log says why) or a failed write
            why = exc.strerror or str(exc).splitlines()[0]
        else:
            self.frames += 1
            return
        raise cannot_write(self.path, self.failure(why))

    def close_writer(self) -> str | None:
        """Close the writer (ffmpeg exits); why that failed, None when it did not."""
        writer, self.writer, why = self.writer, None, None
        if writer is None:
            return None
        with unraisable_muted():
            try:
                writer.close()
            except OSError as exc:
                why = exc.strerror or str(exc).splitlines()[0]
            del writer
            gc.collect()  # a Pillow writer whose close failed retries it when collected: now
        return why

    def failure(self, why: str | None = None) -> str | None:
        """Why the movie could not be written: what ffmpeg logged, else the writer's error."""
        why = self.close_writer() or why
        self.ffmpeg_log.seek(0)
        logged = ffmpeg_failure(self.ffmpeg_log.read().decode(errors="replace"))
        return logged or why

    def __exit__(self, kind, exc, tb):
        try:
            if kind is None:
                reason = self.failure()
                if reason is not None:
                    raise cannot_write(self.path, reason)
                try:
                    os.replace(self.partial, self.path)
                except OSError as exc:
                    raise cannot_write(self.path, os_reason(self.path, exc)) from None
        finally:
            self.discard()

    def discard(self) -> None:
        """Stop the writer (and ffmpeg), then remove the partial file if it is still there."""
        self.close_writer()
        self.partial.unlink(missing_ok=True)
        if self.ffmpeg_log is not None:
            self.ffmpeg_log.close()
            self.ffmpeg_log = None
