"""The one process-pool helper: run a function over items on N worker processes and yield the
results as they finish (batch pairs, simulate sweep points).  A worker that dies (a crash in a
native library, such as the one in OpenCV's EdgeAwareInterpolator that
correspondences/interpolated.one_per_pixel now avoids) breaks the whole pool; the pool is then
started anew and the unfinished items are run once more."""

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, nullcontext
from typing import Any


class Workers:
    """``jobs`` worker processes, started at the first submit with that moment's environment,
    and started anew by ``renew`` after one of them died."""

    def __init__(self, jobs: int, start_method: str = "spawn"):
        self.jobs, self.start_method, self._pool = jobs, start_method, None

    def submit(self, fn: Callable, *args):
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.jobs, mp_context=multiprocessing.get_context(self.start_method))
        return self._pool.submit(fn, *args)

    def pids(self) -> set[int]:
        return set(self._pool._processes) if self._pool is not None else set()

    def renew(self) -> None:
        self.shutdown(wait=False)

    def shutdown(self, wait: bool = True) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None


@contextmanager
def worker_pool(jobs: int, start_method: str = "spawn") -> Iterator[Workers | None]:
    """A pool of ``jobs`` worker processes to share between map_unordered calls (batch
    --reconstruct's waves: each would otherwise start and import everything anew); None for
    jobs <= 1."""
    if jobs <= 1:
        yield None
        return
    workers = Workers(jobs, start_method)
    try:
        yield workers
    finally:
        workers.shutdown()


def map_unordered(fn: Callable[..., Any], args: Iterable[tuple], jobs: int = 1,
                  start_method: str = "spawn", pool: Workers | None = None,
                  crashed: Callable[[int], Any] | None = None) -> Iterator[tuple[int, Any]]:
    """Yield ``(k, fn(*args[k]))`` as each call finishes, on ``jobs`` processes.

    jobs <= 1 (or a single item, without a pool) runs in this process, in order.
    start_method: "spawn" (safe after OpenCV has started its thread pool: a forked child of
    such a process can hang) or "fork" (children inherit the imported modules, so a pool of
    pure-numpy work starts in milliseconds).  On an exception or interruption the pending
    calls are cancelled and it is re-raised.  fn and args must be picklable for jobs > 1.
    pool: a worker_pool to run on (left open; start_method is then the pool's), else one of
    ``jobs`` workers for this call.

    When a worker process dies, the pool is started anew and every unfinished item runs once
    more; if a worker dies again, the items still unfinished give ``(k, crashed(k))`` (or
    BrokenProcessPool is raised when crashed is None).
    """
    args = list(args)
    if pool is None and (jobs <= 1 or len(args) <= 1):
        for k, a in enumerate(args):
            yield k, fn(*a)
        return
    own = pool is None
    with worker_pool(jobs, start_method) if own else nullcontext(pool) as workers:
        pending = dict(enumerate(args))
        for attempt in range(2):
            futures = {workers.submit(fn, *pending[k]): k for k in sorted(pending)}
            try:
                for f in as_completed(futures):
                    r = f.result()
                    del pending[futures[f]]
                    yield futures[f], r
                return
            except BrokenProcessPool:
                for f, k in futures.items():    # finished before the pool broke
                    if f.done() and not f.cancelled() and f.exception() is None and k in pending:
                        del pending[k]
                        yield k, f.result()
                workers.renew()
                if attempt == 1 and crashed is None:
                    raise
            except BaseException:
                for f in futures:
                    f.cancel()
                if own:
                    workers.shutdown(wait=False)
                raise
        for k in sorted(pending):
            yield k, crashed(k)
