"""Sparse Lucas-Kanade at the samples: the forward-backward check at the samples only (one LK
track back instead of a second dense flow field) and the re-tracking of the guidance's SIFT
matches (sparse.py).  As a sub-pixel step at full resolution it gained nothing and is kept off
(bench/bench_correspondences.py measures it)."""

import numpy as np


def lk_track(grey_a: np.ndarray, grey_b: np.ndarray, pa: np.ndarray, pb_init: np.ndarray,
             win: int = 21, levels: int = 1, iters: int = 20) -> np.ndarray:
    """Pyramidal LK (cv2.calcOpticalFlowPyrLK) from points pa (N, 2) in grey_a to grey_b,
    starting at pb_init (N, 2).  -> (N, 2) float64, NaN where LK lost the point.  Images of
    different sizes are padded (right and bottom, zeros) to a common size, which OpenCV's LK
    needs; pixel coordinates are unchanged."""
    import cv2
    if grey_a.shape != grey_b.shape:
        h, w = max(grey_a.shape[0], grey_b.shape[0]), max(grey_a.shape[1], grey_b.shape[1])
        grey_a, grey_b = (np.pad(g, ((0, h - g.shape[0]), (0, w - g.shape[1])))
                          for g in (grey_a, grey_b))
    ok = np.isfinite(pa).all(1) & np.isfinite(pb_init).all(1)
    out = np.full(pa.shape, np.nan)
    if not ok.any():
        return out
    a = pa[ok].astype(np.float32).reshape(-1, 1, 2)
    b = pb_init[ok].astype(np.float32).reshape(-1, 1, 2).copy()
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iters, 0.003)
    nb, st, _ = cv2.calcOpticalFlowPyrLK(grey_a, grey_b, a, b, winSize=(win, win),
                                         maxLevel=levels, criteria=crit,
                                         flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    res = nb.reshape(-1, 2).astype(np.float64)
    res[st.ravel() == 0] = np.nan
    out[ok] = res
    return out
