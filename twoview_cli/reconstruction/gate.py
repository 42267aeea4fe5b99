"""Which pairs may enter a model: a pair that failed or is degenerate never does, nor one whose
every triplet closure fails its chi-square test (closure.py: the rotation closure of the
triplet i, i+1, i+2 is chi^2 with 3 dof under the pairs' own covariances).

A consecutive pair lies in two triplets, a pair (i, i+2) in one.  A consecutive pair is left
out when both its triplets fail (the evidence points at it, and the (i, i+2) pairs around it,
which are innocent, keep the view graph connected); a failing triplet that no rejected
consecutive pair explains leaves out its (i, i+2) pair, the one no other triplet vouches for.
"""

from collections.abc import Sequence

from ..batch.closure import triplets
from ..batch.plan import PairJob

#: A triplet fails its closure test below this p-value (chi^2, 3 dof).
CLOSURE_P = 1e-3


def pair_key(image1: str, image2: str) -> str:
    """The pair's folder name: ``<stem1>__<stem2>``."""
    return f"{image1.rsplit('.', 1)[0]}__{image2.rsplit('.', 1)[0]}"


def closure_rejections(jobs: Sequence[PairJob], summaries: Sequence,
                       p_min: float = CLOSURE_P) -> dict[str, str]:
    """{pair key: reason} of the pairs the closure evidence leaves out (p < p_min fails)."""
    if p_min <= 0:
        return {}
    failed, seen = [], {}
    for t in triplets(jobs, summaries):
        if t.closure is None:
            continue
        steps = [pair_key(t.image1, t.image2), pair_key(t.image2, t.image3)]
        ok = t.closure.p_value >= p_min
        for k in steps:
            seen.setdefault(k, []).append(ok)
        if not ok:
            failed.append((t, steps, f"triplet {t.image1}, {t.image2}, {t.image3} does not close: "
                                     f"{t.closure.angle_deg:.3f} deg, p = {t.closure.p_value:.2g}"))
    out = {k: "both its triplets fail" for k, oks in seen.items() if len(oks) >= 2 and not any(oks)}
    for t, steps, why in failed:
        if not any(k in out for k in steps):
            out[pair_key(t.image1, t.image3)] = why
        else:
            for k in steps:
                if k in out:
                    out[k] += f"; {why}"
    return out
