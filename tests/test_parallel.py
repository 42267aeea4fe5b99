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
        workers = set(pool._processes)              # started by the first call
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
