"""One batch at a time per output folder: ``OUT/.twoview-batch.lock``.

The lock is ``fcntl.flock`` on that file, not the file's existence (an ``O_EXCL`` pid file):
the kernel releases a flock when its process dies, however it dies (SIGKILL, power loss of a
client whose NFS lease expires), so a lock left by a killed batch is never mistaken for a live
one and needs no pid-liveness guess (which fails for another host's pid, or a pid reused by an
unrelated process).  Linux NFS clients map flock onto NFS byte-range locks, so it also holds
between nodes of a cluster.  The holder's pid, host and start time are written into the file
for the refusal message only.  The file is never deleted (unlinking a flock'ed file lets a
waiting process and a new one lock two different files).
"""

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
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as e:
        raise OutputError(f"cannot write into {out}: {e.strerror or e}; choose a writable --out") from e
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputError(f"{out} is in use by another twoview batch ({_holder(fd)}); wait for "
                              "it to finish or choose another --out") from None
        except OSError as e:
            raise OutputError(f"cannot lock {path}: {e.strerror or e}; choose an --out on a file "
                              "system with file locks") from e
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        except OSError as e:
            raise OutputError(f"cannot write {path}: {e.strerror or e}") from e
        yield path
    finally:
        os.close(fd)        # releases the lock


def _holder(fd: int) -> str:
    """'pid N on HOST since T' from the lock file, or a plain phrase while it is being written."""
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode())
        return f"pid {info['pid']} on {info['host']} since {info['started']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "its pid is not written yet"
