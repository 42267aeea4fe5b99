"""Which guidance pre-aligns image 2 for the flow, chosen per pair from the evidence, and the
flow tracked through it.

"homography": one SIFT + MAGSAC++ homography (guidance.py); "interpolated": the SIFT matches
of one fundamental matrix interpolated to a dense map (interpolated.py); "auto" (default):
the homography first, and where the flow then follows fewer than AUTO_FOLLOWED of the
sample budget (an object turning in front of the camera, a corner of a courtyard: one homography
cannot bring image 2 onto image 1), the interpolated map too, keeping whichever the flow
follows at more samples.  The flow's own forward-backward verdict is the evidence: the share
of SIFT inliers one homography explains does not separate the cases (0.95 on a turning
cylinder where the homography-guided flow follows 10 % of the samples, 0.76 on fountain-P11's
consecutive pairs where it follows 80 %; bench/README.md)."""

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .guidance import (Guidance, apply_homography, fit_homography, sift_matches,
                       size_homography, warp_to_image1)
from .interpolated import (fundamental_inliers, interpolated_map, one_per_pixel, remap_to_image1,
                           sample_field)
from .mirror import mirror_evidence

#: "auto" also tries the interpolated map when the homography-guided flow follows fewer than
#: this share of the sample budget (at 0.5 it ran on nearly every fountain-P11 pair, whose
#: flow follows ~600 of 1200, for nothing: 0.4 s more per pair, the map chosen on 1 of 45).
AUTO_FOLLOWED = 0.25
#: Fewest fundamental-matrix inliers for an interpolated map.
MIN_MAP_MATCHES = 15
#: MAGSAC++ threshold of the fundamental matrix, in pixels of the reduced guidance images.
F_THRESHOLD_PX = 1.0

#: track(aligned image 2, to2) -> (x2 (N, 2) flow-res image-2 px, NaN where undefined;
#: fb (N,) forward-backward error; followed (N,) bool: inside image 2 and consistent).
Tracker = Callable[[np.ndarray, Callable], tuple[np.ndarray, np.ndarray, np.ndarray]]


def homography_alignment(g1_shape: tuple, r2: np.ndarray, Hr: np.ndarray):
    """(aligned image 2, to2) for a homography Hr between the flow-resolution images."""
    if np.allclose(Hr, np.eye(3), atol=1e-12):
        return r2, lambda q: q
    return warp_to_image1(r2, Hr, g1_shape), lambda q: apply_homography(Hr, q)


def map_alignment(r2: np.ndarray, mapping: np.ndarray):
    """(aligned image 2, to2) for a dense map (h, w, 2) between the flow-resolution images."""
    return remap_to_image1(r2, mapping), lambda q: sample_field(mapping, q)


def _to_full(g: Guidance, m, A1, A2, f_inl) -> Guidance:
    """g with the SIFT matches in full-size pixels (A1, A2: full -> flow-res)."""
    B1, B2 = np.linalg.inv(m.A1 @ A1), np.linalg.inv(m.A2 @ A2)
    return replace(g, sift1_px=apply_homography(B1, m.p1), sift2_px=apply_homography(B2, m.p2),
                   sift_inliers=f_inl, sift_mutual=m.mutual, sift_scale=float((m.A1 @ A1)[0, 0]))


def _unguided(g1, r2, A1, A2, full_shapes, track, timing):
    """guide_and_track for mode "none": the size ratio alone (plain flow)."""
    import time
    t0 = time.perf_counter()
    Hs = size_homography(*full_shapes)
    aligned = homography_alignment(g1.shape, r2, A2 @ Hs @ np.linalg.inv(A1))
    timing["guidance"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    x2, fb, ok = track(*aligned)
    timing["flow"] = time.perf_counter() - t0
    g = Guidance(Hs, "scale", 0, 0, requested="none", followed={"scale": int(ok.sum())})
    return g, x2, fb, ok


def guide_and_track(g1: np.ndarray, r2: np.ndarray, A1: np.ndarray, A2: np.ndarray,
                    full_shapes: tuple, mode: str, track: Tracker, side: int = 640,
                    seed: int = 0, timing: dict | None = None, budget: int | None = None):
    """Guidance of the flow-resolution pair (g1, r2) by `mode` (module docstring), and the
    samples tracked through it.  A1, A2 (3, 3): full-size -> flow-resolution pixels of each
    image; full_shapes: both images' full (h, w); budget: the samples asked for (default:
    those tracked), against which AUTO_FOLLOWED is counted.  -> (Guidance with H in full-size
    pixels, x2 (N, 2) flow-res image-2 px, fb (N,), followed (N,) bool).  timing gets "guidance"
    (SIFT, fits, maps) and "flow" (every flow tracked) seconds."""
    import time
    timing = {} if timing is None else timing
    t0 = time.perf_counter()
    to_full = lambda Hr: np.linalg.inv(A2) @ Hr @ A1          # noqa: E731
    if mode == "none":
        return _unguided(g1, r2, A1, A2, full_shapes, track, timing)
    m = sift_matches(g1, r2, side)
    gh, h_inl = fit_homography(m, g1.shape, r2.shape, seed=seed)
    f_inl = fundamental_inliers(m.p1, m.p2, F_THRESHOLD_PX, seed)
    frac = float((h_inl & f_inl).sum() / f_inl.sum()) if f_inl.any() else float("nan")
    gh = replace(_to_full(gh, m, A1, A2, f_inl), H=to_full(gh.H), requested=mode,
                 h_fraction=frac, mirror=mirror_evidence(m, int(f_inl.sum()), seed=seed))
    n_map = len(one_per_pixel(m.p1[f_inl], m.r1.shape))     # what the interpolator can take
    can_map = n_map >= MIN_MAP_MATCHES
    timing["guidance"] = time.perf_counter() - t0
    tried, spent = {}, {"flow": 0.0, "guidance": 0.0}

    def run(kind):
        t = time.perf_counter()
        if kind == "interpolated":
            mp = interpolated_map(m.r1, m.r2, m.p1[f_inl], m.p2[f_inl], g1.shape,
                                  m.A1, m.A2)
            aligned = map_alignment(r2, mp)
        else:
            aligned = homography_alignment(g1.shape, r2, A2 @ gh.H @ np.linalg.inv(A1))
        t1 = time.perf_counter()
        spent["guidance"] += t1 - t
        tried[kind] = track(*aligned)
        spent["flow"] += time.perf_counter() - t1
        return int(tried[kind][2].sum())

    first = "interpolated" if mode == "interpolated" and can_map else gh.kind
    followed = {first: run(first)}
    n = budget or len(tried[first][2])
    note = gh.fallback
    if mode == "interpolated" and not can_map:
        note = f"{n_map} fundamental-matrix inliers on distinct pixels (< {MIN_MAP_MATCHES}): no map"
    elif mode == "auto" and followed[first] < AUTO_FOLLOWED * n:
        if can_map:
            followed["interpolated"] = run("interpolated")
        note = (f"{gh.kind} followed {followed[first]} of {n} samples (< {AUTO_FOLLOWED:g})"
                + ("" if can_map else f"; {n_map} F inliers on distinct pixels: no map"))
    best = max(followed, key=followed.get)
    timing["guidance"] += spent["guidance"]
    timing["flow"] = spent["flow"]
    g = replace(gh, kind=best, fallback=note, followed=followed)
    return (g, *tried[best])
