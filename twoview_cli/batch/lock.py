"""One batch at a time per output folder: ``OUT/.twoview-batch.lock``.

The lock is ``fcntl.flock`` on that file, not the file's existence (an ``O_EXCL`` pid file):
the kernel releases a flock when its process dies, however it dies (SIGKILL, power loss of a
client whose NFS lease expires), so a lock left by a killed batch is never mistaken for a live
one and needs no pid-liveness guess (which fails for another host's pid, or a pid reused by an
unrelated process).  Linux NFS clients map flock onto NFS byte-range locks, so it also holds
between nodes of a cluster.  The holder's pid, host and start time are written into the file
for the refusal message only.  A lock file stays after its batch (an unlinked flock'ed file
lets a process that opened it and a new one lock two different files), except the one a batch
created and could not write (a full disk): that one is removed while still locked, and a
process that locks a file no longer at the path lets it go and opens the path again.
"""

import errno
import fcntl
import json
import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputError

LOCK_NAME = ".twoview-batch.lock"


@contextmanager
def batch_lock(out: str | Path) -> Iterator[Path]:
    """Hold the batch lock of output folder ``out`` (created if missing) for the ``with`` block.
    -> yields the lock file's path.

    Raises OutputError (exit 2) when another process holds it (naming its pid and host) or when
    ``out`` cannot be written.
    """
    out = Path(out)
    path = out / LOCK_NAME
    fd, created = _open_locked(out, path)
    try:
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        data = (json.dumps(info) + "\n").encode()
        try:       # write, then cut: a failed write leaves an earlier holder's line, not 0 bytes
            if os.pwrite(fd, data, 0) != len(data):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            os.ftruncate(fd, len(data))
        except OSError as e:
            if created:
                _unlink_quietly(path)
            raise OutputError(f"cannot write {path}: {e.strerror or e}") from e
        yield path
    finally:
        os.close(fd)        # releases the lock


def _open_locked(out: Path, path: Path) -> tuple[int, bool]:
    """-> (fd of ``path`` holding its flock, whether this call created the file).  Raises
    OutputError as batch_lock."""
    for _ in range(100):       # a holder unlinked the file it created: open the path again
        try:
            out.mkdir(parents=True, exist_ok=True)
            try:
                fd, created = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666), True
            except FileExistsError:
                fd, created = os.open(path, os.O_RDWR), False
        except FileNotFoundError:
            continue
        except OSError as e:
            raise OutputError(f"cannot write into {out}: {e.strerror or e}; choose a writable --out") from e
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise OutputError(f"{out} is in use by another twoview batch ({holder}); wait for "
                              "it to finish or choose another --out") from None
        except OSError as e:
            os.close(fd)
            raise OutputError(f"cannot lock {path}: {e.strerror or e}; choose an --out on a file "
                              "system with file locks") from e
        if _same_file(fd, path):
            return fd, created
        os.close(fd)
    raise OutputError(f"cannot lock {path}: it keeps being replaced; choose another --out")


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _unlink_quietly(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _holder(fd: int) -> str:
    """'pid N on HOST since T' from the lock file, or a plain phrase while it is being written."""
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode())
        return f"pid {info['pid']} on {info['host']} since {info['started']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "its pid is not written yet"
