"""Track linking across pairs (``batch --reconstruct``): the pairs of image k run after those
that end in image k, and sample image k at the points those pairs landed on (plus the grid's
own samples in the cells without one: correspondences/linked.py).  A track then passes
i -> i+1 -> i+2 -> ... for as long as the flow follows it, instead of ending after one pair.

The jobs of one folder run in waves: wave k holds the pairs whose first image is the k-th
(with consecutive + (i, i+2) pairs: two per wave).  Waves of different folders run together;
inside a wave the pairs go through the batch's pool or Dask cluster as usual.
"""

from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..batch.plan import PairJob, natural_key
from ..errors import InputError
from .matches import MATCHES_FILE, PairMatches
from .tracks import MERGE_PX, _Image


def waves(jobs: Sequence[PairJob]) -> list[list[int]]:
    """Indices into jobs, wave by wave: wave k = the pairs whose image 1 is the k-th image
    of its folder (natural order), for every folder together."""
    order: dict[str, dict[str, int]] = {}
    for j in jobs:
        names = order.setdefault(j.folder, {})
        for p in (j.image1, j.image2):
            names.setdefault(p.name, 0)
    rank = {f: {n: k for k, n in enumerate(sorted(names, key=natural_key))}
            for f, names in order.items()}
    out: dict[int, list[int]] = {}
    for i, j in enumerate(jobs):
        out.setdefault(rank[j.folder][j.image1.name], []).append(i)
    return [out[k] for k in sorted(out)]


def landed_points(landings: Sequence[np.ndarray], merge_px: float = MERGE_PX) -> np.ndarray | None:
    """The points several pairs landed on in one image, merged within merge_px. -> (M, 2)."""
    if not landings:
        return None
    im = _Image(merge_px)
    for x in landings:
        im.add(x, np.zeros((len(x), 3), np.uint8))
    return np.asarray(im.xy, float).reshape(-1, 2)


def run_linked(jobs: Sequence[PairJob], run: Callable[[list[PairJob]], list],
               merge_px: float = MERGE_PX) -> list:
    """Run ``jobs`` wave by wave through ``run`` (run_batch on a list of jobs, keeping
    matches), each job given the points its image 1 was landed on by the pairs before it.
    -> the summaries in job order."""
    summaries: list = [None] * len(jobs)
    landed: dict[tuple[str, str], list[np.ndarray]] = {}
    for wave in waves(jobs):
        todo = [replace(jobs[i], points1_px=landed_points(
            landed.get((jobs[i].folder, jobs[i].image1.name), []), merge_px)) for i in wave]
        for i, s in zip(wave, run(todo)):
            summaries[i] = s
            if s.status == "ok":
                try:
                    m = PairMatches.read(Path(s.out_dir) / MATCHES_FILE)
                except InputError:
                    continue
                landed.setdefault((jobs[i].folder, m.image2), []).append(m.x2_px)
    return summaries
