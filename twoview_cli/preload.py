"""Heavy imports started on a background thread, so that they overlap work that releases the
GIL (OpenCV's flow) instead of adding to a run's wall time.  Silent: an import that fails is
remembered and raised, as a typed error, where the module is first needed (``get``).

Python's import lock makes this safe: a plain ``import open3d`` elsewhere waits for the
background import to finish and then gets the same module.
"""

import importlib
import sys
import threading
from types import ModuleType

from .errors import OutputError, TwoviewError

_threads: dict[str, threading.Thread] = {}
_failed: dict[str, BaseException] = {}
_lock = threading.Lock()


def _load(name: str) -> None:
    try:
        importlib.import_module(name)
    except BaseException as e:       # noqa: BLE001 - kept for get(), never printed here
        _failed[name] = e


def start(name: str) -> None:
    """Begin importing module ``name`` on a thread (once; no-op if already imported).  Not a
    daemon: a C++ extension half-imported when the interpreter finalises aborts the process,
    so exit waits for the import instead."""
    with _lock:
        if name in sys.modules or name in _threads:
            return
        t = threading.Thread(target=_load, args=(name,), name=f"twoview-import-{name}")
        _threads[name] = t
        t.start()


def get(name: str, remedy: str, error: type[TwoviewError] = OutputError) -> ModuleType:
    """The module ``name``, waiting for its background import if one was started.

    Raises ``error`` (OutputError by default) saying why it could not be imported and
    ``remedy`` (what the user can do)."""
    t = _threads.get(name)
    if t is not None:
        t.join()
    cause = _failed.get(name)
    if cause is None:
        try:
            return importlib.import_module(name)
        except Exception as e:      # ImportError, or an OSError from a missing shared library
            cause = e
    raise error(f"{name} could not be imported ({type(cause).__name__}: {cause}); {remedy}") from cause
