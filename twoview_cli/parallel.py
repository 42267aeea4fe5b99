"""The one process-pool helper: run a function over items on N worker processes and yield the
results as they finish (batch pairs, simulate sweep points)."""

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager, nullcontext
from typing import Any


@contextmanager
def worker_pool(jobs: int, start_method: str = "spawn") -> Iterator[Executor | None]:
    """A pool of ``jobs`` worker processes to share between map_unordered calls (batch
    --reconstruct's waves: each would otherwise start and import everything anew); None for
    jobs <= 1.  Workers start at the first call that needs them, with that moment's
    environment."""
    if jobs <= 1:
        yield None
        return
    with ProcessPoolExecutor(max_workers=jobs,
                             mp_context=multiprocessing.get_context(start_method)) as pool:
        yield pool


def map_unordered(fn: Callable[..., Any], args: Iterable[tuple], jobs: int = 1,
                  start_method: str = "spawn", pool: Executor | None = None
                  ) -> Iterator[tuple[int, Any]]:
    """Yield ``(k, fn(*args[k]))`` as each call finishes, on ``jobs`` processes.

    jobs <= 1 (or a single item, without a pool) runs in this process, in order.
    start_method: "spawn" (safe after OpenCV has started its thread pool: a forked child of
    such a process can hang) or "fork" (children inherit the imported modules, so a pool of
    pure-numpy work starts in milliseconds).  On an exception or interruption the pending calls are cancelled and it is
    re-raised.  fn and args must be picklable for jobs > 1.  pool: a worker_pool to run on
    (left open; start_method is then the pool's), else one of ``jobs`` workers for this call.
    """
    args = list(args)
    if pool is None and (jobs <= 1 or len(args) <= 1):
        for k, a in enumerate(args):
            yield k, fn(*a)
        return
    own = pool is None
    with worker_pool(jobs, start_method) if own else nullcontext(pool) as workers:
        futures = {workers.submit(fn, *a): k for k, a in enumerate(args)}
        try:
            for f in as_completed(futures):
                yield futures[f], f.result()
        except BaseException:
            for f in futures:
                f.cancel()
            if own:
                workers.shutdown(wait=False, cancel_futures=True)
            raise
