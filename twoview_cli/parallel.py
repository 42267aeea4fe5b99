"""The one process-pool helper: run a function over items on N worker processes and yield the
results as they finish (batch pairs, simulate sweep points)."""

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any


def map_unordered(fn: Callable[..., Any], args: Iterable[tuple], jobs: int = 1,
                  start_method: str = "spawn") -> Iterator[tuple[int, Any]]:
    """Yield ``(k, fn(*args[k]))`` as each call finishes, on ``jobs`` processes.

    jobs <= 1 (or a single item) runs in this process, in order.  start_method: "spawn" (safe
    after OpenCV has started its thread pool: a forked child of such a process can hang) or
    "fork" (children inherit the imported modules, so a pool of pure-numpy work starts in
    milliseconds).  On an exception or interruption the pending calls are cancelled and it is
    re-raised.  fn and args must be picklable for jobs > 1.
    """
    args = list(args)
    if jobs <= 1 or len(args) <= 1:
        for k, a in enumerate(args):
            yield k, fn(*a)
        return
    ctx = multiprocessing.get_context(start_method)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {pool.submit(fn, *a): k for k, a in enumerate(args)}
        try:
            for f in as_completed(futures):
                yield futures[f], f.result()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
