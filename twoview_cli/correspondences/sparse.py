"""The guidance's SIFT matches as correspondences of their own, where the dense flow cannot
follow (a less textured object turning by 20-30 degrees: the flow keeps a few dozen of 1200
samples).  Each fundamental-matrix inlier match is re-tracked by pyramidal LK at the flow
resolution from its SIFT position, between image 1 and image 2 warped onto it by the guidance
homography as the flow is (on a turning cylinder LK on image 2 itself left the tracks at a
median 0.39-0.66 px from the true epipolar lines on five of seven pairs, aligned 0.06-0.31 px,
the flow's samples 0.06-0.12 px; bench/README.md) and kept when LK tracks it back to where it
started: so it is a correspondence of the same kind as the flow's, with the same
structure-tensor noise model (noise.py), and the forward-backward test means the same."""

import numpy as np

from .guidance import apply_homography, warp_to_image1
from .subpixel import lk_track

SPARSE_MODES = ("auto", "always", "never")
#: "auto": add the SIFT tracks when the guided flow followed fewer than this share of the
#: sample budget (grid cells).  Measured (bench/README.md): at half the samples they joined on
#: fountain-P11 pairs 2-3 apart, where the flow follows ~400 of 1200, and made them worse
#: (0.027 -> 0.030 deg, 0.042 -> 0.076 deg 2 apart); on the masked fountain 3-5 apart the
#: flow follows 160-200 and they help; a turning cylinder's flow follows 20-40.
SPARSE_FOLLOWED = 0.25


def sift_tracks(g1: np.ndarray, r2: np.ndarray, p1: np.ndarray, p2_init: np.ndarray,
                away_from: np.ndarray, min_distance: float, scale: float,
                fb_threshold_px: float, Hr: "np.ndarray | None" = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LK tracks of matches p1 (M, 2) in g1 -> r2 from p2_init (M, 2) (flow-resolution px).

    Matches closer than min_distance to a point of away_from (K, 2) (the samples the flow
    already followed) or to a stronger-ranked match are dropped first, so the samples stay
    roughly independent.  -> (p1 kept (L, 2), p2 (L, 2) NaN where lost, fb (L,) forward-
    backward error in full-size px: the tracked point brought back by LK, over `scale`).
    Hr (3, 3) or None: the guidance homography g1 -> r2 pixels; given, LK runs between g1 and
    r2 warped onto g1 by it (as the flow does: the patches then differ by the residual
    parallax, not by the whole perspective change) and the tracks are mapped back by Hr."""
    keep = np.ones(len(p1), bool)
    for i in range(0, len(away_from), 256):            # (M, 256) distances at a time
        d = np.linalg.norm(p1[:, None, :] - away_from[None, i:i + 256, :], axis=2)
        keep &= d.min(axis=1) >= min_distance
    idx = np.flatnonzero(keep)
    chosen = []
    tree_pts = []
    for i in idx:                      # greedy thinning among the matches themselves
        if tree_pts and np.min(np.linalg.norm(np.array(tree_pts) - p1[i], axis=1)) < min_distance:
            continue
        chosen.append(i)
        tree_pts.append(p1[i])
    q1 = p1[chosen].reshape(-1, 2)
    if not len(q1):
        return q1, q1.copy(), np.zeros(0)
    init = p2_init[chosen].reshape(-1, 2)
    if Hr is None:
        target, to2 = r2, (lambda q: q)
    else:
        target = warp_to_image1(r2, Hr, g1.shape)
        init, to2 = apply_homography(np.linalg.inv(Hr), init), (lambda q: apply_homography(Hr, q))
    q2 = lk_track(g1, target, q1, init, levels=0)
    back = lk_track(target, g1, q2, q1, levels=0)
    fb = np.linalg.norm(back - q1, axis=1) / scale
    return q1, to2(q2), np.where(np.isfinite(fb), fb, np.inf)
