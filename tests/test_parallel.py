"""The process pool helper: results keyed by their item, and one pool shared by several calls
(batch --reconstruct's waves) runs every call on the same workers, never in this process."""

import os

import pytest

from twoview_cli.parallel import map_unordered, worker_pool


def _square(x):
    return x * x


def test_results_are_keyed_by_item_in_and_out_of_process():
    args = [(k,) for k in range(7)]
    for jobs in (1, 2):
        assert dict(map_unordered(_square, args, jobs=jobs)) == {k: k * k for k in range(7)}


def test_a_shared_pool_keeps_its_workers_across_calls():
    with worker_pool(2) as pool:
        first = {pid for _, pid in map_unordered(os.getpid, [()] * 6, jobs=2, pool=pool)}
        workers = pool.pids()                       # started by the first call
        second = {pid for _, pid in map_unordered(os.getpid, [()] * 6, jobs=2, pool=pool)}
        single = {pid for _, pid in map_unordered(os.getpid, [()], jobs=2, pool=pool)}
    assert first | second | single <= workers and os.getpid() not in workers
    assert len(workers) == 2


def test_an_error_is_raised_and_the_shared_pool_still_works():
    with worker_pool(2) as pool:
        with pytest.raises(ZeroDivisionError):
            list(map_unordered(divmod, [(1, 0), (4, 2)], jobs=2, pool=pool))
        assert dict(map_unordered(divmod, [(7, 2)], jobs=2, pool=pool)) == {0: (3, 1)}
    with worker_pool(1) as none:
        assert none is None


def _dies_once(k, marker):
    """k * k, but the worker that first takes item 0 is killed (SIGKILL: a native crash)."""
    import signal
    from pathlib import Path
    if k == 0 and not Path(marker).exists():
        Path(marker).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return k * k


def _always_dies(k):
    import signal
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_dead_worker_is_replaced_and_its_items_run_again(tmp_path):
    """The pool breaks when a worker dies: it is started anew and every unfinished item runs
    once more, so each result arrives exactly once."""
    args = [(k, str(tmp_path / "died")) for k in range(6)]
    got = list(map_unordered(_dies_once, args, jobs=2))
    assert (tmp_path / "died").exists()
    assert sorted(k for k, _ in got) == list(range(6)) and dict(got) == {k: k * k for k in range(6)}


def test_an_item_that_kills_its_worker_twice_is_reported_or_raised():
    from concurrent.futures.process import BrokenProcessPool
    with worker_pool(2) as pool:
        assert list(map_unordered(_always_dies, [(0,)], pool=pool, crashed=lambda k: "crashed")) == [(0, "crashed")]
        with pytest.raises(BrokenProcessPool):
            list(map_unordered(_always_dies, [(0,)], pool=pool))
        assert dict(map_unordered(_square, [(3,)], jobs=2, pool=pool)) == {0: 9}     # a working pool again
