"""Correspondences the flow got wrong by less than the RANSAC threshold but far more than its
noise: dropped after the general path's fit, and the fit redone without them (estimation.py).

MAGSAC's essential-matrix inliers lie within 1 px of a motion (RunOptions.ransac_threshold_px),
while the flow's noise is 0.05-0.2 px (bench/README.md).  Between the two sit the flow's heavy
tail: samples on an occluding edge, a highlight, a face seen too obliquely for the flow's
patches.  Measured against exact ground truth on the turntable renders (bench/README.md,
"bench_objects.py trust"): most samples are better than their predicted noise, a few are off by
1-2 px, and those few move the motion by several of its own std.  Each Sampson residual is
whitened by its predicted variance under the structure-tensor shapes (sigma cancels); the
scale is their median, which a minority of gross errors moves little; the cut is chi^2(1)'s
99.9 % quantile at that scale, so Gaussian samples lose one in a thousand.  The homography
paths are not trimmed: on their transfer residuals (2 dof) the same rule measured worse on
the turntable box (the error bars shrank more than the errors) and no better on real
chessboard pairs.
"""

import numpy as np

from .noise import calibrated_shapes, sampson_variances

#: chi^2(1)'s 0.999 quantile over its median (the Sampson residual: one degree of freedom,
#: the distance to the epipolar line).
CUT = 10.828 / 0.45494
#: Fewer survivors than this and nothing is dropped (the fit needs 8).
MIN_KEPT = 8
#: z2 is a squared residual in pixels over its unit-sigma shape: nothing within 0.01 px is
#: an outlier (noise-free data, whose residuals are rounding, keeps every point).
MIN_Z2 = 0.01 ** 2


def residual_outliers(z2: np.ndarray) -> np.ndarray:
    """(N,) bool: whitened squared residuals z2 (N,) above CUT times their median and
    above MIN_Z2; none when the median is not finite, or when fewer than MIN_KEPT would stay."""
    med = float(np.median(z2)) if len(z2) else float("nan")
    if not np.isfinite(med):
        return np.zeros(len(z2), bool)
    out = z2 > max(CUT * med, MIN_Z2)
    return out if len(z2) - out.sum() >= MIN_KEPT else np.zeros(len(z2), bool)


def sampson_outliers(kept, motion, cal1, cal2) -> np.ndarray:
    """(K,) bool: the essential-matrix inliers of kept (estimation.ConsistentSamples) whose
    Sampson residual under ``motion`` (its R, T) residual_outliers drops."""
    e = kept.essential
    r2, s = sampson_variances(motion.R, motion.T, kept.x1_n[e], kept.x2_n[e],
                              calibrated_shapes(kept.cov1_px[e], cal1),
                              calibrated_shapes(kept.cov2_px[e], cal2))
    out = np.zeros(len(e), bool)
    out[np.flatnonzero(e)[residual_outliers(r2 / s)]] = True
    return out
