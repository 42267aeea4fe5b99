"""Seeds and execution: the units of every experiment run on one process pool
(:func:`twoview_cli.parallel.map_unordered`, forked: the work is pure numpy).

Unit ``k`` of experiment ``name`` draws its scenes from
``SeedSequence(seed, spawn_key=(crc32(name),)).spawn(n_units)[k]``, so the numbers depend on
the seed and the parameters only: not on ``jobs``, nor on which other experiments run with it.
The library stays silent; progress is reported through a callback ``progress(n_done_units)``.
"""

import zlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..parallel import map_unordered
from .experiment import Experiment, Unit


def seeds_for(name: str, seed: int, n_units: int) -> list[np.random.SeedSequence]:
    """The unit seeds of experiment ``name``: independent of jobs and of other experiments."""
    if int(seed) < 0:
        raise InputError(f"the seed must be a non-negative integer, got {seed}")
    return np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(name.encode()),)).spawn(n_units)


def _call(unit: Unit, seed_seq: np.random.SeedSequence) -> Any:
    return unit.worker(seed_seq, **unit.kwargs)


def run_units(units: Sequence[Unit], seed_seqs: Sequence[np.random.SeedSequence], jobs: int = 1,
              progress: Callable[[int], None] | None = None) -> list:
    """Run Units (with their seeds) on ``jobs`` processes; -> their results, in unit order."""
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}")
    results = [None] * len(units)
    jobs = min(jobs, max(len(units), 1))         # no idle workers (the results do not depend on it)
    for k, r in map_unordered(_call, zip(units, seed_seqs), jobs=jobs, start_method="fork"):
        results[k] = r
        if progress:
            progress(1)
    return results


def plan(experiment: Experiment, params: dict, seed: int) -> tuple[list[Unit], list[np.random.SeedSequence]]:
    """(units, seeds) of one experiment."""
    units = experiment.units(params)
    return units, seeds_for(experiment.name, seed, len(units))
