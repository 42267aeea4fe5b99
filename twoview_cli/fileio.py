"""Atomic file writing: build the bytes first, then temp file + rename, so a failure never
leaves a half-written output."""

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError, TwoviewError


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); rename it onto ``path`` on success.

    The body writes the temporary file.  An OSError out of the body or the rename becomes an
    OutputError, and so does a temporary file left empty (a writer that failed silently, such
    as a full disk); in every failure the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)     # mkstemp makes 0600; give the usual file mode
    except OSError as e:
        raise OutputError(f"cannot write {path}: {e.strerror or e}; choose a writable location") from e
    try:
        yield Path(tmp)
        if os.path.getsize(tmp) == 0:
            raise OutputError(f"cannot write {path}: nothing was written (is the disk full?)")
        os.replace(tmp, path)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError) and not isinstance(e, TwoviewError):
            raise OutputError(f"cannot write {path}: {e.strerror or e}") from e
        raise


def write_synced(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` (bytes or str) to ``path`` and flush it to the disk (not atomic: use it
    on the temporary path of :func:`atomic_path`)."""
    with open(path, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())


def write_bytes_atomic(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` (bytes or str) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        write_synced(tmp, data)
